"""`sumo-hov compare` without SUMO: the observe-only accounting, the tables, the inputs."""

import math
import re

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from sumo_hov.analysis.observe import LaneAccounting
from sumo_hov.experiments.baseline import METHODS, ramp_routes_xml
from sumo_hov.experiments.compare import ramp_delays
from sumo_hov.experiments.compare_tables import COLUMNS, best_tv, markdown, summary_table
from sumo_hov.experiments.comparison import Comparison, parse_list
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario
from sumo_hov.scenario.demand import platoon_schedule, ramp_arrivals, routes_xml, streams
from sumo_hov.scenario.network import NetworkSpec

DT = 0.1
ACCEL = frozenset({"merge_3"})


def accounting() -> LaneAccounting:
    return LaneAccounting(DT, 5.0, 2.0, ACCEL)


def test_eqs_6_and_7_integrands_start_at_the_second_sighting_and_split_by_sign():
    acc = accounting()
    acc.step([("a", 0.0, 38.0)], [])  # first sighting: nothing
    acc.step([("a", 3.8, 37.9)], [])  # a = -1
    acc.step([("a", 7.6, 37.9)], [])  # a = 0
    acc.step([("a", 11.4, 38.1)], [])  # a = +2
    assert acc.seen.dec_sq == pytest.approx(1.0 * DT)
    assert acc.seen.acc_sq == pytest.approx(4.0 * DT)
    assert acc.seen.max_decel == pytest.approx(1.0)


def test_a_merge_is_a_ramp_vehicle_seen_on_the_av_lane_the_step_after_and_carries_its_ramp_speed():
    acc = accounting()
    acc.step([("av", 100.0, 38.0)], [("m", "merge_3", 30.0)])
    acc.step([("m", 50.0, 30.5), ("av", 103.8, 38.0)], [])
    acc.step([("m", 53.0, 30.5), ("av", 107.6, 38.0)], [])
    assert acc.seen.merges == 1 and acc.seen.merge_x == [50.0]
    assert acc.seen.acc_sq == pytest.approx(5.0**2 * DT)  # (30.5 - 30) / 0.1 = 5 m/s^2, counted once
    assert acc.seen.min_gap == pytest.approx(103.8 - 50.0 - 5.0)
    assert not acc.seen.failed


def test_a_ramp_vehicle_standing_in_the_merge_region_or_removed_from_the_ramp_fails_once():
    acc = accounting()
    acc.step([], [("held", "ramp_0", 0.0), ("stuck", "merge_3", 2.0), ("gone", "merge_3", 20.0)])
    assert not acc.seen.failed  # standing at x_g on the ramp is waiting, not failing
    acc.step([], [("held", "ramp_0", 0.0), ("stuck", "merge_3", 0.0)])
    acc.step([], [("held", "ramp_0", 0.0), ("stuck", "merge_3", 0.0)])
    assert acc.seen.failed == {"stuck", "gone"}
    assert acc.metrics(100.0)["failed_merges"] == 2


def test_negative_gaps_and_hard_braking_episodes_are_counted():
    acc = accounting()
    acc.step([("b", 0.0, 30.0), ("a", 6.0, 30.0)], [])
    acc.step([("b", 3.0, 29.0), ("a", 9.0, 30.0)], [])  # b brakes at 10 m/s^2: an episode starts
    acc.step([("b", 5.9, 28.0), ("a", 12.0, 30.0)], [])  # still braking: the same episode
    acc.step([("b", 8.8, 28.0), ("a", 15.0, 30.0)], [])
    acc.step([("b", 14.0, 27.0), ("a", 18.0, 30.0)], [])  # a second episode; b overlaps a by 1 m
    m = acc.metrics(10.0)
    assert m["hard_brakings"] == 2
    assert m["negative_gaps"] == 1 and m["min_gap_m"] == pytest.approx(-1.0)
    assert math.isnan(m["a_tot"])  # no merge: Eqs. (6)-(7) are normalised by M


def test_a_braking_at_d_max_is_not_a_hard_braking():
    acc = accounting()
    acc.step([("a", 0.0, 30.0)], [])
    acc.step([("a", 3.0, 29.8)], [])  # 2 m/s^2 = d_max
    assert acc.seen.hard_brakings == 0


