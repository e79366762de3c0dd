"""Demand: mainline platoons (Eqs. 17-19), ramp arrivals and the SUMO route file.

All randomness comes from one ``numpy.random.SeedSequence(seed)``, split into
independent streams for the mainline platoons, the ramp arrivals and SUMO's own seed,
so a scenario and a seed fix the demand exactly.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sumo_hov.model.kinematics import equilibrium_spacing
from sumo_hov.model.params import ModelParams
from sumo_hov.scenario.config import Demand, Scenario
from sumo_hov.scenario.ids import (
    AV_CLASS,
    AV_TYPE,
    CAR_TYPE,
    DOWN,
    MAIN_PREFIX,
    MAIN_ROUTE,
    MERGE,
    RAMP,
    RAMP_ROUTE,
    RAMP_TYPE,
    UP,
)
from sumo_hov.scenario.network import NetworkSpec


def streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for the mainline, the ramp, and SUMO's --seed."""
    mainline, ramp, sumo = np.random.SeedSequence(seed).spawn(3)
    return {
        "mainline": np.random.default_rng(mainline),
        "ramp": np.random.default_rng(ramp),
        "sumo": np.random.default_rng(sumo),
    }


def sumo_seed(seed: int) -> int:
    """The seed passed to SUMO's --seed for a run seed."""
    return int(streams(seed)["sumo"].integers(0, 2**31 - 1))


def n_gap(rnd, n_plat: int):
    """Eq. (17): N_gap = max{2, Int(1 + Rnd N_plat)}; a platoon has N_gap + 1 vehicles."""
    return np.maximum(2, np.floor(1.0 + np.asarray(rnd) * n_plat).astype(int))


def separation_factor(rnd, l_plat: float):
    """Eq. (18) without its unit: L_sep / (h v_max + D) = max{1, Rnd L_plat}."""
    return np.maximum(1.0, np.asarray(rnd) * l_plat)


def mean_n_gap(n_plat: int) -> float:
    """Eq. (19a): <N_gap> = (N_plat + 1) / 2 + 1 / N_plat."""
    return (n_plat + 1) / 2 + 1 / n_plat


def mean_separation_factor(l_plat: float) -> float:
    """Eq. (19b) without its unit: <L_sep> / (h v_max + D)."""
    return (l_plat**2 - 1) / (2 * l_plat) + 1 / l_plat


def expected_flow(demand: Demand, p: ModelParams) -> float:
    """Eq. (19): mean incoming free flow on the AV lane [veh/s]."""
    spacing = equilibrium_spacing(p)
    n = mean_n_gap(demand.n_plat)
    return (n + 1) * p.v_max / (mean_separation_factor(demand.l_plat) * spacing + n * spacing)


@dataclass(frozen=True)
class PlatoonSchedule:
    """Scheduled entry times of the mainline vehicles at the upstream end."""

    times: np.ndarray
    """Entry time of each vehicle [s], increasing."""
    platoon: np.ndarray
    """Platoon number of each vehicle."""


def platoon_schedule(duration: float, demand: Demand, p: ModelParams, rng: np.random.Generator) -> PlatoonSchedule:
    """Entry times in [0, duration) of platoons built by Eqs. (17) and (18).

    Each platoon draws Rnd for N_gap, then Rnd for its separation from the last vehicle of
    the preceding platoon. Inside a platoon vehicles are h v_max + D apart (front to front);
    all travel at v_max, so spacings become time differences by dividing by v_max.
    """
    spacing_t = equilibrium_spacing(p) / p.v_max
    times: list[float] = []
    platoons: list[int] = []
    last = None  # entry time of the last vehicle of the preceding platoon
    for k in itertools.count():
        gaps = int(n_gap(rng.random(), demand.n_plat))
        sep = float(separation_factor(rng.random(), demand.l_plat))
        first = 0.0 if last is None else last + sep * spacing_t
        members = first + spacing_t * np.arange(gaps + 1)
        members = members[members < duration]
        times.extend(members.tolist())
        platoons.extend([k] * members.size)
        if members.size < gaps + 1:
            break
        last = float(members[-1])
    return PlatoonSchedule(np.asarray(times), np.asarray(platoons, dtype=int))


def poisson_arrivals(
    duration: float, mean_gap_s: float, rng: np.random.Generator, min_gap_s: float = 0.0
) -> np.ndarray:
    """Arrival times in [0, duration) of a Poisson stream: gaps of mean ``mean_gap_s`` [s], each
    at least ``min_gap_s`` [s] (an exponential shifted by it; 0: plain Poisson).

    The gaps are drawn in one call, ten standard deviations more than the expected number, so
    that a stream always reaches ``duration``; the first ones drawn are the same whatever that
    number is.
    """
    expected = duration / mean_gap_s
    n = int(expected + 10 * math.sqrt(expected + 1) + 10)
    times = np.cumsum(min_gap_s + rng.exponential(mean_gap_s - min_gap_s, size=n)) - min_gap_s
    return times[times < duration]


