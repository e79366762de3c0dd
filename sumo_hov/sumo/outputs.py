"""Run metrics from SUMO's outputs (tripinfo, collisions) and the controller's sums.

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
    """Completed mainline trips from a tripinfo file."""

    ids: list[str]
    time_loss: np.ndarray
    """SUMO's timeLoss per trip [s]."""
    step_delay: np.ndarray
    """duration - routeLength / v_max per trip [s] (arrival rounded up to a step)."""
    depart_delay: np.ndarray
    """SUMO's departDelay per trip [s]: zero when every insertion was on time."""


def read_trips(path: Path, prefix: str, v_max: float) -> Trips:
    """Parse the trips of vehicles whose ID starts with ``prefix``."""
    ids, loss, delay, depart = [], [], [], []
    for _, elem in ET.iterparse(path, events=("end",)):
        if elem.tag != "tripinfo":
            continue
        if elem.get("id", "").startswith(prefix):
            ids.append(elem.get("id"))
            loss.append(float(elem.get("timeLoss")))
            delay.append(float(elem.get("duration")) - float(elem.get("routeLength")) / v_max)
            depart.append(float(elem.get("departDelay")))
        elem.clear()
    return Trips(ids, np.asarray(loss), np.asarray(delay), np.asarray(depart))


def count_collisions(path: Path) -> int:
    """Number of collisions in SUMO's collision output (physical overlap; decision 9)."""
    if not path.exists():
        return 0
    return sum(1 for _, elem in ET.iterparse(path, events=("end",)) if elem.tag == "collision")