def test_the_av_vtypes_take_the_baselines_attributes_and_default_routes_are_unchanged():
    scenario = Scenario().with_values({"duration": 60.0})
    spec = NetworkSpec(scenario.geometry)
    sched = platoon_schedule(60.0, scenario.demand, scenario.model, streams(1)["mainline"])
    plain = routes_xml(scenario, spec, sched)
    assert routes_xml(scenario, spec, sched, av_attrs={}) == plain
    text = routes_xml(scenario, spec, sched, av_attrs=METHODS["sumo_cacc"].vtype_attrs())
    assert text.count('carFollowModel="CACC"') == 2 and text.count('lcCooperative="1.0"') == 2
    vehicles = [line for line in plain.splitlines() if "<vehicle " in line]
    assert vehicles == [line for line in text.splitlines() if "<vehicle " in line]  # the same demand
    checked = routes_xml(scenario, spec, sched, insertion_checks=True)
    assert [line.replace(' insertionChecks="none"', "") for line in vehicles] == [
        line for line in checked.splitlines() if "<vehicle " in line
    ]


def test_unlimited_ramp_demand_is_fed_during_the_run_and_finite_demand_is_the_controllers_arrivals():
    scenario = Scenario().with_values({"duration": 600.0, "run.seed": 4})
    spec = NetworkSpec(scenario.geometry)
    assert "<vehicle" not in ramp_routes_xml(scenario, spec)  # fed by UnlimitedRamp during the run
    finite = scenario.with_values({"ramp_veh_per_h": 400.0})
    text = ramp_routes_xml(finite, spec)
    assert 'departPos="50" departSpeed="0"' in text
    departs = [float(d) for d in re.findall(r'depart="([0-9.]+)"', text)]
    expected = ramp_arrivals(600.0, 400.0, streams(4)["ramp"])
    assert departs == pytest.approx(expected, abs=5e-4) and len(departs) > 20


def test_ramp_delay_adds_the_wait_before_x_g_only_for_finite_demand():
    unlimited = Scenario().with_values({"duration": 600.0})
    assert ramp_delays(unlimited, [("ramp.0", 7.0, 100.0, 0.0)]) == [7.0]
    finite = unlimited.with_values({"ramp_veh_per_h": 400.0, "run.seed": 4})
    first = float(ramp_arrivals(600.0, 400.0, streams(4)["ramp"])[0])
    assert ramp_delays(finite, [("ramp.0", 7.0, first + 3.0, 0.0)]) == [pytest.approx(10.0)]


def _results() -> pd.DataFrame:
    rows = []
    for case, kind, t_v, base in (("sumo_acc", "sumo", math.nan, 30.0), ("hov_tv0", "hov", 0.0, 2.0),
                                  ("hov_tv2.5", "hov", 2.5, 1.0)):  # fmt: skip
        for seed, noise in zip((11, 12, 13), (0.0, 1.0, 2.5), strict=True):
            row = {"case": case, "kind": kind, "method": kind == "sumo" and case or "", "t_v": t_v,
                   "role": "evaluation", "seed": seed, "status": "done"}  # fmt: skip
            row.update({key: base + noise for key, _, _ in COLUMNS})
            rows.append(row)
    return pd.DataFrame(rows)


def test_the_table_has_every_case_and_metric_with_intervals_and_paired_differences():
    table = summary_table(_results(), "hov_tv2.5")
    assert len(table) == 3 * len(COLUMNS)
    row = table[(table.case == "sumo_acc") & (table.metric == "trip_delay_s")].iloc[0]
    values = np.array([30.0, 31.0, 32.5])
    assert row["mean"] == pytest.approx(values.mean())
    assert row["ci95"] == pytest.approx(stats.t.ppf(0.975, 2) * values.std(ddof=1) / math.sqrt(3))
    assert row["diff_mean"] == pytest.approx(29.0) and row["diff_ci95"] == pytest.approx(0.0, abs=1e-12)
    assert row["n_pairs"] == 3


def test_the_best_t_v_is_the_grid_point_of_lowest_mean_t_ave_and_the_markdown_marks_it():
    results = _results()
    assert best_tv(results, "evaluation") == 2.5
    comparison = Comparison(Scenario(), 3, grid=(2.5,), sumo=("sumo_acc",))
    text = markdown(summary_table(results, "hov_tv2.5"), comparison, 2.5, "hov_tv2.5")
    assert "**hov_tv2.5** (best)" in text and "same seeds (optimistic)" in text
    assert "| sumo_acc | 31.167 ± " in text


def test_cases_hold_every_sumo_configuration_t_v_0_the_scenarios_t_v_and_the_grid():
    c = Comparison(Scenario().with_values({"t_v": 1.5}), 2, grid=(3.0, 1.0), sumo=("sumo_krauss", "sumo_acc"))
    assert [case.name for case in c.cases] == ["sumo_krauss", "sumo_acc", "hov_tv0", "hov_tv1", "hov_tv1.5",
                                               "hov_tv3"]  # fmt: skip


