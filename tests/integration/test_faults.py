"""Faults a sweep survives (issue #13): a worker killed by a signal, a Dask worker killed
mid-sweep, an unreachable scheduler, a full disk. Each is injected for real (a signal to the
process, a file-size limit), not simulated by a mock."""

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from sumo_hov.analysis.tables import RESULTS, ROWS
from sumo_hov.experiments.batch import run_sweep
from sumo_hov.experiments.executors import TMP_DIR
from sumo_hov.experiments.sweep import load_sweep

ROOT = Path(__file__).resolve().parents[2]

SWEEP = """
base = "default"
seeds = 1
base_seed = 5
[set]
duration = {duration}
[grid]
t_v = [0.0, 1.0, 2.0]
"""

COMPARED = ["run_id", "point", "seed", "status", "t_ave_s", "a_tot", "d_tot", "merge_rate_per_s", "collisions"]


def _sweep(tmp_path: Path, duration: float = 60.0):
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP.format(duration=duration))
    return load_sweep(path)


def _workers(out: Path) -> list[int]:
    """PIDs of the workers in flight (their .pid files beside their specs)."""
    pids = []
    for pid_file in (out / "runs" / TMP_DIR).glob("*.pid") if (out / "runs" / TMP_DIR).is_dir() else ():
        with contextlib.suppress(OSError, ValueError):
            pids.append(int(pid_file.read_text()))
    return pids


def _kill_workers_as_they_start(out: Path, signals: list[int], done: threading.Event) -> list[int]:
    """Send each signal to the next worker that starts; return the PIDs hit."""
    hit: list[int] = []

    def killer() -> None:
        pending = list(signals)
        while pending and not done.is_set():
            for pid in _workers(out):
                if pid not in hit and pending:
                    time.sleep(0.3)  # inside the run: SUMO is loading or stepping
                    try:
                        os.kill(pid, pending[0])
                    except ProcessLookupError:
                        continue
                    hit.append(pid)
                    pending.pop(0)
            time.sleep(0.02)

    threading.Thread(target=killer, daemon=True).start()
    return hit


@pytest.mark.sumo
def test_a_worker_killed_by_a_signal_is_a_failed_row_naming_the_signal_and_the_sweep_goes_on(tmp_path):
    sweep, out, done = _sweep(tmp_path), tmp_path / "out", threading.Event()
    hit = _kill_workers_as_they_start(out, [signal.SIGSEGV, signal.SIGKILL], done)
    counts = run_sweep(sweep, out, jobs=1, progress=False)
    done.set()
    assert len(hit) == 2
    results = pd.read_parquet(out / RESULTS)
    assert counts == {"runs": 3, "ran": 3, "kept": 0, "failed": 2}
    errors = sorted(results.loc[results["status"] == "failed", "error"])
    assert errors == ["worker killed by SIGKILL (killed by a user or out of memory)", "worker killed by SIGSEGV"]
    assert (results["status"] == "done").sum() == 1
    # nothing of the killed runs is left in flight, and a restart with --retry-failed completes them
    assert not list((out / "runs" / TMP_DIR).iterdir())
    counts = run_sweep(sweep, out, jobs=1, retry_failed=True, progress=False)
    assert counts == {"runs": 3, "ran": 2, "kept": 1, "failed": 0}


