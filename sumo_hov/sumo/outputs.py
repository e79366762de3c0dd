"""SUMO's outputs of a run: tripinfo, collisions and the statistic output.

- t_ave (Sec. 2): mean delay of the mainline vehicles over completed trips, from
  SUMO's tripinfo ``timeLoss`` (time lost against driving at v_max; decision 8).
- a_tot, d_tot (Eqs. 6-7): sqrt of the summed integral of theta(+-a) a^2 over all
  AV-lane vehicles, divided by M T_max, with a from the speeds SUMO reports.
"""

from __future__ import annotations

import gzip
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
    running: np.ndarray | None = None
    """Whether the vehicle was still on its way at the end (``arrival="-1"``: written only with
    ``--tripinfo-output.write-unfinished``, timeLoss then up to the end); None: none was."""

    def __post_init__(self) -> None:
        if self.running is None:
            object.__setattr__(self, "running", np.zeros(len(self.ids), dtype=bool))

    def completed(self) -> Trips:
        """The trips that ended at their destination."""
        keep = ~self.removed & ~self.running
        fields = (self.time_loss, self.step_delay, self.depart_delay, self.depart, self.removed, self.running)
        return Trips([vid for vid, k in zip(self.ids, keep, strict=True) if k], *(a[keep] for a in fields))

    def records(self) -> list[tuple[str, float, float, float]]:
        """(ID, timeLoss, depart, departDelay) of every trip."""
        columns = (self.time_loss.tolist(), self.depart.tolist(), self.depart_delay.tolist())
        return list(zip(self.ids, *columns, strict=True))


def read_trips(path: Path, prefix: str, v_max: float) -> Trips:
    """Parse the trips of vehicles whose ID starts with ``prefix``."""
    ids, loss, delay, depart_delay, depart, removed, running = [], [], [], [], [], [], []
    for _, elem in ET.iterparse(path, events=("end",)):
        if elem.tag != "tripinfo":
            continue
        if elem.get("id", "").startswith(prefix):
            ids.append(elem.get("id"))
            loss.append(float(elem.get("timeLoss")))
            delay.append(float(elem.get("duration")) - float(elem.get("routeLength")) / v_max)
            depart_delay.append(float(elem.get("departDelay")))
            depart.append(float(elem.get("depart", "nan")))
            running.append(float(elem.get("arrival", "0")) < 0)  # vaporized "end" or "" then
            removed.append(bool(elem.get("vaporized")) and not running[-1])
        elem.clear()
    arrays = (np.asarray(loss), np.asarray(delay), np.asarray(depart_delay), np.asarray(depart))
    return Trips(ids, *arrays, np.asarray(removed, dtype=bool), np.asarray(running, dtype=bool))


def count_collisions(path: Path) -> int:
    """Number of collisions in SUMO's collision output (physical overlap; decision 9)."""
    if not path.exists():
        return 0
    return sum(1 for _, elem in ET.iterparse(path, events=("end",)) if elem.tag == "collision")


def first_collision(path: Path) -> float:
    """Time of the first collision in SUMO's collision output [s]; NaN if there is none. After
    it, SUMO (``collision.action warn``) lets the vehicles overlap, so what follows measures how
    broken the run is, not further events: report runs with a collision and this time."""
    if not path.exists():
        return math.nan
    times = [float(elem.get("time")) for _, elem in ET.iterparse(path, events=("end",)) if elem.tag == "collision"]
    return min(times, default=math.nan)


def sumo_statistics(path: Path) -> dict[str, int]:
    """SUMO's safety counters from its statistic output (``<safety .../>``); -1 without one."""
    if not path.exists():
        return {"emergency_stops": -1, "emergency_brakings": -1}
    safety = ET.parse(path).getroot().find("safety")
    get = (lambda key: int(float(safety.get(key, "nan")))) if safety is not None else (lambda key: -1)
    return {"emergency_stops": get("emergencyStops"), "emergency_brakings": get("emergencyBraking")}


EMISSIONS = {"CO2_abs": ("co2_kg", 1e-6), "fuel_abs": ("fuel_kg", 1e-6), "electricity_abs": ("electricity_kwh", 1e-3)}
"""SUMO's emissions device in tripinfo (mg, mg and Wh since SUMO 1.14) -> our keys and factors."""
SUMS = ("trips", "total_time_loss_s", "total_depart_delay_s", *(key for key, _ in EMISSIONS.values()))


