"""Executors of a sweep: each run in a fresh Python process (libsumo holds one simulation
per process), on a local pool of child processes or as Dask tasks that start the same child."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from concurrent import futures
from pathlib import Path
from typing import Any

import sumo_hov
from sumo_hov.files import exit_status
from sumo_hov.model.params import ConfigError

TMP_DIR = ".tmp"
"""Folder, beside the run folders of a sweep, of the specs, rows and locks of the runs in flight."""
Executor = Callable[[list[dict[str, Any]], float], Iterable[dict[str, Any]]]
"""Runs specs with a per-run time limit [s]; yields each run's row as it ends."""
PARENT_ENV = "SUMO_HOV_PARENT_PID"
"""The PID a worker watches: when that process is gone, the worker stops (sumo_hov.experiments.worker)."""


def worker_command(spec_path: str, row_path: str) -> tuple[list[str], dict[str, str]]:
    """The worker's command line and environment: the package this process imported, not
    whatever ``sumo_hov`` the current folder holds (``-P``: nothing is put before the path;
    the parent's package root comes first on ``PYTHONPATH``)."""
    root = str(Path(sumo_hov.__file__).resolve().parent.parent)
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env[PARENT_ENV] = str(os.getpid())
    return [sys.executable, "-P", "-m", "sumo_hov.experiments.worker", spec_path, row_path], env


def run_lock_path(out: Path) -> Path:
    """The lock a worker holds on run folder ``out`` while it runs (sumo_hov.experiments.worker.RunLock)."""
    return out.parent / TMP_DIR / f"{out.name}.lock"


def run_in_subprocess(spec: dict[str, Any], timeout_s: float) -> dict[str, Any]:
    """Run one sweep run in a fresh Python process; return its row (failed rows included).

    The run's spec and row files live in ``.tmp`` beside the run folders (a killed sweep
    leaves them there, and the next start of the sweep clears them)."""
    started = time.perf_counter()
    tmp = Path(spec["out"]).parent / TMP_DIR
    try:
        tmp.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False, dir=tmp) as fh:
            json.dump(spec, fh)
            spec_path = fh.name
    except OSError as err:  # e.g. a Dask worker that does not see the sweep's folder
        return failed_row(spec, f"cannot write the run's spec in {tmp}: {err.strerror or err}", 0.0)
    row_path, pid_path = spec_path + ".row", spec_path + ".pid"
    proc = None
    try:
        cmd, env = worker_command(spec_path, row_path)
        # its own session, its PID beside its spec: a restart after this sweep was killed stops it
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                                start_new_session=True)  # fmt: skip
        with contextlib.suppress(OSError):  # only a restart's cleanup needs it
            Path(pid_path).write_text(str(proc.pid))
        stdout, stderr = proc.communicate(timeout=timeout_s)
        if os.path.exists(row_path):
            with open(row_path, encoding="utf-8") as fh:
                return json.load(fh)
        return failed_row(spec, death_cause(proc.returncode, stderr or stdout), time.perf_counter() - started)
    except subprocess.TimeoutExpired:
        return failed_row(spec, f"time limit of {timeout_s:.0f} s exceeded", time.perf_counter() - started)
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.communicate()
        lock = run_lock_path(Path(spec["out"]))
        with contextlib.suppress(OSError):
            if proc is not None and lock.read_text().strip().rpartition(":")[2] == str(proc.pid):
                lock.unlink(missing_ok=True)  # the lock of a worker that was killed
        for p in (spec_path, row_path, pid_path):
            if os.path.exists(p):
                os.unlink(p)


def death_cause(returncode: int, output: str) -> str:
    """Why a worker ended without a row: the signal that killed it (SIGSEGV in SUMO, SIGKILL by
    the out-of-memory killer or a user), else its last line of output or its exit code."""
    if returncode < 0:
        return f"worker {exit_status(returncode)}"
    last = output.strip().splitlines()[-1:] or [exit_status(returncode)]
    return f"worker died: {last[0][:200]}"


def is_worker(pid: int) -> bool:
    """Whether ``pid`` is a live sumo-hov sweep worker (not another process reusing the PID)."""
    try:
        return b"sumo_hov.experiments.worker" in Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False