def _ppid(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


@pytest.mark.sumo
def test_a_dask_worker_killed_mid_sweep_loses_no_row_and_the_table_equals_a_local_sweep(tmp_path):
    distributed = pytest.importorskip("distributed")
    sweep = _sweep(tmp_path, duration=150.0)
    run_sweep(sweep, tmp_path / "local", jobs=2, progress=False)

    out, done, killed = tmp_path / "dask", threading.Event(), []

    def kill_a_dask_worker() -> None:  # the Dask worker process that runs the first run in flight
        while not done.is_set():
            for pid in _workers(out):
                try:
                    time.sleep(0.5)
                    os.kill(_ppid(pid), signal.SIGKILL)
                    killed.append(pid)
                    return
                except (OSError, ValueError):
                    continue
            time.sleep(0.02)

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        threading.Thread(target=kill_a_dask_worker, daemon=True).start()
        counts = run_sweep(sweep, out, dask=c.scheduler_address, progress=False)
        done.set()
    assert killed, "no Dask worker was killed"
    assert counts["runs"] == 3 and counts["failed"] == 0
    local = pd.read_parquet(tmp_path / "local" / RESULTS)[COMPARED]
    dask = pd.read_parquet(out / RESULTS)[COMPARED]
    pd.testing.assert_frame_equal(local, dask)
    # the killed task's worker stopped itself (its parent was gone), so no copy outlived it
    deadline = time.time() + 5
    while time.time() < deadline and Path(f"/proc/{killed[0]}").exists():
        time.sleep(0.1)
    assert not Path(f"/proc/{killed[0]}/cmdline").exists() or not Path(f"/proc/{killed[0]}/cmdline").read_bytes()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_scheduler_fails_before_any_run_with_exit_1_and_one_line(tmp_path):
    pytest.importorskip("distributed")
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(SWEEP.format(duration=20.0))
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "sumo_hov", "sweep", str(sweep_file), "--out", str(out),
         "--dask", f"tcp://127.0.0.1:{_free_port()}"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("sumo-hov:")]
    assert len(lines) == 1 and "cannot reach the Dask scheduler" in lines[0] and "Traceback" not in proc.stderr
    assert "connection refused" in lines[0]  # at once, not after Dask's retries
    assert not out.exists()  # nothing written


def test_only_a_port_that_refuses_at_once_is_failed_before_dask_tries():
    from sumo_hov.experiments.executors import _refused

    with socket.socket() as listening:
        listening.bind(("127.0.0.1", 0))
        listening.listen()
        port = listening.getsockname()[1]
        assert not _refused(f"tcp://127.0.0.1:{port}") and not _refused(f"127.0.0.1:{port}")
    assert _refused(f"tcp://127.0.0.1:{port}")  # closed now: nothing listens
    assert not _refused(f"tls://127.0.0.1:{port}")  # other schemes are Dask's to try


def _limited(limit_bytes: int):
    def preexec() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return preexec