def _trip_sums(path: Path, group: Callable[[str], str]) -> dict[str, dict[str, float]]:
    """Per group of vTypes: trips, summed ``timeLoss`` and ``departDelay`` and, where the emissions
    device ran, the summed CO2, fuel and electricity (NaN where it did not). A vehicle still on
    its way at the end (``arrival="-1"``, with write-unfinished) is not a trip."""
    sums: dict[str, dict[str, float]] = {}
    row: dict[str, float] = {}
    for event, elem in ET.iterparse(path, events=("start", "end")):
        if event == "start" and elem.tag == "tripinfo":
            unfinished = float(elem.get("arrival", "0")) < 0
            row = dict.fromkeys(SUMS, 0.0) if unfinished else sums.setdefault(group(elem.get("vType", "")),
                                                                                dict.fromkeys(SUMS, 0.0))  # fmt: skip
            row["trips"] += 1
            row["total_time_loss_s"] += float(elem.get("timeLoss"))
            row["total_depart_delay_s"] += float(elem.get("departDelay"))
        elif event == "end" and elem.tag == "emissions" and "CO2_abs" in elem.attrib:
            for attr, (key, factor) in EMISSIONS.items():
                row[key] += float(elem.get(attr, "nan")) * factor
            row["emitted"] = row.get("emitted", 0) + 1
        elif event == "end" and elem.tag == "tripinfo":
            elem.clear()
    return sums


def delays_by_type(path: Path, classes: dict[str, str] | None = None) -> dict[str, dict[str, float]]:
    """Trip delays per vType from SUMO's tripinfo (per vClass with ``classes``, vType -> vClass):
    trips, mean and total ``timeLoss`` (the delay of a trip against free flow) and, apart, mean and
    total ``departDelay`` (the wait to be inserted); with SUMO's emissions device (its default
    model), the totals of CO2 [kg], fuel [kg] and electricity [kWh] over those trips."""
    group = (lambda vtype: classes.get(vtype, "passenger")) if classes is not None else (lambda vtype: vtype)
    table = {}
    for name, row in sorted(_trip_sums(path, group).items()):
        n = int(row["trips"])
        out = {"trips": n, "mean_time_loss_s": row["total_time_loss_s"] / n,
               "total_time_loss_s": row["total_time_loss_s"], "mean_depart_delay_s": row["total_depart_delay_s"] / n,
               "total_depart_delay_s": row["total_depart_delay_s"]}  # fmt: skip
        if row.get("emitted") == n:
            out.update({key: row[key] for key, _ in EMISSIONS.values()})
        table[name] = out
    return table


DEFAULT_VTYPES = {
    "DEFAULT_VEHTYPE": "passenger", "DEFAULT_BIKETYPE": "bicycle", "DEFAULT_PEDTYPE": "pedestrian",
    "DEFAULT_TAXITYPE": "taxi", "DEFAULT_RAILTYPE": "rail", "DEFAULT_CONTAINERTYPE": "ignoring",
}  # fmt: skip
"""SUMO's built-in vTypes and their vClasses (a vehicle of a built-in type names no vType)."""


def _open(path: Path) -> Any:
    """A route or additional file to parse, gzip-compressed (``.gz``, as SUMO reads them) or not."""
    return gzip.open(path, "rb") if Path(path).suffix == ".gz" else path


def vtype_classes(paths: Iterable[Path]) -> dict[str, str]:
    """vType -> vClass of every ``<vType>`` in the route and additional files ``paths`` (SUMO's
    default vClass ``passenger`` where a vType names none)."""
    classes = dict(DEFAULT_VTYPES)
    for path in paths:
        for _, elem in ET.iterparse(_open(path), events=("end",)):
            if elem.tag == "vType":
                classes[elem.get("id", "")] = elem.get("vClass", "passenger")
    return classes


def trip_tables(tripinfo: Path, demand_files: list[Path]) -> dict[str, dict]:
    """``delays_by_type`` and ``delays_by_class`` of a run (the vClasses from the vTypes in the
    route and additional files ``demand_files``)."""
    return {"delays_by_type": delays_by_type(tripinfo),
            "delays_by_class": delays_by_type(tripinfo, vtype_classes(demand_files))}  # fmt: skip
