"""Integration tests: short SUMO runs of the whole method."""

import csv
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import sumolib
from helpers import REQUIRED_KEYS, SHORT, comparable

from sumo_hov.experiments.runner import CONFIG, EVENTS, RESULT, TRIPINFO, prepare, run_scenario
from sumo_hov.model.gate import min_merge_spacing
from sumo_hov.scenario.config import Scenario, load_scenario
from sumo_hov.scenario.demand import expected_flow, platoon_schedule, streams
from sumo_hov.scenario.ids import MAIN_PREFIX
from sumo_hov.sumo.outputs import read_trips

pytestmark = pytest.mark.sumo


def _events(out: Path) -> list[dict]:
    with (out / EVENTS).open() as fh:
        return list(csv.DictReader(fh))


def test_default_run_merges_without_collisions(default_run):
    result, _ = default_run
    assert result["collisions"] == 0
    assert result["merges"] >= 15
    assert result["negative_gaps"] == 0 and result["min_gap_m"] > 0
    assert result["speed_violations"] == 0
    assert 0 < result["t_ave_s"] < 0.5
    assert result["a_tot"] > 0 and result["d_tot"] > 0


def test_result_has_every_required_key_and_records_seed_and_params(default_run):
    result, out = default_run
    for key in REQUIRED_KEYS:
        assert key in result
    assert result["params"] == Scenario().with_values({"duration": SHORT}).to_dict()
    assert (out / RESULT).exists()
    assert load_scenario(out / "scenario.toml") == Scenario().with_values({"duration": SHORT})


def test_every_scheduled_mainline_vehicle_is_inserted_on_time(default_run):
    result, out = default_run
    sched = platoon_schedule(SHORT, Scenario().demand, Scenario().model, streams(1)["mainline"])
    assert result["inflow_veh_per_s"] * SHORT == pytest.approx(sched.times.size)
    assert result["max_depart_delay_s"] == 0.0


def test_undisturbed_vehicles_have_zero_delay_and_time_loss_matches_travel_time(default_run):
    _, out = default_run
    trips = read_trips(out / TRIPINFO, MAIN_PREFIX, Scenario().model.v_max)
    assert np.mean(trips.time_loss < 1e-9) > 0.5
    # duration - length / v_max exceeds timeLoss only by the rounding of arrival to a step
    diff = trips.step_delay - trips.time_loss
    assert diff.min() > -0.01 and diff.max() < 0.1 + 1e-6


def test_merges_happen_inside_the_region_into_verified_gaps_with_the_gate_open(default_run):
    result, out = default_run
    merges = [e for e in _events(out) if e["event"] == "merge"]
    assert len(merges) == result["merges"] or len(merges) == result["merges"] + 1
    p, length = Scenario().model, Scenario().geometry.merge_length
    for e in merges:
        assert 0 < float(e["x"]) < length
        assert float(e["s_a"]) >= 0 and float(e["s_b"]) >= 0
        assert float(e["spacing"]) >= min_merge_spacing(p)  # a gap between platoons, verified
        assert e["rule"] == "merge"


def test_each_ramp_vehicle_is_released_before_it_merges(default_run):
    _, out = default_run
    seen = {}
    for e in _events(out):
        seen.setdefault(e["vehicle"], []).append(e["event"])
    ramp = {v: ev for v, ev in seen.items() if v.startswith("ramp.")}
    assert ramp
    for events in ramp.values():
        assert events[0] == "release"
        assert events[1:] in ([], ["merge"], ["failed"])


