"""Optimisations must not change results: settled vehicles, and a golden regression."""

import hashlib
from pathlib import Path

import pytest
from helpers import golden, regenerate

from sumo_hov.experiments.runner import EVENTS, collect_metrics, prepare, run_scenario, simulate
from sumo_hov.scenario.config import Scenario
from sumo_hov.scenario.network import merge_site

pytestmark = pytest.mark.sumo

GOLDEN = Path(__file__).with_name("golden_default_seed11_300s.json")
GOLDEN_KEYS = (
    "t_ave_s",
    "a_tot",
    "d_tot",
    "merges",
    "failed_merges",
    "collisions",
    "mean_wait_s",
    "entry_speed_mps",
    "inflow_veh_per_s",
    "min_gap_m",
    "max_decel_mps2",
    "appendix_a_brakings",
)


def test_skipping_settled_vehicles_gives_bit_identical_results(tmp_path):
    s = Scenario().with_values({"duration": 400.0, "seed": 5, "t_v": 0.0})
    spec, cfg = prepare(s, tmp_path / "a")
    fast = simulate(s, spec, cfg, "libsumo", skip_settled=True)
    fast_metrics = collect_metrics(s, tmp_path / "a", fast)
    spec, cfg = prepare(s, tmp_path / "b")
    full = simulate(s, spec, cfg, "libsumo", skip_settled=False)
    full_metrics = collect_metrics(s, tmp_path / "b", full)
    assert fast_metrics == full_metrics
    assert fast.events == full.events
    assert fast.updates < 0.2 * full.updates, "most AV updates are no-ops and should be skipped"


def golden_metrics(out: Path) -> dict:
    """The golden run's metrics, the SUMO version it ran on and a digest of its events.csv."""
    result = run_scenario(Scenario().with_values({"duration": 300.0, "seed": 11}), out)
    events = hashlib.sha256((out / EVENTS).read_bytes()).hexdigest()
    return {"sumo_version": result["sumo_version"], "events_sha256": events, **{k: result[k] for k in GOLDEN_KEYS}}


def test_default_scenario_matches_the_golden_regression(tmp_path):
    """Bit-identical metrics and events for a fixed seed. After a deliberate model change
    (never for a speed-up), regenerate with
    ``PYTHONPATH=tests python tests/integration/test_performance_invariants.py``
    and say why in the commit. Bit identity holds for one SUMO version: the golden names it."""
    golden(GOLDEN, golden_metrics, tmp_path)


if __name__ == "__main__":
    regenerate(GOLDEN, golden_metrics)


def test_sumo_drives_exactly_the_commanded_speed_under_speed_mode_0(tmp_path):
    """What skipping settled AVs relies on: with speed mode 0, SUMO drives the commanded
    speed bit for bit until the next command, even above the lane's speed limit and the
    vehicle's own maxSpeed (a user's corridor may have either below v_max)."""
    from sumo_hov.sumo.session import Session

    s = Scenario().with_values({"duration": 60.0})
    spec, cfg = prepare(s, tmp_path)
    av_lanes = tuple(merge_site(spec).av_lanes)  # upstream, merge region, downstream
    limited = av_lanes[1]
    with Session(["-c", str(cfg)]) as session:
        api = session.api
        api.lane.setMaxSpeed(limited, 20.0)
        commanded: dict[str, float] = {}
        checked = 0
        for _ in range(600):
            session.step()
            for lane in av_lanes:
                for vid in api.lane.getLastStepVehicleIDs(lane):
                    if vid in commanded:  # commanded at an earlier step
                        assert session.speed(vid) == commanded[vid]
                        checked += 1
            for vid in session.departed():
                session.take_control(vid)
                api.vehicle.setMaxSpeed(vid, 30.0)
                commanded[vid] = 37.123456789
                session.set_speed(vid, commanded[vid])
        assert checked > 1000
        assert any(api.lane.getLastStepVehicleIDs(limited)), "some vehicles should be on the limited lane"
