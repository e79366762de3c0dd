"""Bit identity across refactors: the rows of a small Fig. 3 sweep and the plugin corridor's
events must stay exactly what golden_identity.json records (made before the change).

A deliberate model change regenerates it with
``PYTHONPATH=tests python tests/integration/test_identity.py`` (say why in the commit); a
refactor or a speed-up must not.
"""

import contextlib
import hashlib
import json
import sys
from pathlib import Path

import pytest
from helpers import golden, regenerate

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = Path(__file__).with_name("golden_identity.json")
VOLATILE = {"wall_time_s", "cpu_time_s", "backend"}
ADDED_LATER = {"first_collision_s"}
"""Metric columns added after the golden was made: not part of the identity while empty in every row."""

pytestmark = pytest.mark.sumo


def _digest(data) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def sweep_rows_digest(out: Path) -> str:
    """The rows of Fig. 3's grid (9 values of T_v), 1 seed x 300 s, without timing columns."""
    from sumo_hov.analysis.tables import load_rows
    from sumo_hov.experiments.batch import run_sweep
    from sumo_hov.experiments.sweep import load_sweep

    sweep = load_sweep(ROOT / "scenarios" / "fig3.toml").with_quick()
    sweep = sweep.__class__(**{**sweep.__dict__, "seeds": 1, "fixed": {**sweep.fixed, "duration": 300.0}})
    run_sweep(sweep, out, jobs=2, progress=False)
    from sumo_hov.scenario.config import neutral_defaults

    rows = load_rows(out).drop(columns=[c for c in VOLATILE if c in load_rows(out)]).sort_values("run_id")
    # a key added later that changes nothing at its default is not part of the identity
    neutral = {key.split(".", 1)[1]: value for key, value in neutral_defaults().items()}
    rows = rows.drop(columns=[c for c, v in neutral.items() if c in rows and (rows[c] == v).all()])
    rows = rows.drop(columns=[c for c in ADDED_LATER if c in rows and rows[c].isna().all()])
    return _digest(rows.to_dict(orient="records"))


def corridor_events_digest(out: Path) -> str:
    """The plugin corridor's events (two curved ramps, the user's own demand), 300 s."""
    import libsumo

    sys.path.insert(0, str(ROOT / "examples"))
    import corridor_net

    from sumo_hov.plugin import attach

    corridor_net.build(out, "left")
    corridor_net.routes(out, 300.0, side="left")
    libsumo.start(["sumo", *corridor_net.sumo_args(out, 300.0)])
    try:
        ctrl = attach(libsumo, corridor_net.lane_ids("left")["av_lanes"], corridor_net.sites("left"), av_types=("cav",))
        while libsumo.simulation.getTime() < 300.0:
            libsumo.simulationStep()
            ctrl.step()
        return _digest([{k: v for k, v in e.items()} for e in ctrl.events] + [ctrl.lane_metrics()])
    finally:
        with contextlib.suppress(Exception):
            libsumo.close()


def fingerprint(tmp: Path) -> dict:
    from sumo_hov.sumo.session import sumo_version

    return {
        "sumo_version": sumo_version(),
        "fig3_sweep_rows": sweep_rows_digest(tmp / "sweep"),
        "corridor_events": corridor_events_digest(tmp / "corridor"),
    }


def test_sweep_rows_and_corridor_events_are_bit_identical_to_the_golden(tmp_path):
    golden(GOLDEN, fingerprint, tmp_path)


if __name__ == "__main__":
    regenerate(GOLDEN, fingerprint)
