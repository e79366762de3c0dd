"""The controller's trace of per-vehicle states (sumo_hov.control.trace), without SUMO."""

import math
from types import SimpleNamespace

from sumo_hov.control.trace import COLUMNS, RULES, Trace, Window, window_lanes, window_of

GENERATED = {"up_2": -1000.0, "merge_2": 0.0, "down_2": 500.0}
"""The generated network's AV lane: lane -> s of its start (s = x there)."""


def test_the_window_of_the_generated_site_is_its_upstream_and_merge_edges():
    assert window_lanes(GENERATED, 0.0, -150.0, 500.0) == ["up_2", "merge_2"]
    site = SimpleNamespace(name="ramp", s0=0.0, hold_x=-150.0, merge_length=500.0)
    assert window_of(site, GENERATED) == Window("ramp", 0.0, -1000.0, 500.0)


def test_a_window_takes_every_lane_that_overlaps_x_g_to_l_and_no_other():
    lanes = {"a": 0.0, ":j_0": 990.0, "b": 1000.0, "c": 1600.0, "d": 2400.0}
    assert window_lanes(lanes, 1700.0, -150.0, 400.0) == ["b", "c"]  # s from 1550 to 2100
    assert window_lanes(lanes, 1200.0, -250.0, 300.0) == ["a", ":j_0", "b"]  # s from 950 to 1500
    assert window_lanes(lanes, 1250.0, -250.0, 300.0) == ["b"]  # s from 1000 to 1550
    site = SimpleNamespace(name="s", s0=2500.0, hold_x=-150.0, merge_length=500.0)
    w = window_of(site, lanes)
    assert (w.s_lo, w.s_hi) == (1600.0, math.inf)


def test_the_trace_keeps_av_rows_inside_a_window_in_that_sites_x():
    trace = Trace([Window("west", 1000.0, 0.0, 1500.0), Window("east", 3000.0, 2000.0, 3500.0)])
    trace.t = 12.3
    trace.av("v1", 1200.0, 38.0, 0.5, 1.0, 1.0, 1.0, False)
    trace.av("v2", 1800.0, 38.0, 0.0, 0.0, 0.0, 0.0, False)  # between the windows: not kept
    trace.av("v3", 3500.0, 30.0, -1.0, -2.0, 0.5, 0.5, False)  # on the upper bound: kept
    trace.ramp("east", "m", -150.0, 0.0, 0.0, math.nan, "hold")
    cols = trace.columns()
    assert list(cols) == list(COLUMNS)
    assert cols["vehicle"] == ["v1", "v3", "m"]
    assert cols["site"] == ["west", "east", "east"]
    assert cols["x"] == [200.0, 500.0, -150.0]
    assert cols["v"] == [38.0, 30.0, 0.0]
    assert cols["rule"] == ["acc", "eq13", "hold"]
    assert cols["time"] == [12.3] * 3


def test_an_empty_trace_has_every_column_and_no_row():
    assert Trace([]).columns() == {name: [] for name in COLUMNS}


def test_the_rule_of_an_av_is_the_one_that_lowered_its_demand_last():
    trace = Trace([])
    trace.override_rules["b"] = "eq16"
    assert trace.av_rule("b", 1.0, 1.0, 1.0, braking=True) == "appendix_a"
    assert trace.av_rule("b", 1.0, 1.0, -2.0, braking=False) == "eq16"
    assert trace.av_rule("c", 1.0, 1.0, -2.0, braking=False) == "eq13"  # an override without a named rule
    assert trace.av_rule("c", 1.0, -0.5, -0.5, braking=False) == "leave"
    assert trace.av_rule("c", 0.3, 0.3, 0.3, braking=False) == "acc"
    assert {"acc", "leave", "eq13", "eq16", "appendix_a", "hold", "approach", "merge"} <= set(RULES)
