"""Sweeps: grid expansion, seeds, restart, failures, Dask, plots."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from sumo_hov.analysis.plots import plot_sweep_folder
from sumo_hov.analysis.studies import ablation_table
from sumo_hov.analysis.tables import RESULTS, ROWS, SUMMARY, summarise
from sumo_hov.experiments.batch import run_sweep
from sumo_hov.experiments.sweep import derive_seeds, load_sweep
from sumo_hov.model.params import ConfigError

ROOT = Path(__file__).resolve().parents[2]


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return path


SMALL = """
base = "default"
seeds = 2
base_seed = 7
[set]
duration = 40.0
[grid]
t_v = [0.0, 2.5]
"""


def test_grid_expands_to_every_combination_times_seeds(tmp_path):
    sweep = load_sweep(
        _write(tmp_path, SMALL.replace("t_v = [0.0, 2.5]", "t_v = [0.0, 2.5]\nv_max = [33.0, 35.0, 38.0]"))
    )
    runs = sweep.runs()
    assert len(runs) == 2 * 3 * 2
    assert len({r.run_id for r in runs}) == len(runs)
    assert {(r.scenario.model.t_v, r.scenario.model.v_max) for r in runs} == {
        (t, v) for t in (0.0, 2.5) for v in (33.0, 35.0, 38.0)
    }
    assert all(r.scenario.run.duration == 40.0 for r in runs)


def test_seeds_are_derived_deterministically_and_shared_by_every_point(tmp_path):
    assert derive_seeds(7, 5) == derive_seeds(7, 5)
    assert derive_seeds(7, 5) != derive_seeds(8, 5)
    assert len(set(derive_seeds(7, 25))) == 25
    sweep = load_sweep(_write(tmp_path, SMALL))
    by_point = {}
    for r in sweep.runs():
        by_point.setdefault(r.point, []).append(r.seed)
    assert by_point[0] == by_point[1] == derive_seeds(7, 2)


def test_the_shipped_figure_sweeps_hold_the_papers_protocol():
    fig3 = load_sweep(ROOT / "scenarios" / "fig3.toml")
    assert fig3.grid["t_v"] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
    assert fig3.seeds == 25 and fig3.base.run.duration == 20000.0
    assert (fig3.base.demand.l_plat, fig3.base.demand.n_plat) == (5.0, 6)
    fig5 = load_sweep(ROOT / "scenarios" / "fig5.toml")
    assert (fig5.base.demand.l_plat, fig5.base.demand.n_plat) == (10.0, 2)
    assert fig5.grid == {"v_max": [33.0, 34.0, 35.0, 36.0, 37.0, 38.0], "t_v": [0.0, 2.5]}
    quick = fig3.with_quick()
    assert quick.seeds == 2 and quick.runs()[0].scenario.run.duration == 1000.0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[grid]\nt_vv = [1.0]", "t_vv: unknown key"),
        ("[grid]\nt_v = 1.0", "expected a non-empty list"),
        ("seeds = 0\n[grid]\nt_v = [1.0]", "seeds"),
        ("speed = 3\n[grid]\nt_v = [1.0]", "unknown key"),
        ("[grid]\nt_v = [-1.0]", "model.t_v"),
        ("base = 'nope.toml'\n[grid]\nt_v = [1.0]", "no such file"),
        ("seeds = 2", r"\[grid\]"),
    ],
)
def test_invalid_sweep_files_are_rejected_up_front(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_sweep(_write(tmp_path, text))


def test_summary_gives_mean_and_a_95_percent_interval_per_point():
    frame = pd.DataFrame(
        {"t_v": [0.0, 0.0, 0.0, 2.5, 2.5, 2.5], "t_ave_s": [1.0, 2.0, 3.0, 5.0, 5.0, 5.0], "status": ["done"] * 6}
    )
    summary = summarise(frame, ["t_v"]).set_index("t_v")
    assert summary.loc[0.0, "t_ave_s"] == 2.0
    assert summary.loc[0.0, "t_ave_s_ci95"] == pytest.approx(4.302653 * 1.0 / 3**0.5, rel=1e-5)
    assert summary.loc[2.5, "t_ave_s_ci95"] == 0.0
    assert summary.loc[0.0, "n"] == 3


def test_plots_are_drawn_from_a_small_results_table(tmp_path):
    rows = []
    for t_v in (0.0, 2.5):
        for seed in (1, 2):
            rows.append(
                {
                    "t_v": t_v,
                    "duration": 100.0,
                    "status": "done",
                    "t_ave_s": 0.01 * seed,
                    "a_tot": 0.1,
                    "d_tot": 0.05,
                    "merge_rate_per_s": 0.05 + t_v / 100,
                }
            )
    results = pd.DataFrame(rows)
    results.to_parquet(tmp_path / RESULTS)
    summarise(results, ["t_v"]).to_parquet(tmp_path / SUMMARY)
    (tmp_path / "sweep.toml").write_text('figure = "fig3"\n[grid]\nt_v = [0.0, 2.5]\n')
    paths = plot_sweep_folder(tmp_path)
    assert {p.suffix for p in paths} == {".png", ".svg"}
    assert all(p.stat().st_size > 1000 for p in paths)


@pytest.mark.sumo
def test_sweep_writes_one_row_per_run_and_the_tables(tmp_path):
    sweep = load_sweep(_write(tmp_path, SMALL))
    counts = run_sweep(sweep, tmp_path / "out", jobs=2, progress=False, csv=True)
    assert counts == {"runs": 4, "ran": 4, "kept": 0, "failed": 0}
    results = pd.read_parquet(tmp_path / "out" / RESULTS)
    assert len(results) == 4 and set(results["status"]) == {"done"}
    for column in ("run_id", "seed", "t_v", "v_max", "l_plat", "t_ave_s", "a_tot", "merges", "wall_time_s"):
        assert column in results
    assert (tmp_path / "out" / "results.csv").exists()
    summary = pd.read_parquet(tmp_path / "out" / SUMMARY)
    assert list(summary["n"]) == [2, 2]
    again = run_sweep(sweep, tmp_path / "out", jobs=2, progress=False)
    assert again == {"runs": 4, "ran": 0, "kept": 4, "failed": 0}


@pytest.mark.sumo
def test_a_sweep_takes_over_the_identical_runs_of_another_and_its_tables_equal_a_fresh_one(tmp_path):
    """reproduce all: Fig. 4 at v_max 38 m/s is Fig. 3 at T_v 0 and 2.5 s; such runs are run once."""
    first = load_sweep(_write(tmp_path, SMALL))
    run_sweep(first, tmp_path / "first", jobs=2, progress=False)
    second_text = SMALL.replace("t_v = [0.0, 2.5]", "t_v = [2.5]\nv_max = [33.0, 38.0]")
    second = load_sweep(_write(tmp_path, second_text))
    counts = run_sweep(second, tmp_path / "shared", jobs=2, progress=False, reuse=[tmp_path / "first"])
    assert counts == {"runs": 4, "ran": 2, "kept": 2, "failed": 0}  # v_max 38 at T_v 2.5: both seeds taken over
    fresh = run_sweep(second, tmp_path / "fresh", jobs=2, progress=False)
    assert fresh["ran"] == 4
    shared, alone = (
        pd.read_parquet(tmp_path / name / RESULTS).drop(columns="wall_time_s") for name in ("shared", "fresh")
    )
    pd.testing.assert_frame_equal(shared, alone)  # the same rows, point and seed index included
    taken = set(shared.loc[shared["v_max"] == 38.0, "run_id"])
    assert all((tmp_path / "shared" / "runs" / rid / "result.json").is_file() for rid in taken)
    # a failed or missing run in the other folder is run, not taken over
    (tmp_path / "first" / ROWS / f"{sorted(taken)[0]}.json").write_text(json.dumps({"run_id": sorted(taken)[0],
                                                                                   "status": "failed"}))  # fmt: skip
    again = run_sweep(second, tmp_path / "third", jobs=2, progress=False, reuse=[tmp_path / "first"])
    assert again == {"runs": 4, "ran": 3, "kept": 1, "failed": 0}


@pytest.mark.sumo
def test_a_killed_sweep_resumes_with_exactly_the_missing_runs(tmp_path):
    text = SMALL.replace("seeds = 2", "seeds = 3").replace("duration = 40.0", "duration = 150.0")
    path = _write(tmp_path, text)
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sumo_hov", "sweep", str(path), "--jobs", "1", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / ROWS).glob("*.json")) if (out / ROWS).exists() else []) < 2:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.read_text() for p in (out / ROWS).glob("*.json")}
    assert 2 <= len(before) < 6
    sweep = load_sweep(path)
    counts = run_sweep(sweep, out, jobs=2, progress=False)
    assert counts["runs"] == 6 and counts["ran"] == 6 - len(before) and counts["failed"] == 0
    results = pd.read_parquet(out / RESULTS)
    assert sorted(results["run_id"]) == sorted(r.run_id for r in sweep.runs())
    for name, text in before.items():  # rows already written are untouched
        assert (out / ROWS / name).read_text() == text


@pytest.mark.sumo
def test_a_failing_run_is_recorded_and_the_rest_complete(tmp_path, monkeypatch):
    # corrupt one run's spec so that its worker raises
    sweep = load_sweep(_write(tmp_path, SMALL))
    import sumo_hov.experiments.executors as executors

    real = executors.run_in_subprocess

    def flaky(spec, timeout_s):
        if spec["row"]["t_v"] == 2.5 and spec["row"]["seed_index"] == 0:
            spec = {**spec, "scenario": {**spec["scenario"], "run": {**spec["scenario"]["run"], "step_length": "x"}}}
        return real(spec, timeout_s)

    monkeypatch.setattr(executors, "run_in_subprocess", flaky)
    counts = run_sweep(sweep, tmp_path / "out", jobs=2, progress=False)
    assert counts["failed"] == 1 and counts["runs"] == 4
    results = pd.read_parquet(tmp_path / "out" / RESULTS)
    failed = results[results["status"] == "failed"]
    assert len(failed) == 1 and "run.step_length" in failed["error"].iloc[0]
    assert (results["status"] == "done").sum() == 3


@pytest.mark.sumo
def test_a_run_over_the_time_limit_is_recorded_as_failed(tmp_path):
    # 2,000 simulated seconds take several seconds of wall time: far over the limit
    slow = SMALL.replace("[set]", "timeout_s = 0.5\n[set]").replace("duration = 40.0", "duration = 2000.0")
    sweep = load_sweep(_write(tmp_path, slow))
    counts = run_sweep(sweep, tmp_path / "out", jobs=2, progress=False)
    assert counts["failed"] == 4
    results = pd.read_parquet(tmp_path / "out" / RESULTS)
    assert results["error"].str.contains("time limit").all()


@pytest.mark.sumo
def test_a_dask_local_cluster_sweep_equals_the_local_one(tmp_path):
    sweep = load_sweep(_write(tmp_path, SMALL))
    run_sweep(sweep, tmp_path / "local", jobs=2, progress=False)
    run_sweep(sweep, tmp_path / "dask", dask_local=True, progress=False)
    drop = ["wall_time_s"]
    local = pd.read_parquet(tmp_path / "local" / RESULTS).drop(columns=drop)
    dask = pd.read_parquet(tmp_path / "dask" / RESULTS).drop(columns=drop)
    pd.testing.assert_frame_equal(local, dask)
    rows = [json.loads(p.read_text()) for p in (tmp_path / "dask" / ROWS).glob("*.json")]
    assert len(rows) == 4


def test_the_summary_prints_as_a_markdown_table(tmp_path):
    from sumo_hov.analysis.plots import summary_markdown

    frame = pd.DataFrame({"t_v": [0.0, 0.0, 2.5, 2.5], "t_ave_s": [0.1, 0.2, 0.01, 0.02], "status": ["done"] * 4})
    summarise(frame, ["t_v"]).to_parquet(tmp_path / SUMMARY)
    frame.to_parquet(tmp_path / "results.parquet")
    (tmp_path / "sweep.toml").write_text("[grid]\nt_v = [0.0, 2.5]\n")
    table = summary_markdown(tmp_path)
    assert table.splitlines()[0].startswith("| t_v | n | t_ave [s]")
    assert "| 0 | 2 | 0.1500 ± 0.6353 |" in table


def test_a_variant_sweep_runs_and_tables_carry_the_variant(tmp_path):
    from helpers import VARIANTS

    sweep = load_sweep(_write(tmp_path, VARIANTS.replace("seeds = 2", "seeds = 1").replace("[0.0, 2.5]", "[2.5]")))
    counts = run_sweep(sweep, tmp_path / "out", jobs=2, progress=False)
    assert counts == {"runs": 3, "ran": 3, "kept": 0, "failed": 0}
    results = pd.read_parquet(tmp_path / "out" / RESULTS)
    assert sorted(results["variant"]) == ["default", "late_refill", "printed"]
    table = ablation_table(results)
    assert set(table["variant"]) == {"printed", "late_refill"} and (table["n"] == 1).all()