def test_selection_seeds_are_disjoint_from_the_evaluation_seeds_and_only_run_the_grid(tmp_path):
    c = Comparison(Scenario(), 4, grid=(2.5,), sumo=("sumo_acc",), select_seeds=3)
    assert len(c.seed_list("selection")) == 3 and not set(c.seed_list("selection")) & set(c.seed_list())
    specs = c.specs(tmp_path)
    selection = [s for s in specs if s["row"]["role"] == "selection"]
    assert len(selection) == 2 * 3 and all(s["compare"]["kind"] == "hov" for s in selection)
    assert len({s["row"]["run_id"] for s in specs}) == len(specs)


def test_every_case_of_one_seed_gets_the_same_seed_and_demand():
    c = Comparison(Scenario(), 2, grid=(2.5,), sumo=("sumo_acc",))
    by_seed = {}
    for spec in c.specs(__import__("pathlib").Path("/nonexistent")):
        sc = spec["scenario"]
        by_seed.setdefault(spec["row"]["seed_index"], set()).add(
            (sc["run"]["seed"], sc["run"]["duration"], tuple(sorted(sc["demand"].items())))
        )
    assert all(len(v) == 1 for v in by_seed.values())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seeds": 0}, "--seeds"),
        ({"seeds": 2, "sumo": ("sumo_nope",)}, "unknown configuration"),
        ({"seeds": 2, "grid": (25.0,)}, "--tv-grid"),
        ({"seeds": 2, "select_seeds": -1}, "--select-seeds"),
        ({"seeds": 2, "base_seed": -3}, "--base-seed"),
    ],
)
def test_bad_comparisons_are_refused(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        Comparison(Scenario(), **kwargs)


def test_lists_from_the_command_line_are_parsed_or_refused():
    assert parse_list("0, 1,2.5", "--tv-grid") == (0.0, 1.0, 2.5)
    assert parse_list("sumo_acc,sumo_cacc", "--sumo", str) == ("sumo_acc", "sumo_cacc")
    for bad in ("", "1,x", "nan"):
        with pytest.raises(ConfigError, match="--tv-grid"):
            parse_list(bad, "--tv-grid")


@pytest.mark.parametrize(
    "argv",
    [
        ["compare", "--sumo", "sumo_nope"],
        ["compare", "--seeds", "0"],
        ["compare", "--jobs", "0"],
        ["compare", "--tv-grid", "1,x"],
        ["compare", "--tv-grid", "25"],
        ["compare", "--fcd"],
        ["compare", "--set", "t_v=-1"],
        ["compare", "missing.toml"],
        ["compare", "--dask", "htp://x"],
    ],
)
def test_compare_on_bad_input_exits_2_with_one_line_and_writes_nothing(argv, tmp_path, capsys, monkeypatch):
    from sumo_hov.cli.app import main

    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sumo-hov: error:") and "\n" not in err
    assert not out.exists() and not (tmp_path / "compare").exists()


class _FakeSession:
    """Records additions; a vehicle stays pending until the test inserts it."""

    def __init__(self):
        self.queue, self.added = [], []

    def pending(self):
        return tuple(self.queue)

    def add_vehicle(self, vid, route, vtype, lane, pos, speed):
        self.added.append((vid, route, vtype, lane, pos, speed))
        self.queue.append(vid)


def test_an_unlimited_ramp_keeps_exactly_one_vehicle_waiting_at_rest_at_x_g():
    from sumo_hov.experiments.baseline import UnlimitedRamp

    session = _FakeSession()
    feed = UnlimitedRamp(session, 50.0)
    feed.step()
    feed.step()  # ramp.0 still waits for room: nothing added
    assert [a[0] for a in session.added] == ["ramp.0"] and session.added[0][3:] == (0, 50.0, 0.0)
    session.queue.clear()  # SUMO inserted it
    feed.step()
    feed.step()
    assert [a[0] for a in session.added] == ["ramp.0", "ramp.1"] and session.queue == ["ramp.1"]


def test_without_a_finished_sumo_hov_run_there_is_no_best_t_v_and_the_table_still_prints():
    results = _results()
    results.loc[results["kind"] == "hov", "status"] = "failed"
    assert math.isnan(best_tv(results, "evaluation"))
    comparison = Comparison(Scenario(), 3, grid=(2.5,), sumo=("sumo_acc",))
    text = markdown(summary_table(results, "hov_tv2.5"), comparison, math.nan, "hov_tv2.5")
    assert "best T_v of the grid = none (no run finished)" in text and "| sumo_acc | 31.167 ± " in text


def test_a_mainline_av_moved_onto_the_acceleration_lane_neither_merges_nor_fails():
    """Review finding: in SUMO's cases LC2013 may move a mainline AV onto the acceleration
    lane and back (av.75 in a kept sumo_acc run); it was counted as a merge and a failed merge."""
    acc = LaneAccounting(DT, 5.0, 2.0, ACCEL, ramp_prefix="ramp.")
    acc.step([("av.1", 100.0, 38.0)], [("av.2", "merge_3", 0.0), ("ramp.0", "merge_3", 30.0)])
    acc.step([("av.1", 103.8, 38.0)], [("av.2", "merge_3", 0.0), ("ramp.0", "merge_3", 30.0)])
    acc.step([("av.2", 60.0, 0.5), ("ramp.0", 80.0, 30.0), ("av.1", 107.6, 38.0)], [])
    assert acc.seen.merges == 1 and acc.seen.merge_x == [80.0]  # ramp.0 only
    assert not acc.seen.failed  # av.2 stood on the acceleration lane: not a failed merge


def test_a_cases_run_id_ignores_neutral_keys_at_their_defaults():
    from sumo_hov.experiments.comparison import Case, case_run_id
    from sumo_hov.scenario.config import Scenario

    base = Scenario()
    case = Case("sumo_krauss", "sumo", "sumo_krauss")
    assert case_run_id(case, base.with_values({"comms.delay": 0.0})) == case_run_id(case, base)
    assert case_run_id(case, base.with_values({"comms.delay": 0.2})) != case_run_id(case, base)


def test_one_tripinfo_parser_serves_the_run_and_the_comparison_and_drops_removed_trips(tmp_path):
    from sumo_hov.sumo.outputs import read_trips

    (tmp_path / "trips.xml").write_text(
        "<tripinfos>\n"
        '  <tripinfo id="av.0" depart="1.5" departDelay="0.5" timeLoss="2.0" duration="60" routeLength="1900"/>\n'
        '  <tripinfo id="ramp.0" depart="3" departDelay="0" timeLoss="7" duration="40" routeLength="700"/>\n'
        '  <tripinfo id="av.1" depart="4" departDelay="1" timeLoss="3" duration="62" routeLength="1900"'
        ' vaporized="traci"/>\n'
        "</tripinfos>\n"
    )
    trips = read_trips(tmp_path / "trips.xml", "av.", 38.0)
    assert trips.ids == ["av.0", "av.1"] and trips.removed.tolist() == [False, True]
    assert trips.step_delay.tolist() == pytest.approx([60 - 1900 / 38.0, 62 - 1900 / 38.0])
    assert trips.completed().records() == [("av.0", 2.0, 1.5, 0.5)]
    assert read_trips(tmp_path / "trips.xml", "nobody", 38.0).completed().records() == []


def test_the_comparisons_trip_delay_is_a_metric_of_its_own_beside_t_ave():
    from sumo_hov.analysis.registry import BY_KEY, keys

    trip, t_ave = BY_KEY["trip_delay_s"], BY_KEY["t_ave_s"]
    assert "departDelay" in trip.description and "departDelay" not in t_ave.description
    assert trip.short != t_ave.short and trip.label != t_ave.label
    assert "trip_delay_s" in keys("compare") and "t_ave_s" not in keys("compare")
    assert "trip_delay_s" not in keys("sweep") + keys("cli") + keys("result")


def test_the_comparisons_table_and_figure_draw_their_metrics_from_the_registry():
    from sumo_hov.analysis.registry import BY_KEY, keys
    from sumo_hov.experiments.compare_tables import ALL_COLUMNS, GROUPS, LOG_SCALE, PANELS

    assert [key for key, _, _ in ALL_COLUMNS] == list(keys("compare"))
    assert [key for key, _, _ in COLUMNS] == [k for k in keys("compare") if BY_KEY[k].group == "main"]
    assert {BY_KEY[k].group for k in keys("compare")} == set(GROUPS)
    assert set(PANELS) <= set(keys("compare")) and set(LOG_SCALE) <= set(PANELS)
    labels = {key: label for key, label, _ in COLUMNS}
    assert labels["failed_merges"] == "failed merges" and labels["a_tot"] == BY_KEY["a_tot"].short
    assert dict((k, f) for k, _, f in COLUMNS)["collisions"] == ".1f"  # a count's mean over seeds


def test_every_sumo_configuration_also_runs_with_overtaking_on_the_right_allowed_and_nothing_else_changed():
    base = [name for name in METHODS if not name.endswith("_otr")]
    assert base and all(f"{name}_otr" in METHODS for name in base) and len(METHODS) == 2 * len(base)
    for name in base:
        plain, otr = METHODS[name], METHODS[f"{name}_otr"]
        assert otr.vtype_attrs() == plain.vtype_attrs()
        assert otr.sumo_args == (*plain.sumo_args, "--lanechange.overtake-right", "true")
        assert "--lanechange.overtake-right" not in plain.sumo_args
