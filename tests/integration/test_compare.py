"""`sumo-hov compare` on SUMO: the same demand reaches every case, the table is complete, the
observe-only accounting reproduces the controller's own numbers, a restart runs nothing."""

import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd
import pytest

from sumo_hov.experiments import compare
from sumo_hov.experiments.compare import Comparison, run_comparison
from sumo_hov.experiments.compare_tables import ALL_COLUMNS as COLUMNS
from sumo_hov.scenario.config import Scenario

CASES = ["sumo_krauss", "sumo_acc", "hov_tv0", "hov_tv2.5"]


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    comparison = Comparison(Scenario().with_values({"duration": 150.0}), 2, grid=(2.5,),
                            sumo=("sumo_krauss", "sumo_acc"), keep_runs=True)  # fmt: skip
    table, text, results = run_comparison(comparison, out, jobs=1, progress=False)
    return comparison, out, table, text, results


def _kept(out: Path) -> dict[str, Path]:
    frame = pd.read_csv(out / "kept_runs.tsv", sep="\t")
    return dict(zip(frame["case"], map(Path, frame["run_folder"]), strict=True))


def _desired_departures(tripinfo: Path) -> dict[str, float]:
    root = ET.parse(tripinfo).getroot()
    return {t.get("id"): round(float(t.get("depart")) - float(t.get("departDelay")), 3)
            for t in root.iter("tripinfo") if t.get("id").startswith("av.")}  # fmt: skip


def test_every_case_runs_and_the_kept_runs_are_the_first_seeds(compared):
    _, out, _, _, results = compared
    assert list(results["case"].unique()) == CASES
    assert (results["status"] == "done").all() and len(results) == 2 * len(CASES)
    kept = _kept(out)
    assert sorted(kept) == sorted(CASES)
    assert all((folder / "tripinfo.xml").exists() for folder in kept.values())
    others = [out / "runs" / rid for rid in results[results["seed_index"] == 1]["run_id"]]
    assert all(not (folder / "tripinfo.xml").exists() for folder in others)


def test_the_same_mainline_demand_reaches_every_case(compared):
    _, out, _, _, results = compared
    trips = {case: _desired_departures(folder / "tripinfo.xml") for case, folder in _kept(out).items()}
    common = set.intersection(*(set(t) for t in trips.values()))
    assert len(common) >= 5
    for case, departures in trips.items():
        assert {vid: departures[vid] for vid in common} == {vid: trips["hov_tv2.5"][vid] for vid in common}, case
    routes = {case: [line for line in (folder / "hov.rou.xml").read_text().splitlines() if "<vehicle " in line]
              for case, folder in _kept(out).items()}  # fmt: skip
    strip = [line.replace(' insertionChecks="none"', "") for line in routes["hov_tv2.5"]]
    assert routes["sumo_acc"] == routes["sumo_krauss"] == strip and len(strip) > 20
    assert routes["hov_tv0"] == routes["hov_tv2.5"]


def test_the_table_holds_every_case_and_metric_with_intervals_and_paired_differences(compared):
    _, out, table, text, _ = compared
    assert len(table) == len(CASES) * len(COLUMNS)
    assert set(table["metric"]) == {key for key, _, _ in COLUMNS}
    undefined = {"ramp_delay_veh_s", "total_delay_veh_s", "ramp_scheduled", "ramp_waiting"}  # unlimited queue
    assert (table[~table["metric"].isin(undefined)]["n"] == 2).all()
    assert (table[table["metric"].isin(undefined)]["n"] == 0).all()
    core = table[table["metric"].isin(["trip_delay_s", "merge_rate_per_s", "collisions"])]
    assert core["mean"].notna().all() and core["ci95"].notna().all()
    ref = table[table["case"] == "hov_tv2.5"]
    assert (ref["diff_mean"].fillna(0.0) == 0.0).all()
    saved = pd.read_parquet(out / "table.parquet")
    pd.testing.assert_frame_equal(saved, table)
    assert (out / "table.csv").exists() and (out / "compare.png").stat().st_size > 10_000
    assert all(f"| {case} |" in text or f"**{case}**" in text for case in CASES)


def test_observe_only_accounting_reproduces_the_controllers_own_numbers(compared):
    results = compared[4]
    hov = results[results["kind"] == "hov"]
    assert (hov["merges"] > 0).all()
    for ours, theirs in (("a_tot", "hov_a_tot"), ("d_tot", "hov_d_tot"), ("min_gap_m", "hov_min_gap_m")):
        assert hov[ours].tolist() == pytest.approx(hov[theirs].tolist(), rel=1e-12), ours
    for ours, theirs in (("merges", "hov_merges"), ("failed_merges", "hov_failed_merges"),
                         ("collisions", "hov_collisions")):  # fmt: skip
        assert hov[ours].tolist() == hov[theirs].tolist(), ours
    assert (hov["max_depart_delay_s"] == 0).all() and (hov["mainline_not_inserted"] == 0).all()


def test_sumo_cases_merge_by_sumos_lane_changer_and_report_sumos_safety_counters(compared):
    results = compared[4]
    sumo = results[results["kind"] == "sumo"]
    assert (sumo["merges"] > 0).all() and (sumo["emergency_brakings"] >= 0).all()
    assert sumo["ramp_delay_s"].notna().all()


def test_a_restarted_comparison_runs_nothing_and_gives_the_same_table(compared, monkeypatch):
    comparison, out, table, _, _ = compared

    def refuse(jobs):
        raise AssertionError("a finished comparison ran again")

    monkeypatch.setattr("sumo_hov.experiments.executors.local_executor", refuse)
    again, _, _ = run_comparison(comparison, out, jobs=1, progress=False)
    pd.testing.assert_frame_equal(again, table)


def test_observer_counts_the_mainline_as_inserted_under_the_controller():
    accounting, _ = compare.observer_for(Scenario())
    assert accounting.seen.merges == 0 and not accounting.seen.av_ids


def test_the_command_line_reuses_the_finished_runs_and_prints_the_table(compared, capsys, monkeypatch):
    from sumo_hov.cli.app import main

    out = compared[1]
    monkeypatch.setattr("sumo_hov.experiments.executors.local_executor", lambda jobs: pytest.fail("ran again"))
    argv = ["compare", "--seeds", "2", "--duration", "150", "--tv-grid", "2.5", "--sumo", "sumo_krauss,sumo_acc",
            "--keep-runs", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "| sumo_acc |" in printed and "Paired differences to `hov_tv2.5`" in printed
    assert f"compare: 8 runs in {out} (0 failed)" in printed


def test_the_totals_count_every_scheduled_mainline_vehicle_and_the_unlimited_ramp_has_none(compared):
    comparison, out, _, text, results = compared
    done = results[results["status"] == "done"]
    assert (done["main_scheduled"] == done["main_arrived"] + done["main_running"] + done["main_removed"]
            + done["main_waiting"]).all()  # fmt: skip
    assert (done["main_running"] > 0).all() and (done["main_delay_veh_s"] >= 0).all()
    assert done["ramp_delay_veh_s"].isna().all() and done["total_delay_veh_s"].isna().all()
    assert (done["sumo_version"].str.len() > 0).all()
    assert f"SUMO {done['sumo_version'].iloc[0]};" in text and "Vehicle balance at T_max" in text
