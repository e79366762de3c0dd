"""Sweeps over a researcher's own corridor: a sweep file whose ``[corridor]`` table names a
``.sumocfg`` and its AV lane, with a grid over model keys and seeds (docs/PLUGIN.md, *Sweeps
over your corridor*)::

    [corridor]
    sumocfg = "motorway.sumocfg"     # relative to the sweep file
    av_lane_from = "-4711#0_0"       # or av_lanes = ["a_0", "b_1"], or av_class = "custom1"
    av_types = ["cav"]
    ramp_types = ["cav_ramp"]
    duration = 1500.0                # default: the configuration's end
    seeds = 4
    [set]
    v_max = 36.11
    [grid]
    t_v = [0.0, 2.5]

Each run is :func:`sumo_hov.experiments.corridor.run_corridor` with the point's model values
and the run's seed (SUMO's ``--seed``). A corridor whose routes are fixed gets its seed-to-seed
variation from SUMO's own randomness only (departure lanes and speeds, ``speedDev``,
``sigma``), so its seeds differ less than demands drawn anew would. A run's row holds the
sweep's metric columns (t_ave from the mainline AVs' trips) and the corridor's own
(:data:`sumo_hov.analysis.registry` entries with ``corridor=True``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sumo_hov.experiments.corridor import CorridorRun, av_lane_finder, end_time, read_sumocfg, run_corridor
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario, resolve_key, scenario_from_mapping

BALANCE = ("inserted", "arrived", "running", "removed", "not_inserted")
"""The vehicle balance's counts in a row (``<count>_vehicles``)."""
KEYS = {"sumocfg", "av_lanes", "av_lane_from", "av_class", "av_types", "ramp_types", "hold_x", "duration",
        "emissions"}  # fmt: skip


@dataclass(frozen=True)
class CorridorBase:
    """The corridor a sweep runs: the configuration (absolute), how its AV lane is found, the
    vTypes, x_g, the simulated time and whether SUMO's emissions device runs."""

    sumocfg: str
    av_types: tuple[str, ...]
    ramp_types: tuple[str, ...]
    av_lanes: tuple[str, ...] = ()
    av_lane_from: str = ""
    av_class: str = ""
    hold_x: float = -150.0
    duration: float = 0.0
    """Simulated time [s] (the configuration's end where the sweep file gives none)."""
    emissions: bool = True

    def identity(self) -> dict[str, Any]:
        """What makes a run of this corridor the same run: the settings and the contents of the
        configuration and its input files (an edited route file is another corridor)."""
        return {**dataclasses.asdict(self), "inputs": self.inputs}

    @functools.cached_property
    def inputs(self) -> str:
        """The hash of the configuration's and its input files' contents (read once)."""
        return read_sumocfg(self.sumocfg).digest()


def corridor_base(table: Any, sweep_file: Path) -> CorridorBase:
    """The ``[corridor]`` table of ``sweep_file``, checked (one-line ConfigError)."""
    where = f"{sweep_file}: corridor"
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: must be a table")
    unknown = set(table) - KEYS
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(KEYS))})")
    if not isinstance(table.get("sumocfg"), str):
        raise ConfigError(f"{where}.sumocfg: give the SUMO configuration's file name")
    cfg = (sweep_file.parent / table["sumocfg"]).resolve()
    if not cfg.is_file():
        raise ConfigError(f"{where}.sumocfg: {cfg} does not exist")
    if sum(bool(table.get(key)) for key in ("av_lanes", "av_lane_from")) > 1:
        raise ConfigError(f"{where}: give the AV lane once: av_lanes or av_lane_from")
    if not any(table.get(key) for key in ("av_lanes", "av_lane_from", "av_class")):
        raise ConfigError(f"{where}: give the AV lane: av_lanes, av_lane_from or av_class")
    duration = table.get("duration") or end_time(read_sumocfg(cfg))
    if not isinstance(duration, int | float) or isinstance(duration, bool) or duration <= 0:
        raise ConfigError(f"{where}.duration: give the simulated time [s] (the configuration sets no end)")
    try:
        return CorridorBase(str(cfg), _names(table, "av_types", ["av"]), _names(table, "ramp_types", ["ramp_av"]),
                            _names(table, "av_lanes", []), str(table.get("av_lane_from", "")),
                            str(table.get("av_class", "")), float(table.get("hold_x", -150.0)), float(duration),
                            bool(table.get("emissions", True)))  # fmt: skip
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{where}: {err}") from None