def ramp_arrivals(duration: float, veh_per_h: float, rng: np.random.Generator) -> np.ndarray:
    """Poisson arrival times of ramp vehicles at the back of the queue (finite demand)."""
    if veh_per_h <= 0:
        return np.empty(0)
    # the mean gap spelled as the inverse of the rate: its float is that of every earlier run's draws
    return poisson_arrivals(duration, 1.0 / (veh_per_h / 3600.0), rng)


def insertion(times: np.ndarray, step: float, base_pos: float, v_max: float) -> tuple[np.ndarray, np.ndarray]:
    """SUMO depart times and positions that realise the scheduled entry times exactly.

    SUMO inserts a vehicle with depart = t during the step from t to t + step, after that
    step's movements: the first time it is seen (``simulation.getTime()`` after the step)
    is t + step, at its departPos, unmoved. So a vehicle scheduled at t_s is first seen at
    the first step time T >= t_s (T >= step), departs at T - step, and stands already
    advanced by v_max (T - t_s): then every vehicle's position at every step time t is
    exactly base_pos + v_max (t - t_s), whatever the step length.
    """
    seen = np.maximum(np.ceil(times / step - 1e-9), 1.0) * step
    return seen - step, base_pos + v_max * (seen - times)


def av_vtype(type_id: str, p: ModelParams, driver_attrs: bool = True, **extra: str) -> str:
    """A route file's ``<vType>`` line of an AV class with the model's length, gap and limits.

    ``driver_attrs`` also pins what SUMO's own driver model reads (emergencyDecel, speedDev,
    tau = h; the generated scenario's baselines let SUMO drive the AVs); without, SUMO's
    defaults stay (the corridors). ``extra`` adds or overrides attributes.
    """
    attrs = {
        "id": type_id, "vClass": AV_CLASS, "length": f"{p.vehicle_length:g}", "minGap": f"{p.min_gap:g}",
        "maxSpeed": f"{p.v_max:.6g}", "accel": f"{p.a_max:g}", "decel": f"{p.d_max:g}",
        **({"emergencyDecel": "9"} if driver_attrs else {}), "sigma": "0", "speedFactor": "1",
        **({"speedDev": "0", "tau": f"{p.h:g}"} if driver_attrs else {}),
    }  # fmt: skip
    attrs.update(extra)
    return "    <vType " + " ".join(f'{k}="{v}"' for k, v in attrs.items()) + "/>"


def routes_xml(
    scenario: Scenario, spec: NetworkSpec, schedule: PlatoonSchedule, av_model: str = "",
    av_attrs: dict[str, str] | None = None, insertion_checks: bool = False,
) -> str:  # fmt: skip
    """The route file: vTypes, the two routes, the mainline platoons, background flows.

    ``av_model`` sets the AVs' SUMO car-following model (for the plain-SUMO benchmark), and
    ``av_attrs`` further attributes of both AV vTypes (SUMO's own merging, sumo_hov.experiments.baseline);
    under the controller SUMO's model never moves an AV. The mainline AVs are inserted without
    SUMO's insertion checks (exactly on schedule) unless ``insertion_checks``: then SUMO delays
    an insertion that would not be safe (a queue reaching back to the network's start).
    """
    checks = "" if insertion_checks else ' insertionChecks="none"'
    p, run = scenario.model, scenario.run
    av_extra = {"carFollowModel": av_model} if av_model else {}
    av_extra.update(av_attrs or {})
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<routes>",
        av_vtype(AV_TYPE, p, color="0,160,255", **av_extra),
        av_vtype(RAMP_TYPE, p, color="255,140,0", **av_extra),
        '    <vType id="car" vClass="passenger" color="180,180,180"/>',
        f'    <route id="{MAIN_ROUTE}" edges="{UP} {MERGE} {DOWN}"/>',
        f'    <route id="{RAMP_ROUTE}" edges="{RAMP} {MERGE} {DOWN}"/>',
    ]
    depart, pos = insertion(schedule.times, run.step_length, p.vehicle_length, p.v_max)
    bg = scenario.demand.background_veh_per_h
    if bg > 0:
        lines.append(
            f'    <flow id="bg" type="{CAR_TYPE}" route="{MAIN_ROUTE}" begin="0" end="{run.duration:g}" '
            f'vehsPerHour="{bg:g}" departLane="best" departSpeed="max"/>'
        )
    for i, (t, x) in enumerate(zip(depart, pos, strict=True)):
        lines.append(
            f'    <vehicle id="{MAIN_PREFIX}{i}" type="{AV_TYPE}" route="{MAIN_ROUTE}" depart="{t:.3f}" '
            f'departLane="{spec.av_lane}" departPos="{x:.6f}" departSpeed="{p.v_max:.6g}"{checks}/>'
        )
    lines.append("</routes>")
    return "\n".join(lines) + "\n"


def write_routes(
    path: Path, scenario: Scenario, spec: NetworkSpec, schedule: PlatoonSchedule, av_model: str = "",
    av_attrs: dict[str, str] | None = None, insertion_checks: bool = False,
) -> Path:  # fmt: skip
    path.write_text(routes_xml(scenario, spec, schedule, av_model, av_attrs, insertion_checks), encoding="utf-8")
    return path
