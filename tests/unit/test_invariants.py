"""The safety invariants of a run, counted from the controller's figures and events (no SUMO)."""

from types import SimpleNamespace

from sumo_hov.control.records import LaneStats
from sumo_hov.experiments.runner import invariants
from sumo_hov.model.gate import min_merge_spacing
from sumo_hov.scenario.config import Scenario

S = Scenario()
WIDE = min_merge_spacing(S.model)


def _ctrl(stats: LaneStats, merges: list[tuple[float, float]]):
    events = [{"event": "merge", "x": x, "spacing": spacing} for x, spacing in merges]
    events.append({"event": "release", "x": -150.0})
    return SimpleNamespace(stats=stats, events=events)


def test_a_sound_run_has_no_violation():
    counts = invariants(S, _ctrl(LaneStats(), [(0.2, WIDE), (30.0, WIDE + 50)]), collisions=0)
    assert counts == {"merges_outside_region": 0, "merges_inside_platoons": 0, "invariant_violations": 0}


def test_every_kind_of_violation_is_counted_and_summed():
    stats = LaneStats(negative_gaps=2, speed_violations=1)
    length = S.geometry.merge_length
    merges = [(-0.1, WIDE), (length, WIDE), (10.0, WIDE - 0.01), (20.0, WIDE)]
    counts = invariants(S, _ctrl(stats, merges), collisions=3)
    assert counts["merges_outside_region"] == 2 and counts["merges_inside_platoons"] == 1
    assert counts["invariant_violations"] == 3 + 2 + 1 + 2 + 1