def _names(table: dict[str, Any], key: str, default: list[str]) -> tuple[str, ...]:
    value = table.get(key, default)
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(f"corridor.{key}: expected a list of SUMO IDs, got {value!r}")
    return tuple(value)


def check_grid(grid: dict[str, Any], fixed: dict[str, Any], where: str) -> None:
    """A corridor sweep varies and sets model keys only: the rest is the configuration's."""
    for key in [*grid, *fixed]:
        if resolve_key(key)[0] != "model":
            raise ConfigError(f"{where}: {key}: a corridor sweep takes model keys only (the rest is the .sumocfg's)")


def corridor_run_id(base: CorridorBase, scenario: Scenario) -> str:
    """A run's stable id: the hash of the corridor, the model values (neutral keys at their
    defaults left out, as in :func:`sumo_hov.experiments.sweep.run_id`) and the seed."""
    model = scenario.identity().get("model", {})
    text = json.dumps({"corridor": base.identity(), "model": model, "seed": scenario.run.seed}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def carrier(base: CorridorBase) -> Scenario:
    """The scenario that carries a corridor run's model values, seed and duration through the
    sweep's machinery (its other sections are not used)."""
    return Scenario().with_values({"run.duration": base.duration})


def row_params(scenario: Scenario) -> dict[str, Any]:
    """A corridor run's columns of its values: the model's, and the duration."""
    return {**dataclasses.asdict(scenario.model), "duration": scenario.run.duration}


def run_corridor_spec(spec: dict[str, Any]) -> dict[str, Any]:
    """One run of a corridor sweep (its worker's spec) into its folder: the flat metrics of its row."""
    started = time.perf_counter()
    base, scenario = CorridorBase(**spec["corridor"]), scenario_from_mapping(spec["scenario"])
    run = CorridorRun(read_sumocfg(base.sumocfg), av_lane_finder(base.av_lanes, base.av_lane_from, base.av_class),
                      tuple(base.av_types), tuple(base.ramp_types), scenario.model, base.hold_x, base.duration,
                      scenario.run.seed, base.emissions)  # fmt: skip
    return {**flat_metrics(run_corridor(run, spec["out"]), base.av_types), "wall_time_s": time.perf_counter() - started}


def flat_metrics(result: dict[str, Any], av_types: tuple[str, ...]) -> dict[str, Any]:
    """A corridor run's result as one flat row: the AV lane's figures, merges, waits and
    failures over its sites, t_ave as the mean ``timeLoss`` of the mainline AVs' trips, the
    total delays and emissions over every trip, and the vehicle balance."""
    lane, sites, balance = result["av_lane"], result["per_site"].values(), result["balance"]
    trips = result["delays_by_type"]
    av_trips = [trips[t] for t in av_types if t in trips]
    n_av = sum(row["trips"] for row in av_trips)
    releases = sum(site["releases"] for site in sites)
    waited = sum((site["mean_wait_s"] or 0.0) * site["releases"] for site in sites)
    totals = {key: sum(row.get(key, math.nan) for row in trips.values())
              for key in ("total_time_loss_s", "total_depart_delay_s", "co2_kg", "fuel_kg")}  # fmt: skip
    return {**{key: lane.get(key) for key in ("a_tot", "d_tot", "t_max_s", "merges", "min_gap_m", "max_decel_mps2",
                                              "negative_gaps", "speed_violations", "emergency_steps")},
            "t_ave_s": sum(row["total_time_loss_s"] for row in av_trips) / n_av if n_av else math.nan,
            "merge_rate_per_s": lane["merges"] / lane["t_max_s"], "collisions": result["collisions"],
            "failed_merges": sum(site["failed_merges"] for site in sites),
            "late_merges": sum(site["late_merges"] for site in sites),
            "mean_wait_s": waited / releases if releases else math.nan,
            "completed_trips": sum(row["trips"] for row in trips.values()), **totals,
            **{f"{key}_vehicles": balance[key] for key in BALANCE}, "backend": "libsumo"}  # fmt: skip
