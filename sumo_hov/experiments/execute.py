"""The one loop that runs a set of runs into an output folder, for sweeps
(:mod:`sumo_hov.experiments.batch`, and through them ``sumo-hov optimise``) and comparisons
(:mod:`sumo_hov.experiments.compare`).

The folder is held by one process at a time (:class:`SweepLock`); the runs a killed
predecessor left in flight are stopped and their files cleared; the runs without a row
(:func:`recorded`) go to an executor (a local pool or Dask,
:mod:`sumo_hov.experiments.executors`), and each run's row is written as it ends
(:func:`run_rows`), so a stopped set started again runs only the rest.
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sumo_hov.analysis.tables import ROWS, write_row
from sumo_hov.experiments import executors
from sumo_hov.experiments.executors import Executor
from sumo_hov.files import OutputError
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario

_SCHEMES = ("tcp://", "tls://", "ucx://", "inproc://", "ws://", "wss://")


def check_dask_address(address: str) -> None:
    """A scheduler address Dask can connect to: SCHEME://HOST:PORT or HOST:PORT."""
    rest = address
    for scheme in _SCHEMES:
        if address.startswith(scheme):
            rest = address[len(scheme) :]
            if scheme == "inproc://" and rest:  # an in-process address has no port
                return
            break
    else:
        if "://" in address:
            raise ConfigError(
                f"--dask: unknown address scheme in {address[:80]!r} (use {', '.join(s[:-3] for s in _SCHEMES)})"
            )
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise ConfigError(f"--dask: {address[:80]!r} is not HOST:PORT or SCHEME://HOST:PORT")


def executor_for(jobs: int | None, dask: str | None, dask_local: bool, default_jobs: int) -> Executor:
    """The executor of the options ``--jobs``, ``--dask``, ``--dask-local``, checked. A Dask
    executor is made now (a scheduler that cannot be reached fails here, before anything is
    written); the local pool of ``jobs`` (default ``default_jobs``) only when there are runs."""
    if jobs is not None and jobs < 1:
        raise ConfigError(f"--jobs: expected a whole number >= 1, got {jobs}")
    if dask:
        check_dask_address(dask)
    if dask_local:
        return executors.dask_executor(None)
    if dask:
        return executors.dask_executor(dask)
    return _local_pool(jobs or default_jobs)


def _local_pool(jobs: int) -> Executor:
    def execute(specs: list[dict[str, Any]], timeout_s: float) -> Iterable[dict[str, Any]]:
        return executors.local_executor(jobs)(specs, timeout_s) if specs else ()

    return execute


def expected_run_s(scenario: Scenario) -> float:
    """Rough wall time of one run on this kind of machine (for the default time limit)."""
    return 5.0 + scenario.run.duration * 0.01


class SweepLock:
    """One sweep at a time per output folder: ``.lock`` (created exclusively) holds the running
    sweep's host and PID; a lock of this host whose process is gone (a killed sweep) is taken
    over, one of another host is not (its process cannot be checked from here)."""

    def __init__(self, out: Path):
        self.path = Path(out) / ".lock"
        self.mine = f"{socket.gethostname()}:{os.getpid()}"

    def __enter__(self) -> SweepLock:
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                self._check_holder()
                self.path.unlink(missing_ok=True)  # a dead holder's: taken over
                continue
            with os.fdopen(fd, "w") as fh:
                fh.write(self.mine)
            return self
        raise ConfigError(f"{self.path.parent}: another sweep took the folder at the same moment")

    def _check_holder(self) -> None:
        try:
            host, _, pid_text = self.path.read_text().strip().rpartition(":")
            pid = int(pid_text)
        except (FileNotFoundError, ValueError):
            return
        here = host in ("", socket.gethostname())
        if not here or (pid != os.getpid() and _alive(pid)):
            raise ConfigError(
                f"{self.path.parent}: in use by PID {pid}{'' if here else f' on {host}'} (another sweep is writing "
                f"there; if it is gone, delete {self.path.name})"
            )

    def __exit__(self, *exc) -> None:
        self.path.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def claimed(out: Path) -> Iterator[Path]:
    """``out``, created and held by this process (:class:`SweepLock`), without the runs in
    flight of a set that was killed there."""
    out.mkdir(parents=True, exist_ok=True)
    with SweepLock(out):
        clear_in_flight(out)
        yield out


def clear_in_flight(out: Path) -> None:
    """Stop the workers of a killed set's runs in flight and clear their files."""
    tmp = out / "runs" / executors.TMP_DIR
    if tmp.is_dir():
        executors.stop_orphans(tmp)
        for leftover in tmp.iterdir():
            leftover.unlink(missing_ok=True)


def recorded(out: Path, run_ids: Iterable[str], retry_failed: bool = False) -> set[str]:
    """Those of ``run_ids`` whose row is in ``out``; with ``retry_failed`` only finished runs."""
    found = set()
    for run_id in run_ids:
        path = out / ROWS / f"{run_id}.json"
        if path.is_file():
            status = json.loads(path.read_text(encoding="utf-8")).get("status")
            if status == "done" or not retry_failed:
                found.add(run_id)
    return found


def run_rows(
    out: Path, specs: list[dict[str, Any]], timeout_s: float, execute: Executor, kept: int = 0, desc: str = "",
    progress: bool = True,
) -> int:  # fmt: skip
    """Run ``specs`` on ``execute``, each run's row written into ``out`` as it ends; return how
    many failed. The progress bar counts the ``kept`` runs recorded before as done."""
    bar = None
    if progress and specs:
        from tqdm import tqdm

        bar = tqdm(total=len(specs) + kept, initial=kept, unit="run", desc=desc)
    failed = 0
    try:
        for row in execute(specs, timeout_s):
            _write_row(out, row)
            failed += row["status"] != "done"
            if bar is not None:
                bar.set_postfix(failed=failed)
                bar.update()
    finally:
        if bar is not None:
            bar.close()
    return failed


def _write_row(out: Path, row: dict[str, Any]) -> None:
    try:
        write_row(out, row)
    except OSError as err:
        raise OutputError(f"cannot write the row of run {row['run_id']} into {out / ROWS}: "
                          f"{err.strerror or err}; the rows written before are whole, and a "
                          "restart runs the rest") from None  # fmt: skip
