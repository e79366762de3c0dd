"""One sweep run in its own process: ``python -m sumo_hov.experiments.worker SPEC.json ROW.json``.

Reads the run spec written by :mod:`sumo_hov.experiments.batch`, runs the scenario, and writes the
row (metrics, or the error of a failed run) atomically to ROW.json. An interrupted run
(Ctrl-C, SIGKILL) writes no row, so a restarted sweep runs it again.

Two copies of a run never write its folder at once: the worker holds the run's lock
(``runs/.tmp/<run_id>.lock``, its PID, created exclusively) for the whole run, and waits
for a live holder to end; and a worker whose parent is gone (a Dask worker or a sweep
killed under it, whose task is then run again elsewhere) stops itself within
:data:`WATCH_S`, so the copy that waits for it is not delayed for long.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
import threading
import time
from pathlib import Path
from typing import Any

from sumo_hov.experiments.batch import BULKY, make_row
from sumo_hov.experiments.compare import run_case
from sumo_hov.experiments.corridor_sweep import run_corridor_spec
from sumo_hov.experiments.executors import PARENT_ENV, failed_row, is_worker, run_lock_path
from sumo_hov.experiments.runner import drop_files, run_scenario
from sumo_hov.files import write_text_atomic
from sumo_hov.scenario.config import scenario_from_mapping

WATCH_S = 0.5
"""How often a worker checks that its parent is still there."""
LOCK_WAIT_S = 60.0
"""How long a worker waits for another live copy of its run to end before it fails."""


def watch_parent(parent: int, period: float = WATCH_S) -> None:
    """Exit this process as soon as its parent is no longer ``parent`` (reparented: it died)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(period)
        os._exit(75)

    threading.Thread(target=watch, name="watch-parent", daemon=True).start()


class RunLock:
    """The run folder's lock: one writer per run folder at a time (see the module doc). The
    lock file holds ``host:pid`` and appears whole (written aside, then hard-linked into
    place); a holder of this host that is no longer a sumo-hov worker is taken over, one of
    another host is waited for (its process cannot be checked from here)."""

    def __init__(self, out: Path, wait_s: float = LOCK_WAIT_S):
        self.path = run_lock_path(out)
        self.wait_s = wait_s
        self.mine = f"{socket.gethostname()}:{os.getpid()}"

    def __enter__(self) -> RunLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        mine = self.path.with_name(f"{self.path.name}.{os.getpid()}")
        mine.write_text(self.mine)
        deadline = time.monotonic() + self.wait_s
        try:
            while True:
                try:
                    os.link(mine, self.path)  # atomic, and never half-written
                    return self
                except FileExistsError:
                    pass
                holder = _holder(self.path)
                if holder is not None and holder[0] == socket.gethostname() and not is_worker(holder[1]):
                    _take_over(self.path, holder)
                    continue
                if time.monotonic() > deadline:
                    busy = f"run folder still in use by worker {holder} after {self.wait_s:.0f} s"
                    raise RuntimeError(busy)
                time.sleep(0.1)
        finally:
            mine.unlink(missing_ok=True)

    def __exit__(self, *exc) -> None:
        if _holder(self.path) == (socket.gethostname(), os.getpid()):
            self.path.unlink(missing_ok=True)


def _holder(path: Path) -> tuple[str, int] | None:
    try:
        host, _, pid = path.read_text().strip().rpartition(":")
        return host, int(pid)
    except (OSError, ValueError):
        return None


def _take_over(path: Path, holder: tuple[str, int]) -> None:
    """Remove a dead holder's lock, unless another waiter replaced it meanwhile."""
    aside = path.with_name(f"{path.name}.stale.{os.getpid()}")
    try:
        os.rename(path, aside)  # only one waiter gets it
    except FileNotFoundError:
        return
    if _holder(aside) != holder:  # it was a live lock taken in between: put it back
        with contextlib.suppress(FileExistsError):
            os.link(aside, path)
    aside.unlink(missing_ok=True)


def main(spec_path: str, row_path: str) -> None:
    """Run the spec at ``spec_path`` (a sweep's run, or a case of a comparison) and write its row
    (metrics, or the error of a failed run) to ``row_path``."""
    parent = os.environ.get(PARENT_ENV)
    if parent and parent.isdigit():
        watch_parent(int(parent))
    spec = json.loads(Path(spec_path).read_text(encoding="utf-8"))
    started = time.perf_counter()
    try:
        with RunLock(Path(spec["out"])):
            # a case of `sumo-hov compare` has its own metrics (sumo_hov.experiments.compare)
            row = run_case(spec) if "compare" in spec else sweep_run(spec)
    except Exception as err:  # noqa: BLE001 - any failure of a run is recorded, the sweep goes on
        row = failed_row(spec, f"{type(err).__name__}: {err}", time.perf_counter() - started)
    write_text_atomic(Path(row_path), json.dumps(row))


def sweep_run(spec: dict[str, Any]) -> dict[str, Any]:
    """One run of a sweep: its row; its bulky files deleted unless the sweep keeps them."""
    out = Path(spec["out"])
    if "corridor" in spec:  # a sweep over a researcher's own corridor
        row = make_row(spec, run_corridor_spec(spec))
    else:
        row = make_row(spec, run_scenario(scenario_from_mapping(spec["scenario"]), out))
    if not spec.get("keep_files"):
        drop_files(out, BULKY)
    return row


if __name__ == "__main__":
    main(*sys.argv[1:3])