def test_output_folder_opens_in_sumo_as_a_scenario(default_run):
    _, out = default_run
    proc = subprocess.run(
        [
            sumolib.checkBinary("sumo"),
            "-c",
            str(out / CONFIG),
            "--end",
            "10",
            "--tripinfo-output",
            "NUL" if False else str(out / "check.xml"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr


def test_same_seed_gives_identical_metrics(tmp_path):
    s = Scenario().with_values({"duration": 200.0, "seed": 4})
    first = run_scenario(s, tmp_path / "a")
    second = run_scenario(s, tmp_path / "b")
    assert comparable(first) == comparable(second)


def test_libsumo_and_traci_give_identical_metrics(tmp_path):
    s = Scenario().with_values({"duration": 200.0, "seed": 2})
    lib = run_scenario(s, tmp_path / "lib")
    tra = run_scenario(s.with_values({"backend": "traci"}), tmp_path / "traci")
    assert tra["backend"] == "traci"
    assert comparable(lib) == comparable(tra)
    assert (tmp_path / "lib" / EVENTS).read_text() == (tmp_path / "traci" / EVENTS).read_text()


@pytest.mark.parametrize("values", [{"t_v": 0.0, "ramp_veh_per_h": 600.0}, {"background_veh_per_h": 1500.0}])
def test_the_ramp_on_the_right_of_the_av_lane_gives_the_same_run_as_on_the_left(tmp_path, values):
    """geometry.ramp_side mirrors the lanes only: the controller drives the same site (its lanes
    by ID), so every metric, event and trip is the same, with merges under Eq. 13 and
    Appendix A (T_v = 0) and with general traffic beside the AV lane."""
    base = Scenario().with_values({"duration": 300.0, "seed": 5, **values})
    left = run_scenario(base, tmp_path / "left")
    right = run_scenario(base.with_values({"ramp_side": "right"}), tmp_path / "right")
    assert left["merges"] > 10 and left["collisions"] == 0
    assert comparable(left) == comparable(right)
    assert (tmp_path / "left" / EVENTS).read_text() == (tmp_path / "right" / EVENTS).read_text()
    trips = [read_trips(tmp_path / side / TRIPINFO, MAIN_PREFIX, base.model.v_max) for side in ("left", "right")]
    assert trips[0].ids == trips[1].ids and np.array_equal(trips[0].time_loss, trips[1].time_loss)


def test_doubling_the_downstream_length_leaves_every_vehicles_delay_unchanged(tmp_path):
    """Disturbed vehicles are back at v_max before they leave: their delay is final."""
    base = Scenario().with_values({"duration": 400.0, "seed": 3})
    short = run_scenario(base, tmp_path / "short")
    long = run_scenario(base.with_values({"downstream_length": 4000.0}), tmp_path / "long")
    a = read_trips(tmp_path / "short" / TRIPINFO, MAIN_PREFIX, Scenario().model.v_max)
    b = read_trips(tmp_path / "long" / TRIPINFO, MAIN_PREFIX, Scenario().model.v_max)
    loss_b = dict(zip(b.ids, b.time_loss, strict=True))
    common = [i for i in a.ids if i in loss_b]
    assert len(common) > 100
    loss_a = dict(zip(a.ids, a.time_loss, strict=True))
    assert max(abs(loss_a[i] - loss_b[i]) for i in common) < 1e-3
    assert short["merges"] == long["merges"]


def test_a_ramp_vehicle_that_cannot_merge_is_removed_as_a_failed_merge(tmp_path):
    s = Scenario().with_values({"duration": 200.0, "merge_min_gap": 200.0})
    result = run_scenario(s, tmp_path)
    merged = [e for e in _events(tmp_path) if e["event"] == "merge"]
    assert all(e["b"] == "av.0" for e in merged)  # 200 m are free only ahead of the first AV (decision 21)
    assert result["merges"] == len(merged) and result["failed_merges"] >= 2
    assert result["collisions"] == 0
    failed = [e for e in _events(tmp_path) if e["event"] == "failed"]
    assert len(failed) == result["failed_merges"]
    assert all(float(e["x"]) < s.geometry.merge_length for e in failed)


def test_finite_ramp_demand_records_the_queue(tmp_path):
    s = Scenario().with_values({"duration": 600.0, "ramp_veh_per_h": 120.0})
    result = run_scenario(s, tmp_path)
    assert result["merges"] > 0
    assert result["mean_queue_length"] is not None and result["max_queue_length"] >= 1
    assert result["mean_queue_time_s"] >= result["mean_wait_s"] - 1e-9


def test_background_traffic_never_enters_the_av_lane(tmp_path):
    s = Scenario().with_values({"duration": 200.0, "background_veh_per_h": 1500.0})
    fcd = tmp_path / "fcd.xml"
    result = run_scenario(s, tmp_path, extra_args=["--fcd-output", str(fcd), "--device.fcd.period", "1"])
    assert result["collisions"] == 0 and result["merges"] > 0
    lanes = {v.get("lane") for v in ET.parse(fcd).getroot().iter("vehicle") if v.get("id").startswith("bg")}
    assert lanes and all(not lane.endswith("_2") and not lane.endswith("_3") for lane in lanes)


def test_plain_sumo_inflow_is_within_two_percent_of_eq_19(tmp_path):
    """Over 5,000 s SUMO inserts the platoon demand at the mean flow of Eq. (19)."""
    s = Scenario().with_values({"duration": 5000.0})
    _, cfg = prepare(s, tmp_path)
    trips = tmp_path / "all.xml"
    subprocess.run(
        [
            sumolib.checkBinary("sumo"),
            "-c",
            str(cfg),
            "--tripinfo-output",
            str(trips),
            "--tripinfo-output.write-unfinished",
            "true",
        ],
        check=True,
        capture_output=True,
    )
    departs = [float(t.get("depart")) for t in ET.parse(trips).getroot().iter("tripinfo")]
    flow = sum(d < 5000.0 for d in departs) / 5000.0
    assert flow == pytest.approx(expected_flow(s.demand, s.model), rel=0.02)


@pytest.mark.parametrize("step", [0.1, 0.05, 0.02])
def test_in_sumo_the_first_ramp_vehicle_reaches_x0_as_the_exact_approach_says(tmp_path, step):
    """SUMO's own positions of the first released vehicle: it crosses x = 0 at the time and
    speed of the exact solution of Eq. (12) with the lag, from its release (1e-3 s, 1e-3 m/s)."""
    from helpers import approach_reference, crossing

    from sumo_hov.control.controller import HovController
    from sumo_hov.scenario.network import merge_site
    from sumo_hov.sumo.session import Session

    scenario = Scenario().with_values({"duration": 120.0, "step_length": step})
    spec, cfg = prepare(scenario, tmp_path)
    t_ref, v_ref = approach_reference(scenario.model, scenario.geometry.hold_x)
    with Session(["-c", str(cfg)]) as session:
        ctrl = HovController(session, [merge_site(spec)], scenario.model, step)
        logic, last = ctrl.sites[0], None
        for _ in range(round(120.0 / step)):
            session.step()
            ctrl.step()
            att = logic.attempt
            if att is None or att.release_at is None or logic.m is None:
                continue
            t, (x, v) = session.time(), logic.m
            if last is not None and last[1] < 0.0 <= x:
                t_cross, v_cross = crossing(last[0], last[1], last[2], v, step)
                break
            last = (t, x, v) if x < 0.0 else None
        else:
            pytest.fail("no ramp vehicle reached x = 0")
    assert t_cross - att.release_at == pytest.approx(t_ref, abs=1e-3)
    assert v_cross == pytest.approx(v_ref, abs=1e-3)


@pytest.mark.parametrize(("refill", "delay"), [("gate", 0.0), ("merged", 0.1)])
@pytest.mark.parametrize("step", [0.1, 0.05])
def test_the_next_ramp_vehicle_stands_at_x_g_when_its_predecessor_merges(tmp_path, refill, delay, step):
    """Unlimited queue: with refill at the gate the next head is there one step after the
    merge was ordered, i.e. at the step its predecessor is on the AV lane; with the old
    rule (placed once the merge is seen, at the next decision tick) one tick later."""
    from sumo_hov.control.controller import HovController
    from sumo_hov.scenario.network import merge_site
    from sumo_hov.sumo.session import Session

    scenario = Scenario().with_values({"duration": 200.0, "step_length": step})
    spec, cfg = prepare(scenario, tmp_path)
    head_at, on_lane = {}, {}
    with Session(["-c", str(cfg)]) as session:
        ctrl = HovController(session, [merge_site(spec)], scenario.model, step, refill=refill)
        logic = ctrl.sites[0]
        for _ in range(round(200.0 / step)):
            session.step()
            ctrl.step()
            for att in (logic.attempt, logic.next_attempt):
                if att is not None and att.head_at is not None:
                    head_at.setdefault(att.vid, att.head_at)
            for vid in ctrl.lineup.index:
                on_lane.setdefault(vid, session.time())
    ordered = {e["vehicle"]: e["time"] for e in ctrl.events if e["event"] == "merge"}
    assert len(ordered) >= 5
    for n in range(len(ordered) - 1):
        m = next(vid for vid in ordered if vid.endswith(f".{n}"))
        nxt = m.rsplit(".", 1)[0] + f".{n + 1}"
        assert on_lane[m] == pytest.approx(ordered[m] + step)
        assert head_at[nxt] == pytest.approx(ordered[m] + delay + step)


def test_mainline_positions_at_a_given_time_do_not_depend_on_the_step_length(tmp_path):
    """SUMO's positions of the same seed's vehicles under the controller at the same time, at
    0.1 and 0.025 s steps, before any merge (a one-step insertion lag once shifted the whole
    stream by v_max x step)."""
    from sumo_hov.control.controller import HovController
    from sumo_hov.scenario.network import merge_site
    from sumo_hov.sumo.session import Session

    seen, t_end = {}, 10.5  # the first ramp vehicle, released onto the empty lane at 0.2 s, merges at 10.7 s
    for step in (0.1, 0.025):
        s = Scenario().with_values({"duration": 30.0, "step_length": step})
        spec, cfg = prepare(s, tmp_path / f"s{step}")
        with Session(["-c", str(cfg)]) as session:
            ctrl = HovController(session, [merge_site(spec)], s.model, step)
            for _ in range(round(t_end / step)):
                session.step()
                ctrl.step()
            assert ctrl.merges == 0
            api = session.api
            seen[step] = {v: api.vehicle.getLanePosition(v) for v in api.vehicle.getIDList() if v.startswith("av")}
    assert len(seen[0.1]) > 5 and seen[0.1].keys() == seen[0.025].keys()
    for vid, x in seen[0.1].items():
        assert seen[0.025][vid] == pytest.approx(x, abs=1e-6)


def test_with_appendix_a_acting_no_vehicle_decelerates_beyond_its_braking_rate(tmp_path):
    """T_v = 0 makes b brake hard after some merges: Appendix A must act, and no AV-lane
    vehicle may then decelerate faster than d'_max = brake_factor x d_max (Eq. 3a and App. A)."""
    s = Scenario().with_values({"t_v": 0.0, "duration": 600.0, "seed": 641960869})
    result = run_scenario(s, tmp_path)
    d_prime = s.model.brake_factor * s.model.d_max
    assert result["appendix_a_brakings"] >= 2
    assert s.model.d_max < result["max_decel_mps2"] <= d_prime + 1e-9
    assert result["collisions"] == 0 and result["negative_gaps"] == 0
    starts = [e for e in _events(tmp_path) if e["event"] == "appendix_a_start"]
    ends = {e["vehicle"] for e in _events(tmp_path) if e["event"] == "appendix_a_end"}
    assert {e["vehicle"] for e in starts} <= ends  # every episode ended within the run
