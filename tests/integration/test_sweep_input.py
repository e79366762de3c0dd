"""Sweep input and sweep folders (issue #13): every malformed sweep file or option is exit 2
with one short line naming the file and the key, before anything is written; two sweeps never
share a folder; workers import the package the parent imported; leftovers are cleared."""

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from sumo_hov.cli.app import main
from sumo_hov.experiments.execute import SweepLock
from sumo_hov.experiments.executors import TMP_DIR, worker_command
from sumo_hov.experiments.sweep import load_sweep
from sumo_hov.model.params import ConfigError

GRID = "[grid]\nt_v = [1.0, 2.0]\n[set]\nduration = 20.0\n"

SWEEP_CASES = {
    "nan_timeout": ("timeout_s = nan\n" + GRID, "timeout_s"),
    "inf_timeout": ("timeout_s = inf\n" + GRID, "timeout_s"),
    "empty_base": ('base = ""\n' + GRID, "base"),
    "missing_base": ('base = "nope.toml"\n' + GRID, "base"),
    "grid_over_seed": ("[grid]\nseed = [1, 2, 3]\n", "grid.seed"),
    "seed_in_set": ("[set]\nseed = 3\n[grid]\nt_v = [1.0]\n", "set.seed"),
    "duplicate_points": ("[grid]\nt_v = [1.0, 1.0]\n", "same scenario"),
    "one_key_twice": ("[grid]\nt_v = [1.0]\nmodel.t_v = [2.0]\n", "the same key"),
    "huge_value": ('[grid]\nt_v = ["' + "x" * 1_000_000 + '"]\n', "model.t_v"),
}


