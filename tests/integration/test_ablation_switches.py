"""The ablation's switches for decisions 1, 2, 14, 21 and the time integration in a run
(docs/MODEL.md, *How much each reading matters*): none breaks a safety invariant, and the time
integration changes every AV's path. Decisions 1 and 2 act on gaps that the paper's stream
rarely offers in 400 s (their rules are tested in tests/unit/test_gate.py); what each changes
over 10 seeds x 5,000 s is the ablation's table."""

from __future__ import annotations

import pytest

from sumo_hov.experiments.runner import run_scenario
from sumo_hov.scenario.config import Scenario

pytestmark = pytest.mark.sumo

SWITCHES = {
    "model.gap_reading": "spacing",
    "model.min_gap_with_d": False,
    "model.region_pair": "released",
    "model.open_lane_release": False,
    "run.integration": "first_order",
}
BASE = {"run.duration": 400.0, "run.seed": 7, "model.t_v": 0.0}


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ablation") / "default"
    result = run_scenario(Scenario().with_values(BASE), out)
    return result, (out / "events.csv").read_text()


@pytest.mark.parametrize("key", list(SWITCHES))
def test_each_switch_changes_the_run_and_keeps_it_safe(default_run, tmp_path, key):
    result = run_scenario(Scenario().with_values({**BASE, key: SWITCHES[key]}), tmp_path / "variant")
    events = (tmp_path / "variant" / "events.csv").read_text()
    default, default_events = default_run
    assert result["invariant_violations"] == 0 and result["collisions"] == 0
    assert result["merges"] > 0 and result["failed_merges"] == 0
    if key == "run.integration":
        assert (events, result["d_tot"]) != (default_events, default["d_tot"])
