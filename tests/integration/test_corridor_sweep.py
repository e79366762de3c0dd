"""Sweeps over a corridor sumo-hov did not write (issue #24): a sweep file whose base is a
.sumocfg and its AV lane, 2 T_v x 2 seeds, killed and resumed, then plot and report."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from sumo_hov.analysis.tables import RESULTS, ROWS
from sumo_hov.model.params import ConfigError, ModelParams
from sumo_hov.scenario import motorway as mw

pytestmark = pytest.mark.sumo

SWEEP = """seeds = 2
[corridor]
sumocfg = "motorway.sumocfg"
av_lane_from = "-4711#0_0"
av_types = ["cav"]
ramp_types = ["cav_ramp"]
duration = 120.0
[set]
v_max = 36.11
[grid]
t_v = [0.0, 2.5]
"""


@pytest.fixture(scope="module")
def corridor(tmp_path_factory):
    spec, folder = mw.MotorwaySpec(), tmp_path_factory.mktemp("corridor_sweep")
    mw.build(folder, spec)
    mw.write_config(folder, spec, mw.MotorwayDemand(), ModelParams(v_max=mw.MOTORWAY_SPEED), 300.0)
    return folder


def _rows(out):
    return list((out / ROWS).glob("*.json")) if (out / ROWS).exists() else []


def test_a_corridor_sweep_runs_is_killed_resumes_and_plot_and_report_draw_it(corridor, tmp_path, capsys):
    from sumo_hov.cli import main
    from sumo_hov.experiments.batch import run_sweep
    from sumo_hov.experiments.sweep import load_sweep

    path = corridor / "tv.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    err = tmp_path / "stderr.txt"
    with err.open("w") as stderr:
        command = [sys.executable, "-m", "sumo_hov", "sweep", str(path), "--jobs", "1", "--out", str(out)]
        proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=stderr, start_new_session=True)
    deadline = time.time() + 900  # a loaded machine: the first row can take minutes
    while time.time() < deadline and len(_rows(out)) < 1:
        assert proc.poll() is None or _rows(out), f"the sweep ended before its first row: {err.read_text()}"
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.read_text() for p in _rows(out)}
    assert 1 <= len(before) < 4
    sweep = load_sweep(path)
    counts = run_sweep(sweep, out, jobs=2, progress=False)
    assert counts == {"runs": 4, "ran": 4 - len(before), "kept": len(before), "failed": 0}
    results = pd.read_parquet(out / RESULTS)
    assert sorted(results["t_v"]) == [0.0, 0.0, 2.5, 2.5] and (results["collisions"] == 0).all()
    assert (results["removed_vehicles"] == 0).all() and (results["co2_kg"] > 0).all()
    seeds = results.groupby("t_v")["seed"].apply(sorted)
    assert seeds[0.0] == seeds[2.5]  # common seeds at every point: SUMO's --seed
    result = json.loads((out / "runs" / results["run_id"][0] / "result.json").read_text())
    assert result["seed"] == results["seed"][0] and result["params"]["t_v"] == results["t_v"][0]
    assert main(["plot", str(out)]) == 0 and (out / "figures" / "sweep.png").is_file()
    assert main(["report", str(out)]) == 0 and "| t_v | n |" in capsys.readouterr().out


@pytest.mark.parametrize("edit, message", [
    ('base = "x.toml"\n', "not both"),
    ("[grid]\nt_v = [0.0, 2.5]", "[grid]\nl_plat = [3, 5]", ),
    ('av_lane_from = "-4711#0_0"\n', "give the AV lane"),
    ('sumocfg = "motorway.sumocfg"', "does not exist"),
])  # fmt: skip
def test_a_corridor_sweep_file_is_checked_with_one_line_errors(corridor, tmp_path, edit, message):
    from sumo_hov.experiments.sweep import load_sweep

    if edit.startswith("base"):
        text = edit + SWEEP
    elif edit.startswith("[grid]"):
        text, message = SWEEP.replace(edit, message), "model keys only"
    elif edit.startswith("av_lane_from"):
        text = SWEEP.replace(edit, "")
    else:
        text = SWEEP.replace(edit, 'sumocfg = "nope.sumocfg"')
    path = corridor / f"bad{abs(hash(edit))}.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message.replace("[", r"\[")):
        load_sweep(path)