@pytest.fixture
def here(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("name", list(SWEEP_CASES))
def test_a_malformed_sweep_file_is_exit_2_with_one_short_line_and_nothing_written(name, here, capsys):
    text, needle = SWEEP_CASES[name]
    (here / "s.toml").write_text(text)
    assert main(["sweep", "s.toml", "--out", "out"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "s.toml" in err and len(err) < 400
    assert not (here / "out").exists()


def test_a_sweep_file_that_is_not_text_is_exit_2(here, capsys):
    (here / "s.toml").write_bytes(bytes(range(256)) * 4)
    assert main(["sweep", "s.toml", "--out", "out"]) == 2
    assert "not UTF-8" in capsys.readouterr().err and not (here / "out").exists()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--jobs", "-1"], "--jobs"),
        (["--jobs", "0"], "--jobs"),
        (["--dask", "htp://host:8786"], "address scheme"),
        (["--dask", "host"], "HOST:PORT"),
    ],  # fmt: skip
)
def test_bad_sweep_options_are_exit_2_before_anything_is_written(argv, needle, here, capsys):
    (here / "s.toml").write_text(GRID)
    assert main(["sweep", "s.toml", "--out", "out", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err
    assert not (here / "out").exists()


def test_dotted_keys_in_a_grid_are_the_qualified_keys_they_spell(here):
    (here / "s.toml").write_text("[grid]\nmodel.t_v = [1.0, 2.0]\n[set]\nrun.duration = 20.0\n")
    sweep = load_sweep(here / "s.toml")
    assert list(sweep.grid) == ["model.t_v"] and len(sweep.runs()) == 2
    assert {r.scenario.model.t_v for r in sweep.runs()} == {1.0, 2.0}
    assert all(r.scenario.run.duration == 20.0 for r in sweep.runs())


def test_a_second_sweep_on_the_same_folder_is_refused_while_the_first_runs(here):
    out = here / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (out / ".lock").write_text(f"{socket.gethostname()}:{holder.pid}")
        with pytest.raises(ConfigError, match=f"in use by PID {holder.pid}"), SweepLock(out):
            pass
    finally:
        holder.kill()
        holder.wait()
    with SweepLock(out):  # the holder is gone: its lock is taken over
        assert (out / ".lock").read_text() == f"{socket.gethostname()}:{os.getpid()}"
    assert not (out / ".lock").exists()


def test_workers_import_the_package_the_parent_imported_not_the_current_folders(here):
    """A decoy ``sumo_hov`` in the current folder (another checkout) is not what a worker runs."""
    decoy = here / "sumo_hov"
    decoy.mkdir()
    (decoy / "__init__.py").write_text("")
    (decoy / "worker.py").write_text("import sys\nprint('DECOY', file=sys.stderr)\nsys.exit(7)\n")
    cmd, env = worker_command(str(here / "spec.json"), str(here / "row.json"))
    (here / "spec.json").write_text(json.dumps({"out": str(here / "r"), "scenario": {}, "row": {}}))
    probe = subprocess.run([*cmd[:2], "-c", "import sumo_hov, sys; print(sumo_hov.__file__)"], env=env,
                           capture_output=True, text=True, cwd=here)  # fmt: skip
    import sumo_hov

    assert Path(probe.stdout.strip()).resolve() == Path(sumo_hov.__file__).resolve()
    run = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=here)
    assert "DECOY" not in run.stderr and run.returncode != 7


def test_a_restarted_sweep_clears_what_a_killed_one_left_in_flight(here):
    (here / "s.toml").write_text("[grid]\nt_v = [1.0]\n[set]\nduration = 20.0\n")
    tmp = here / "out" / "runs" / TMP_DIR
    tmp.mkdir(parents=True)
    (tmp / "tmpabc.json").write_text("{}")
    (tmp / "tmpabc.json.row").write_text("{}")
    assert main(["sweep", "s.toml", "--out", "out", "--jobs", "1"]) in (0, 1)
    assert list(tmp.iterdir()) == []


def test_run_out_never_overwrites_a_file_it_did_not_create(here, capsys):
    exp = here / "exp"
    exp.mkdir()
    mine = "# my own notes\nt_v = 1.0\n[run]\nduration = 20.0\n"
    (exp / "scenario.toml").write_text(mine)
    assert main(["run", "exp/scenario.toml", "--out", "exp"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "scenario.toml" in err and "another folder" in err
    assert (exp / "scenario.toml").read_text() == mine and sorted(p.name for p in exp.iterdir()) == ["scenario.toml"]
    # a folder of sumo-hov's own earlier run is run into again
    assert main(["run", "exp/scenario.toml", "--out", "again"]) == 0
    assert main(["run", "exp/scenario.toml", "--out", "again"]) == 0


@pytest.fixture(scope="module")
def finished_sweep(tmp_path_factory):
    """A finished two-point sweep (20 s runs) with a dotted grid key."""
    folder = tmp_path_factory.mktemp("sweep")
    (folder / "s.toml").write_text("[grid]\nmodel.t_v = [1.0, 2.0]\n[set]\nrun.duration = 20.0\n")
    assert main(["sweep", str(folder / "s.toml"), "--out", str(folder / "out"), "--jobs", "2"]) == 0
    return folder / "out"


def test_plot_and_report_read_a_sweep_with_dotted_grid_keys(finished_sweep, capsys):
    assert main(["report", str(finished_sweep)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    rows = [line for line in lines if line.startswith("|")]
    assert len(rows) == 4 and rows[0].startswith("| t_v | n |")
    assert [line.split("|")[1].strip() for line in rows[2:]] == ["1", "2"]
    assert lines[-1] == "Mean ± 95% half-width (Student t) over the seeds; counts are means per run."
    assert main(["plot", str(finished_sweep)]) == 0
    assert any(p.suffix == ".png" for p in (finished_sweep / "figures").iterdir())


@pytest.mark.parametrize(
    "damage",
    [
        "truncated_summary",
        "truncated_row",
        "row_missing_columns",
        "damaged_plan",
        "missing_sweep_file",
        "all_failed",
        "not_a_sweep",
    ],  # fmt: skip
)
@pytest.mark.parametrize("command", ["plot", "report"])
def test_plot_and_report_on_a_damaged_sweep_folder_are_exit_2_with_one_line(finished_sweep, tmp_path, damage,
                                                                             command, capsys):  # fmt: skip
    import shutil

    import pandas as pd

    folder = tmp_path / "copy"
    shutil.copytree(finished_sweep, folder)
    rows = sorted((folder / "rows").glob("*.json"))
    if damage == "truncated_summary":  # a folder of an older sumo-hov (no plan.json) is read from its tables
        (folder / "plan.json").unlink()
        data = (folder / "summary.parquet").read_bytes()
        (folder / "summary.parquet").write_bytes(data[: len(data) // 2])
    elif damage == "truncated_row":
        rows[0].write_text(rows[0].read_text()[:40])
    elif damage == "row_missing_columns":
        for row in rows:
            data = json.loads(row.read_text())
            row.write_text(json.dumps({"run_id": data["run_id"], "status": "done", "t_v": data["t_v"]}))
    elif damage == "damaged_plan":
        (folder / "plan.json").write_text('{"keys": ["t_v"], "runs": 3}')
    elif damage == "missing_sweep_file":
        (folder / "sweep.toml").unlink()
    elif damage == "all_failed":
        for row in rows:
            row.write_text(json.dumps({**json.loads(row.read_text()), "status": "failed"}))
        results = pd.read_parquet(folder / "results.parquet")
        results["status"] = "failed"
        results.to_parquet(folder / "results.parquet")
    else:
        folder = tmp_path / "empty"
        folder.mkdir()
    assert main([command, str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(folder) in err


@pytest.mark.parametrize("command", ["plot", "report"])
def test_plot_and_report_on_a_partial_sweep_show_what_is_done_and_list_the_rest(finished_sweep, tmp_path, command,
                                                                                capsys):  # fmt: skip
    """A sweep still running or stopped (a row not yet written, the tables from before): what is
    done is shown, and the points with runs missing are listed."""
    import shutil

    folder = tmp_path / "partial"
    shutil.copytree(finished_sweep, folder)
    (folder / "summary.parquet").unlink()
    (folder / "results.parquet").unlink()
    plan = json.loads((folder / "plan.json").read_text())
    second = next(run["run_id"] for run in plan["runs"] if run["t_v"] == 2.0)
    (folder / "rows" / f"{second}.json").unlink()
    assert main([command, str(folder)]) == 0
    out, err = capsys.readouterr()
    note = "partial sweep: 1 of 2 runs done; not done: t_v=2: 0 of 1"
    if command == "report":
        lines = out.strip().splitlines()
        assert [line.split("|")[1].strip() for line in lines[2:3]] == ["1"] and note in lines[-1]
    else:
        assert note in err and any(p.suffix == ".png" for p in (folder / "figures").iterdir())


def test_a_restart_stops_the_workers_a_killed_sweep_left_running_and_only_those(tmp_path):
    """A worker of a killed sweep would run its run again beside the restart's: it is stopped;
    a process that merely reuses a recorded PID is not (review)."""
    import time

    from sumo_hov.experiments.executors import stop_orphans

    tmp = tmp_path / TMP_DIR
    tmp.mkdir()
    sleep = "import time; time.sleep(60)"
    orphan = subprocess.Popen([sys.executable, "-c", sleep, "sumo_hov.experiments.worker"], start_new_session=True)
    other = subprocess.Popen([sys.executable, "-c", sleep], start_new_session=True)
    try:
        (tmp / "a.json.pid").write_text(str(orphan.pid))
        (tmp / "b.json.pid").write_text(str(other.pid))
        assert stop_orphans(tmp) == 1
        deadline = time.time() + 10
        while orphan.poll() is None and time.time() < deadline:
            time.sleep(0.05)
        assert orphan.poll() is not None and other.poll() is None
    finally:
        for proc in (orphan, other):
            proc.kill()
            proc.wait()


@pytest.mark.parametrize(
    "address", ["tcp://127.0.0.1:8786", "127.0.0.1:8786", "tls://sched.example:8786", "inproc://10.0.0.1/4242/1"]
)
def test_every_address_form_dask_accepts_passes_the_check(address):
    from sumo_hov.experiments.batch import check_dask_address

    check_dask_address(address)  # raises ConfigError if refused
