"""The controller's events as a tidy CSV table."""

from __future__ import annotations

import csv
from pathlib import Path

from sumo_hov.files import atomic_write

EVENT_FIELDS = (
    "time",
    "site",
    "event",
    "vehicle",
    "x",
    "speed",
    "a",
    "b",
    "m",
    "rule",
    "s_a",
    "s_b",
    "spacing",
    "reason",
)


def write_events(path: Path, events: list[dict]) -> None:
    """The controller's events as a tidy CSV table, one row per event."""

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=EVENT_FIELDS)
            writer.writeheader()
            writer.writerows(events)

    atomic_write(path, write)
