"""Total delay in vehicle-seconds over every scheduled vehicle up to T_max, and the vehicle
balance, for ``sumo-hov compare`` (docs/BASELINES.md).

A mean over completed trips is censored where a method lets vehicles wait: a vehicle that is
never inserted, or still on its way at T_max, is left out of it. The total counts every vehicle
due by T_max, mainline and ramp, the same way under every case:

- inserted (finished, still running at T_max, or removed): SUMO's timeLoss up to its arrival,
  the end or its removal (tripinfo, with ``--tripinfo-output.write-unfinished``), plus the wait
  from the time it was due to its insertion;
- due but not inserted by T_max: T_max minus the time it was due.

A mainline AV is due at its scheduled entry (Eqs. 17-18, ``insertion``'s depart), a ramp vehicle
at its Poisson arrival (finite demand). An unlimited ramp queue has no due times: its ramp total
and the grand total are NaN, the mainline total stays.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from sumo_hov.scenario.config import Scenario
from sumo_hov.scenario.demand import insertion, platoon_schedule, ramp_arrivals, streams
from sumo_hov.scenario.ids import MAIN_PREFIX, RAMP_PREFIX
from sumo_hov.sumo.outputs import Trips, read_trips

WRITE_UNFINISHED = ("--tripinfo-output.write-unfinished", "true")
"""SUMO writes a tripinfo for every vehicle still on its way at the end (``arrival="-1"``)."""
BALANCE = ("scheduled", "arrived", "running", "removed", "waiting")
"""The vehicle balance of one stream at T_max: scheduled = arrived + running + removed + waiting."""


def due_times(scenario: Scenario) -> tuple[dict[str, float], dict[str, float] | None]:
    """Vehicle ID -> the time it is due, for the mainline and the ramp (None: unlimited queue)."""
    run, demand, p = scenario.run, scenario.demand, scenario.model
    seeded = streams(run.seed)
    schedule = platoon_schedule(run.duration, demand, p, seeded["mainline"])
    depart, _ = insertion(schedule.times, run.step_length, p.vehicle_length, p.v_max)
    main = {f"{MAIN_PREFIX}{i}": float(t) for i, t in enumerate(depart) if t < run.duration}
    if demand.ramp_veh_per_h <= 0:
        return main, None
    arrivals = ramp_arrivals(run.duration, demand.ramp_veh_per_h, seeded["ramp"])
    return main, {f"{RAMP_PREFIX}{i}": float(t) for i, t in enumerate(arrivals) if t < run.duration}


def stream_totals(trips: Trips, due: dict[str, float] | None, t_max: float) -> tuple[float, dict[str, float]]:
    """The total delay [veh s] of one stream and its balance (NaN where nothing is due)."""
    on = trips.depart >= 0
    inserted = {vid: k for k, vid in enumerate(trips.ids) if on[k]}
    counts = {"arrived": int((on & ~trips.removed & ~trips.running).sum()), "running": int((on & trips.running).sum()),
              "removed": int((on & trips.removed).sum())}  # fmt: skip
    if due is None:
        return math.nan, {"scheduled": math.nan, **counts, "waiting": math.nan}
    total = 0.0
    for vid, t in due.items():
        k = inserted.get(vid)
        if k is None:
            total += t_max - t
        else:
            total += float(trips.time_loss[k]) + max(0.0, float(trips.depart[k]) - t)
    waiting = sum(vid not in inserted for vid in due)
    return total, {"scheduled": len(due), **counts, "waiting": waiting}


def delay_totals(scenario: Scenario, tripinfo: Path) -> dict[str, Any]:
    """``main_delay_veh_s``, ``ramp_delay_veh_s``, ``total_delay_veh_s`` and the balance of both
    streams (``main_<count>``, ``ramp_<count>``) of a finished run."""
    t_max, v_max = scenario.run.duration, scenario.model.v_max
    main_due, ramp_due = due_times(scenario)
    row: dict[str, Any] = {}
    totals = []
    for name, prefix, due in (("main", MAIN_PREFIX, main_due), ("ramp", RAMP_PREFIX, ramp_due)):
        total, balance = stream_totals(read_trips(tripinfo, prefix, v_max), due, t_max)
        row[f"{name}_delay_veh_s"] = total
        row.update({f"{name}_{key}": balance[key] for key in BALANCE})
        totals.append(total)
    row["total_delay_veh_s"] = float(np.sum(totals))
    return row
