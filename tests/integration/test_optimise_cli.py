"""`sumo-hov optimise` on SUMO: each candidate's mean is that of its runs' rows, runs are shared
by the candidates' seeds (common random numbers) and reused by a restart."""

import json

import pandas as pd
import pytest

from sumo_hov.cli.app import main

pytestmark = pytest.mark.sumo

ARGS = ["optimise", "--param", "t_v", "--range", "0", "4", "--duration", "120", "--points", "3", "--seeds", "2",
        "--max-seeds", "4", "--rounds", "2", "--jobs", "2"]  # fmt: skip


def test_optimise_reports_the_curve_of_its_runs_and_a_restart_runs_nothing(tmp_path, capsys):
    out = tmp_path / "opt"
    assert main([*ARGS, "--out", str(out)]) == 0
    printed, log = capsys.readouterr()
    table = pd.read_parquet(out / "optimise_t_ave_s.parquet")
    rows = pd.DataFrame([json.loads(p.read_text()) for p in (out / "rows").glob("*.json")])
    assert set(table["x"]) == {0.0, 2.0, 4.0} and (rows["status"] == "done").all()
    for _, cand in table.iterrows():  # the curve is the mean of the runs' own rows
        runs = rows[(rows["t_v"] == cand["x"]) & (rows["seed_index"] < cand["n"])]
        assert len(runs) == cand["n"] and runs["t_ave_s"].mean() == pytest.approx(cand["mean"])
    seeds = rows.groupby("seed_index")["seed"].nunique()
    assert (seeds == 1).all()  # seed k is the same demand at every candidate
    best = table.loc[table["best"], "x"].item()
    assert f"minimum at model.t_v = {best:g}" in printed
    assert (out / "optimise_t_ave_s.png").is_file()
    assert main([*ARGS, "--out", str(out)]) == 0  # restart: every run is reused
    again = capsys.readouterr()
    assert "0 run now" in again.err and " run now" in again.err and "1 run now" not in again.err
    pd.testing.assert_frame_equal(pd.read_parquet(out / "optimise_t_ave_s.parquet"), table)


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--param", "backend"], "not a numeric key"),
        (["--range", "3", "1"], "LO < HI"),
        (["--range", "0", "99"], "out of range"),
        (["--metric", "nope"], "--metric"),
        (["--param", "seed"], "seed"),
        (["--seeds", "1"], "--seeds"),
    ],
)
def test_bad_optimise_input_is_exit_2_and_nothing_written(tmp_path, capsys, extra, needle):
    argv = [*ARGS, "--out", str(tmp_path / "opt")]
    for flag in extra[::2]:  # replace the option given in ARGS
        if flag in argv:
            i = argv.index(flag)
            del argv[i : i + (3 if flag == "--range" else 2)]
    assert main([*argv, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err
    assert not (tmp_path / "opt").exists()


def test_a_design_chart_has_one_optimum_per_combination_each_from_its_own_search(tmp_path, capsys):
    out = tmp_path / "chart"
    argv = [*ARGS, "--rounds", "1", "--max-seeds", "2", "--out", str(out), "--over", "v_max=33,38"]
    assert main(argv) == 0
    chart = pd.read_parquet(out / "chart_t_ave_s.parquet")
    assert sorted(chart["v_max"]) == [33, 38]
    for _, row in chart.iterrows():
        own = pd.read_parquet(out / f"v_max={row['v_max']:g}" / "optimise_t_ave_s.parquet")
        assert own.loc[own["best"], "x"].item() == row["best"]
        assert row["lo"] <= row["best"] <= row["hi"]
    assert (out / "chart_t_ave_s.png").is_file()
    assert main([*ARGS, "--out", str(tmp_path / "x"), "--over", "t_v=1,2"]) == 2  # the optimised key itself
