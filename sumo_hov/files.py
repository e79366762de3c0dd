"""Files that are never seen half-written, and the layout of a run's output folder."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def atomic_write(path: Path, write: Callable[[Path], Any]) -> None:
    """Write ``path`` through ``write(tmp)`` on a temporary file beside it, then move it into
    place: a reader sees the old file or the new one, never a part of one."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: Path, text: str) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json_atomic(path: Path, data: Any) -> None:
    """JSON with NaN refused (``allow_nan=False``): results must be valid JSON."""
    write_text_atomic(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


_SIGNAL_CAUSES = {"SIGXFSZ": "a file outgrew the file-size limit", "SIGKILL": "killed by a user or out of memory"}


def exit_status(returncode: int) -> str:
    """A child process's end in words: ``exit code N``, or the signal that killed it (and the
    likely cause of the common ones)."""
    if returncode >= 0:
        return f"exit code {returncode}"
    import signal

    try:
        name = signal.Signals(-returncode).name
    except ValueError:
        return f"killed by signal {-returncode}"
    cause = _SIGNAL_CAUSES.get(name)
    return f"killed by {name}" + (f" ({cause})" if cause else "")


class OutputError(RuntimeError):
    """An output could not be written (a full disk, a quota, a file-size limit): exit 1. What
    was written before is whole (every write is atomic) and a restart goes on from it."""


class IncompleteRunError(RuntimeError):
    """A run folder was asked for its result but holds no complete run."""


@dataclass(frozen=True)
class RunFolder:
    """The output folder of one run. ``INCOMPLETE`` is present from :meth:`start` until
    :meth:`finish` has written ``result.json`` (last, atomically); :meth:`fail` records why."""

    path: Path

    ROUTES = "hov.rou.xml"
    CONFIG = "hov.sumocfg"
    TRIPINFO = "tripinfo.xml"
    COLLISIONS = "collisions.xml"
    RESULT = "result.json"
    EVENTS = "events.csv"
    FCD = "fcd.parquet"
    """SUMO's floating-car data inside the trajectory windows (``run --fcd``)."""
    TRACE = "trace.parquet"
    """The controller's per-vehicle states inside the same windows (``run --fcd``)."""
    QUEUE = "queue.parquet"
    """The ramp queue's length at every decision tick, per site (``run --fcd``; not for an unlimited queue)."""
    SITES = "sites.json"
    """The sites' geometry and windows, for reading the two tables in each site's x."""
    FCD_EDGES = "fcd_edges.txt"
    """The edge selection SUMO's FCD is restricted to."""
    INCOMPLETE = "INCOMPLETE"

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def start(self) -> None:
        self.path.mkdir(parents=True, exist_ok=True)
        (self / self.INCOMPLETE).write_text("started\n", encoding="utf-8")
        (self / self.RESULT).unlink(missing_ok=True)

    def fail(self, err: BaseException) -> None:
        if self.path.is_dir():
            (self / self.INCOMPLETE).write_text(f"failed: {type(err).__name__}: {err}\n", encoding="utf-8")

    def finish(self, result: dict[str, Any]) -> None:
        write_json_atomic(self / self.RESULT, result)
        (self / self.INCOMPLETE).unlink()

    def result(self) -> dict[str, Any]:
        """The result of a finished run; refuses folders of failed or unfinished runs."""
        marker = self / self.INCOMPLETE
        if marker.exists():
            raise IncompleteRunError(f"{self.path}: incomplete run ({marker.read_text(encoding='utf-8').strip()})")
        if not (self / self.RESULT).exists():
            raise IncompleteRunError(f"{self.path}: no {self.RESULT}: not a finished run")
        return json.loads((self / self.RESULT).read_text(encoding="utf-8"))