def stop_orphans(tmp: Path) -> int:
    """Stop the workers a killed sweep left running (their PIDs are in ``tmp``; only processes
    that are sumo-hov workers are stopped, so a reused PID is left alone); return how many."""
    stopped = 0
    for pid_file in tmp.glob("*.pid"):
        try:
            pid = int(pid_file.read_text().strip())
        except (OSError, ValueError):
            continue
        if is_worker(pid):
            try:
                os.killpg(pid, signal.SIGKILL)
                stopped += 1
            except OSError:
                pass
    return stopped


def failed_row(spec: dict[str, Any], error: str, wall: float) -> dict[str, Any]:
    return {**spec["row"], "status": "failed", "error": error, "wall_time_s": wall}


def local_executor(jobs: int) -> Executor:
    """Runs on a local pool of ``jobs`` child processes, one per run."""

    def execute(specs: list[dict], timeout_s: float) -> Iterable[dict]:
        # threads only wait for the child processes, one per run
        with futures.ThreadPoolExecutor(max_workers=jobs) as pool:
            running = [pool.submit(run_in_subprocess, spec, timeout_s) for spec in specs]
            try:
                for fut in futures.as_completed(running):
                    yield fut.result()
            finally:
                for fut in running:
                    fut.cancel()

    return execute


class ClusterError(RuntimeError):
    """The Dask scheduler cannot be reached, or was lost during a sweep (exit 1; the rows
    written so far are kept and a restart runs the rest)."""


CONNECT_TIMEOUT_S = 10.0
"""How long a sweep tries to reach a Dask scheduler before it fails."""


def dask_executor(address: str | None) -> Executor:
    """Runs as Dask tasks. With an ``address``, the scheduler is reached now (a ClusterError
    if it cannot be, before anything is written); without one, a local cluster is started when
    the runs start. A run whose task killed its Dask workers (Dask gives up after
    ``distributed.scheduler.allowed-failures`` retries on other workers) is a failed row; a
    lost scheduler stops the sweep with a ClusterError."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError('--dask needs Dask: pip install "sumo-hov[dask]"') from None

    client = None if address is None else _connect(address)

    def execute(specs: list[dict], timeout_s: float) -> Iterable[dict]:
        nonlocal client
        cluster = None
        if not specs:
            if client is not None:
                client.close()
            return
        if client is None:
            cluster = LocalCluster(n_workers=max(2, min(os.cpu_count() or 2, len(specs))), threads_per_worker=1,
                                   processes=True, dashboard_address=None)  # fmt: skip
            client = Client(cluster)
        try:
            yield from _dask_rows(client, specs, timeout_s)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    return execute


def _refused(address: str) -> bool:
    """Whether a TCP address refuses a connection at once (nothing listens on that port), so
    that a wrong port fails now instead of after Dask's retries; any other outcome is Dask's."""
    if "://" in address and not address.startswith("tcp://"):
        return False
    host, _, port = address.removeprefix("tcp://").rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S):
            return False
    except ConnectionRefusedError:
        return True
    except (OSError, ValueError):
        return False


def _connect(address: str) -> Any:
    """A Dask client of the scheduler at ``address``, or a ClusterError."""
    from dask.distributed import Client

    if _refused(address):
        raise ClusterError(f"cannot reach the Dask scheduler at {address[:80]}: connection refused; nothing was run")
    try:
        return Client(address, timeout=f"{CONNECT_TIMEOUT_S:g}s")
    except (OSError, TimeoutError) as err:
        raise ClusterError(
            f"cannot reach the Dask scheduler at {address[:80]} within {CONNECT_TIMEOUT_S:g} s "
            f"({type(err).__name__}); nothing was run"
        ) from None


def _dask_rows(client: Any, specs: list[dict], timeout_s: float) -> Iterable[dict]:
    """Each run's row as its task ends; a run Dask gave up on, or whose task failed, is a failed row."""
    from dask.distributed import as_completed
    from distributed import KilledWorker

    tasks = {client.submit(run_in_subprocess, spec, timeout_s, pure=False): spec for spec in specs}
    for fut in as_completed(tasks):
        try:
            yield fut.result()
        except KilledWorker as err:
            yield failed_row(tasks[fut], f"Dask gave up on the run: {err}"[:300], 0.0)
        except Exception as err:  # noqa: BLE001 - a lost scheduler cancels every future
            if client.status == "running" and not isinstance(err, futures.CancelledError):
                yield failed_row(tasks[fut], f"{type(err).__name__}: {err}"[:300], 0.0)
                continue
            raise ClusterError(f"lost the Dask scheduler during the sweep ({type(err).__name__}: "
                               f"{str(err)[:120]}); rows written so far are kept") from None  # fmt: skip