@pytest.mark.sumo
@pytest.mark.parametrize("limit_kb", [1, 5])
def test_a_full_disk_leaves_no_half_written_row_or_result_and_says_what_failed(tmp_path, limit_kb):
    """A file-size limit stands in for a full disk: every write past it fails (EFBIG). At 1 kB
    no row can be written (the sweep stops at the first); at 5 kB the network fits, the route
    file does not (every run fails, its row is written, the tables are not). Either way no row,
    result or table is half-written, and a restart without the limit completes the sweep."""
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(SWEEP.format(duration=60.0))
    out = tmp_path / "out"
    argv = [sys.executable, "-m", "sumo_hov", "sweep", str(sweep_file), "--out", str(out), "--jobs", "1"]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=300, cwd=tmp_path,
                          preexec_fn=_limited(limit_kb * 1024))  # fmt: skip
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    said = [line for line in proc.stderr.splitlines() if line.startswith("sumo-hov:")]
    assert len(said) == 1 and "writing the output failed" in said[0] and "File too large" in said[0], proc.stderr
    rows = list((out / ROWS).glob("*.json")) if (out / ROWS).is_dir() else []
    for row in rows:  # every row there is whole
        data = json.loads(row.read_text())
        assert data["status"] in ("done", "failed")
        if data["status"] == "failed":  # the row says what failed
            assert "File too large" in data["error"] or "SIGXFSZ" in data["error"], data["error"]
    for result in out.glob("runs/*/result.json"):
        json.loads(result.read_text())
    for table in out.glob("*.parquet"):
        pd.read_parquet(table)
    assert not list(out.rglob(".*.tmp"))  # no temporary file left behind
    # without the limit, a restart (failed runs retried) completes the sweep
    proc = subprocess.run([*argv, "--retry-failed"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    results = pd.read_parquet(out / RESULTS)
    assert len(results) == 3 and (results["status"] == "done").all()


def test_a_cut_sumo_output_fails_the_run_instead_of_giving_metrics_of_part_of_it(tmp_path):
    """SUMO's outputs cut by a full disk are never read as a shorter run: the XML is unclosed."""
    import xml.etree.ElementTree as ET

    from sumo_hov.sumo.outputs import count_collisions, read_trips

    whole = '<tripinfos>\n  <tripinfo id="main.0" timeLoss="1.0" duration="60" routeLength="1900" departDelay="0"/>\n'
    (tmp_path / "trips.xml").write_text(whole + "</tripinfos>\n")
    assert read_trips(tmp_path / "trips.xml", "main", 38.0).ids == ["main.0"]
    for cut in (len(whole), len(whole) - 7):
        (tmp_path / "trips.xml").write_text(whole[:cut])
        with pytest.raises(ET.ParseError):
            read_trips(tmp_path / "trips.xml", "main", 38.0)
    (tmp_path / "collisions.xml").write_text('<collisions>\n  <collision time="1"/>\n')
    with pytest.raises(ET.ParseError):
        count_collisions(tmp_path / "collisions.xml")


def test_a_run_lock_waits_for_a_live_holder_takes_over_a_dead_one_and_times_out(tmp_path):
    """Two copies of a run never write one folder (sumo_hov.experiments.worker.RunLock)."""
    from sumo_hov.experiments.executors import run_lock_path
    from sumo_hov.experiments.worker import RunLock

    out = tmp_path / "runs" / "abc"
    lock = run_lock_path(out)
    lock.parent.mkdir(parents=True)
    host = socket.gethostname()
    # a dead holder of this host (no such worker): taken over at once, and released after
    lock.write_text(f"{host}:999999999")
    with RunLock(out, wait_s=5.0):
        assert lock.read_text() == f"{host}:{os.getpid()}"
    assert not lock.exists()
    # a live holder: waited for, then a clean error
    from sumo_hov.experiments.executors import is_worker

    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)", "sumo_hov.experiments.worker"])
    try:
        deadline = time.time() + 10
        while not is_worker(holder.pid) and time.time() < deadline:  # exec'd
            time.sleep(0.01)
        lock.write_text(f"{host}:{holder.pid}")
        started = time.monotonic()
        with pytest.raises(RuntimeError, match="still in use"), RunLock(out, wait_s=0.5):
            pass
        assert time.monotonic() - started >= 0.5
        # the holder ends: the waiter gets the lock
        waiter_done = threading.Event()

        def wait_then_hold() -> None:
            with RunLock(out, wait_s=10.0):
                waiter_done.set()

        thread = threading.Thread(target=wait_then_hold)
        thread.start()
        time.sleep(0.3)
        assert not waiter_done.is_set()
        holder.kill()
        holder.wait()
        thread.join(5)
        assert waiter_done.is_set()
    finally:
        holder.kill()
        holder.wait()
    # a holder on another host is never taken over
    lock.write_text("elsewhere:1")
    with pytest.raises(RuntimeError, match="elsewhere"), RunLock(out, wait_s=0.3):
        pass


def test_a_worker_whose_parent_is_gone_stops_itself(tmp_path):
    """The watch of sumo_hov.experiments.worker: an orphaned worker exits within WATCH_S."""
    code = (
        "import os, sys, time\n"
        "from sumo_hov.experiments.worker import watch_parent\n"
        "child = os.fork()\n"
        "if child == 0:\n"
        "    watch_parent(os.getppid(), period=0.05)\n"
        "    print(os.getpid(), flush=True)\n"
        "    time.sleep(30)\n"
        "    os._exit(0)\n"
        "time.sleep(0.5)\n"
        "os._exit(0)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30)
    orphan = int(proc.stdout.split()[0])
    deadline = time.time() + 5
    while time.time() < deadline and Path(f"/proc/{orphan}").exists():
        status = Path(f"/proc/{orphan}/status").read_text() if Path(f"/proc/{orphan}/status").exists() else ""
        if "State:\tZ" in status:
            break
        time.sleep(0.05)
    alive = Path(f"/proc/{orphan}/status").exists() and "State:\tZ" not in Path(f"/proc/{orphan}/status").read_text()
    assert not alive
