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
TEXT_FIELDS = ("site", "event", "vehicle", "a", "b", "m", "rule", "reason")
"""Columns of SUMO IDs and names: text even where every one is a number (an OSM import's ramp,
and so its site, is named by its way, ``31101``; a route file may number its vehicles)."""


def write_events(path: Path, events: list[dict]) -> None:
    """The controller's events as a tidy CSV table, one row per event."""

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=EVENT_FIELDS)
            writer.writeheader()
            writer.writerows(events)

    atomic_write(path, write)


def read_events(path: Path):
    """The events table written by :func:`write_events` (pandas), its IDs as text."""
    import pandas as pd

    return pd.read_csv(path, dtype=dict.fromkeys(TEXT_FIELDS, str))
