"""The events of a run without the controller, found in a made-up FCD (no SUMO), and the
rule spans the merge picture draws."""

import math

import pandas as pd
import pytest

from sumo_hov.analysis.fcd_events import EVENT_COLUMNS, fcd_events
from sumo_hov.analysis.merges import rule_spans
from sumo_hov.model.gate import s_a, s_b
from sumo_hov.model.params import ModelParams

P = ModelParams()
COLUMNS = ["time", "vehicle", "speed", "site", "x", "where", "lane"]


def _fcd(rows) -> pd.DataFrame:
    return pd.DataFrame(rows, columns=COLUMNS)


def test_a_ramp_vehicle_is_inserted_at_its_first_sample_and_merges_at_its_first_on_the_av_lane():
    fcd = _fcd([
        (1.0, "ramp.0", 0.0, "s", -150.0, "ramp", "ramp_0"),
        (2.0, "ramp.0", 20.0, "s", -100.0, "ramp", "ramp_0"),
        (3.0, "ramp.0", 25.0, "s", 50.0, "av", "merge_3"),
        (3.0, "av.1", 38.0, "s", 120.0, "av", "merge_3"),
        (3.0, "av.2", 36.0, "s", -20.0, "av", "merge_3"),
    ])  # fmt: skip
    ev = fcd_events(fcd, P, 0.1)
    assert tuple(ev.columns) == EVENT_COLUMNS
    assert list(ev["event"]) == ["inserted", "merge"] and set(ev["rule"]) == {"sumo"}
    merge = ev.iloc[1]
    assert (merge["time"], merge["vehicle"], merge["a"], merge["b"]) == (3.0, "ramp.0", "av.1", "av.2")
    assert merge["s_a"] == pytest.approx(s_a(120.0, 38.0, 50.0, 25.0, P))
    assert merge["s_b"] == pytest.approx(s_b(50.0, 25.0, -20.0, 36.0, P))


def test_a_merge_onto_an_empty_lane_has_no_neighbours_and_infinite_gate_functions():
    fcd = _fcd([(1.0, "ramp.0", 20.0, "s", -10.0, "ramp", "ramp_0"), (2.0, "ramp.0", 22.0, "s", 10.0, "av", "merge_3")])
    merge = fcd_events(fcd, P, 0.1).iloc[-1]
    assert merge["event"] == "merge" and pd.isna(merge["a"]) and pd.isna(merge["b"])
    assert math.isinf(merge["s_a"]) and math.isinf(merge["s_b"])


def test_a_mainline_av_that_sumo_moves_onto_the_acceleration_lane_does_not_merge():
    fcd = _fcd([(1.0, "av.7", 30.0, "s", 10.0, "ramp", "acc_0"), (2.0, "av.7", 30.0, "s", 40.0, "av", "merge_3")])
    assert fcd_events(fcd, P, 0.1).empty


def test_the_events_are_in_the_order_of_events_csv_time_then_site():
    fcd = _fcd([
        (5.0, "ramp.0", 10.0, "north", -50.0, "ramp", "n_ramp_0"),
        (2.0, "ramp.1", 10.0, "south", -50.0, "ramp", "s_ramp_0"),
        (5.0, "ramp.2", 10.0, "south", -50.0, "ramp", "s_ramp_0"),
    ])  # fmt: skip
    ev = fcd_events(fcd, P, 0.1)
    assert list(zip(ev["time"], ev["site"], strict=True)) == [(2.0, "south"), (5.0, "north"), (5.0, "south")]


def test_rule_spans_are_the_runs_of_one_rule_from_first_to_last_time():
    rows = pd.DataFrame({"time": [0.1, 0.2, 0.3, 0.4, 0.5], "rule": ["hold", "hold", "approach", "eq5", "eq5"]})
    assert rule_spans(rows) == [(0.1, 0.2, "hold"), (0.3, 0.3, "approach"), (0.4, 0.5, "eq5")]
    assert rule_spans(rows.iloc[:0]) == []
