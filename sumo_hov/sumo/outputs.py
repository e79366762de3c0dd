"""SUMO's outputs of a run: tripinfo, collisions and the statistic output.

- t_ave (Sec. 2): mean delay of the mainline vehicles over completed trips, from
  SUMO's tripinfo ``timeLoss`` (time lost against driving at v_max; decision 8).
- a_tot, d_tot (Eqs. 6-7): sqrt of the summed integral of theta(+-a) a^2 over all
  AV-lane vehicles, divided by M T_max, with a from the speeds SUMO reports.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Trips:
    """Trips from a tripinfo file, in file order."""

    ids: list[str]
    time_loss: np.ndarray
    """SUMO's timeLoss per trip [s]."""
    step_delay: np.ndarray
    """duration - routeLength / v_max per trip [s] (arrival rounded up to a step)."""
    depart_delay: np.ndarray
    """SUMO's departDelay per trip [s]: zero when every insertion was on time."""
    depart: np.ndarray
    """SUMO's depart time per trip [s] (NaN where the file has none)."""
    removed: np.ndarray
    """Whether the trip ended before its destination (SUMO's ``vaporized``: removed)."""

    def completed(self) -> Trips:
        """The trips that ended at their destination."""
        keep = ~self.removed
        fields = (self.time_loss, self.step_delay, self.depart_delay, self.depart, self.removed)
        return Trips([vid for vid, k in zip(self.ids, keep, strict=True) if k], *(a[keep] for a in fields))

    def records(self) -> list[tuple[str, float, float, float]]:
        """(ID, timeLoss, depart, departDelay) of every trip."""
        columns = (self.time_loss.tolist(), self.depart.tolist(), self.depart_delay.tolist())
        return list(zip(self.ids, *columns, strict=True))


def read_trips(path: Path, prefix: str, v_max: float) -> Trips:
    """Parse the trips of vehicles whose ID starts with ``prefix``."""
    ids, loss, delay, depart_delay, depart, removed = [], [], [], [], [], []
    for _, elem in ET.iterparse(path, events=("end",)):
        if elem.tag != "tripinfo":
            continue
        if elem.get("id", "").startswith(prefix):
            ids.append(elem.get("id"))
            loss.append(float(elem.get("timeLoss")))
            delay.append(float(elem.get("duration")) - float(elem.get("routeLength")) / v_max)
            depart_delay.append(float(elem.get("departDelay")))
            depart.append(float(elem.get("depart", "nan")))
            removed.append(bool(elem.get("vaporized")))
        elem.clear()
    arrays = (np.asarray(loss), np.asarray(delay), np.asarray(depart_delay), np.asarray(depart))
    return Trips(ids, *arrays, np.asarray(removed, dtype=bool))


def count_collisions(path: Path) -> int:
    """Number of collisions in SUMO's collision output (physical overlap; decision 9)."""
    if not path.exists():
        return 0
    return sum(1 for _, elem in ET.iterparse(path, events=("end",)) if elem.tag == "collision")


def sumo_statistics(path: Path) -> dict[str, int]:
    """SUMO's safety counters from its statistic output (``<safety .../>``); -1 without one."""
    if not path.exists():
        return {"emergency_stops": -1, "emergency_brakings": -1}
    safety = ET.parse(path).getroot().find("safety")
    get = (lambda key: int(float(safety.get(key, "nan")))) if safety is not None else (lambda key: -1)
    return {"emergency_stops": get("emergencyStops"), "emergency_brakings": get("emergencyBraking")}


def delays_by_type(path: Path) -> dict[str, dict[str, float]]:
    """Trip delays per vType from SUMO's tripinfo: trips, mean and total ``timeLoss`` (the delay of a
    trip against free flow) and, apart, mean and total ``departDelay`` (the wait to be inserted)."""
    sums: dict[str, list[float]] = {}
    for _, elem in ET.iterparse(path, events=("end",)):
        if elem.tag == "tripinfo":
            row = sums.setdefault(elem.get("vType", ""), [0, 0.0, 0.0])
            row[0] += 1
            row[1] += float(elem.get("timeLoss"))
            row[2] += float(elem.get("departDelay"))
        elem.clear()
    return {vtype: {"trips": n, "mean_time_loss_s": loss / n, "total_time_loss_s": loss,
                    "mean_depart_delay_s": wait / n, "total_depart_delay_s": wait}
            for vtype, (n, loss, wait) in sorted(sums.items())}  # fmt: skip
