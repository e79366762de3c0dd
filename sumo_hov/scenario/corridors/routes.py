"""A test corridor's demand (every vehicle explicit, in ``corridor.rou.xml``) and its SUMO options."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sumo_hov.model.kinematics import equilibrium_spacing
from sumo_hov.model.params import ModelParams
from sumo_hov.scenario.config import Demand
from sumo_hov.scenario.corridors.layout import Edge, general_indices, mainline, roles
from sumo_hov.scenario.corridors.spec import (
    AV_TYPE,
    GENERAL_AV_DEPART_POS,
    HDV_TYPE,
    NET_FILE,
    RAMP_TYPE,
    ROUTE_FILE,
    CorridorSpec,
)
from sumo_hov.scenario.demand import av_vtype, insertion, platoon_schedule, poisson_arrivals, sumo_seed

Vehicle = tuple[float, int, str]
"""(depart [s], group, ``<vehicle>`` row): the file lists them by depart, then group."""

_STREAM = {"mainline": 0, "av": 1, "exit": 2, "general": 3, "general_av": 4, "entry": 5, "ramp": 100}
"""Spawn keys of the random streams; ``mainline`` is that of ``sumo_hov.scenario.demand.streams``."""


def _rng(seed: int, stream: str, k: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_STREAM[stream] + k,)))


def _poisson(duration: float, veh_h: float, rng: np.random.Generator, min_gap_s: float = 0.0) -> np.ndarray:
    """Arrival times in [0, duration) at ``veh_h`` [veh/h], each gap at least ``min_gap_s``."""
    if veh_h <= 0:
        return np.empty(0)
    mean = 3600.0 / veh_h
    if min_gap_s >= mean:
        raise ValueError(f"{veh_h} veh/h needs gaps below the minimum headway {min_gap_s:.3f} s")
    return poisson_arrivals(duration, mean, rng, min_gap_s)


def _ramp_rates(spec: CorridorSpec, ramp_veh_h: float | Sequence[float]) -> list[float]:
    """One ramp demand [veh/h] per site."""
    rates = [float(ramp_veh_h)] * spec.ramps if isinstance(ramp_veh_h, int | float) else list(ramp_veh_h)
    if len(rates) != spec.ramps:
        raise ValueError(f"ramp_veh_h: {spec.ramps} rates needed, got {len(rates)}")
    return rates


def _check_demand(
    spec: CorridorSpec, exit_av_share: float, entry_av_veh_h: float, general_veh_h: float, general_av_veh_h: float
) -> None:
    """Each stream needs the road it drives on."""
    if exit_av_share > 0 and spec.exit_after_site is None:
        raise ValueError("exit_av_share > 0 needs exit_after_site")
    if not 0 <= exit_av_share <= 1:
        raise ValueError(f"exit_av_share must lie in [0, 1], got {exit_av_share}")
    if entry_av_veh_h > 0 and spec.av_entry_before_site is None:
        raise ValueError("entry_av_veh_h > 0 needs av_entry_before_site")
    if general_av_veh_h > 0 and not spec.avs_on_general:
        raise ValueError("general_av_veh_h > 0 needs avs_on_general")
    if (general_veh_h > 0 or general_av_veh_h > 0) and spec.general_lanes < 1:
        raise ValueError("general traffic needs general_lanes >= 1")


def _routes(spec: CorridorSpec, edges: list[Edge]) -> dict[str, str]:
    """Route ID -> its edges: the mainline, the exit, each site's ramp, the direct-access ramp."""
    ids = [e.id for e in edges]
    routes = {"main": " ".join(ids)}
    if spec.exit_after_site is not None:
        routes["main_exit"] = " ".join(ids[: ids.index("exit_weave") + 1] + ["exit_ramp"])
    for k in range(spec.ramps):
        routes[f"r{k}"] = " ".join([f"ramp{k}"] + ids[ids.index(f"acc{k}") :])
    if spec.av_entry_before_site is not None:
        routes["entry"] = " ".join(["entry_ramp"] + ids[ids.index("entry_main") :])
    return routes


def _head(p: ModelParams, routes: dict[str, str]) -> list[str]:
    """The route file's start: its vTypes and routes."""
    return [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<routes>",
        av_vtype(AV_TYPE, p, driver_attrs=False, color="0,160,255"),
        av_vtype(RAMP_TYPE, p, driver_attrs=False, color="255,140,0"),
        f'    <vType id="{HDV_TYPE}" vClass="passenger" color="180,180,180"/>',
        *(f'    <route id="{name}" edges="{e}"/>' for name, e in routes.items()),
    ]


def _mainline_times(
    duration: float, seed: int, av_demand: str | float, p: ModelParams, platoons: Demand | None
) -> np.ndarray:
    """Scheduled entry times of the mainline AVs: the paper's platoons (Eqs. 17-18) or single
    AVs at a rate, each gap at least the platoon headway (h v_max + D) / v_max."""
    if av_demand == "platoons":
        return platoon_schedule(duration, platoons or Demand(), p, _rng(seed, "mainline")).times
    if isinstance(av_demand, int | float) and not isinstance(av_demand, bool):
        return _poisson(duration, float(av_demand), _rng(seed, "av"), equilibrium_spacing(p) / p.v_max)
    raise ValueError(f"av_demand must be 'platoons' or a rate in veh/h, got {av_demand!r}")


def _vehicle(t: float, group: int, who: str, where: str) -> Vehicle:
    """A ``<vehicle>`` row departing at ``t``: ``who`` holds its id, type and route, ``where`` how it departs."""
    return float(t), group, f'<vehicle {who} depart="{t:.3f}" {where}/>'


def _mainline_avs(
    times: np.ndarray, seed: int, p: ModelParams, step_length: float, exit_av_share: float, av_up: int, end_on_av: str
) -> list[Vehicle]:
    """The mainline AVs, placed exactly on schedule on the AV lane (group 0)."""
    depart, pos = insertion(np.asarray(times, dtype=float), step_length, p.vehicle_length, p.v_max)
    exits = _rng(seed, "exit").random(len(depart)) < exit_av_share
    vehicles = []
    for i, (t, x, out) in enumerate(zip(depart, pos, exits, strict=True)):
        route, arrival = ("main_exit", "") if out else ("main", end_on_av)
        where = f'departLane="{av_up}" departPos="{x:.6f}" departSpeed="{p.v_max:g}" insertionChecks="none"{arrival}'
        vehicles.append(_vehicle(t, 0, f'id="cav{i}" type="{AV_TYPE}" route="{route}"', where))
    return vehicles


def _ramp_vehicles(duration: float, seed: int, ramp_rates: list[float]) -> list[Vehicle]:
    """Each site's ramp vehicles (group 1), slow enough at departure to stop at x_g."""
    return [
        _vehicle(t, 1, f'id="r{k}.{i}" type="{RAMP_TYPE}" route="r{k}"', 'departLane="0" departSpeed="15"')
        for k, rate in enumerate(ramp_rates)
        for i, t in enumerate(_poisson(duration, rate, _rng(seed, "ramp", k)))
    ]


def _general_vehicles(duration: float, seed: int, veh_h: float) -> list[Vehicle]:
    """General traffic on the best general lane (group 2)."""
    times = _poisson(duration, veh_h, _rng(seed, "general"))
    who = f'type="{HDV_TYPE}" route="main"'
    return [_vehicle(t, 2, f'id="hdv{i}" {who}', 'departLane="best" departSpeed="max"') for i, t in enumerate(times)]


def _general_avs(
    duration: float, seed: int, veh_h: float, spec: CorridorSpec, up: Edge, end_on_av: str
) -> list[Vehicle]:
    """AVs departing on a random general lane of ``up`` (group 3); SUMO changes them onto the AV lane."""
    rng = _rng(seed, "general_av")
    general_up = general_indices(spec, up.kind)
    gav_pos = min(GENERAL_AV_DEPART_POS, up.length / 2)
    vehicles = []
    for i, t in enumerate(_poisson(duration, veh_h, rng)):
        lane = general_up[int(rng.integers(len(general_up)))]  # drawn after all the arrival times
        where = f'departLane="{lane}" departPos="{gav_pos:g}" departSpeed="max"{end_on_av}'
        vehicles.append(_vehicle(t, 3, f'id="gav{i}" type="{AV_TYPE}" route="main"', where))
    return vehicles


def _entry_avs(duration: float, seed: int, veh_h: float, end_on_av: str) -> list[Vehicle]:
    """AVs entering by the direct-access ramp (group 4)."""
    times = _poisson(duration, veh_h, _rng(seed, "entry"))
    where = f'departLane="0" departSpeed="15"{end_on_av}'
    return [_vehicle(t, 4, f'id="in{i}" type="{AV_TYPE}" route="entry"', where) for i, t in enumerate(times)]


def write_routes(
    folder: str | Path,
    spec: CorridorSpec,
    duration: float,
    seed: int = 1,
    av_demand: str | float = "platoons",
    ramp_veh_h: float | Sequence[float] = 150.0,
    general_veh_h: float = 1500.0,
    exit_av_share: float = 0.0,
    entry_av_veh_h: float = 0.0,
    general_av_veh_h: float = 0.0,
    step_length: float = 0.1,
    params: ModelParams | None = None,
    platoons: Demand | None = None,
) -> Path:
    """Write ``corridor.rou.xml``: every vehicle explicit, departures sorted, all drawn from
    numpy generators seeded by ``seed`` (the same arguments give the same file).

    - Mainline AVs (vType ``cav``) on the AV lane of ``up`` at v_max, placed exactly
      (``sumo_hov.scenario.demand.insertion``, ``insertionChecks="none"``): ``av_demand="platoons"``
      gives the paper's platoons (Eqs. 17-18, ``platoons``: a ``Demand``, default its
      defaults); a number gives single AVs at that rate [veh/h] (Poisson, each gap at
      least the platoon headway (h v_max + D) / v_max; 0: an empty AV lane).
      ``exit_av_share`` of them are routed to the exit.
    - Ramp vehicles (``cav_ramp``) on each ramp: Poisson at ``ramp_veh_h`` [veh/h] (one number
      or one per ramp), ``departSpeed="15"`` so they can stop at x_g.
    - General traffic (``hdv``, passenger): Poisson at ``general_veh_h`` [veh/h], best general lane.
    - ``entry_av_veh_h``: AVs (``cav``) entering by the direct-access ramp (needs av_entry_before_site).
    - ``general_av_veh_h``: AVs (``cav``) departing on a general lane, 100 m into ``up``
      (needs avs_on_general); they end on the AV lane (``arrivalLane``), so SUMO changes them
      onto it. Mainline and entry AVs end on the AV lane too.

    ``step_length`` must be the run's (the exact placement of the mainline AVs depends on it).
    """
    p = params or ModelParams()
    edges = mainline(spec)
    ramp_rates = _ramp_rates(spec, ramp_veh_h)
    _check_demand(spec, exit_av_share, entry_av_veh_h, general_veh_h, general_av_veh_h)
    up, end_on_av = edges[0], f' arrivalLane="{roles(spec, edges[-1].kind).index("AV")}"'
    times = _mainline_times(duration, seed, av_demand, p, platoons)
    vehicles = _mainline_avs(times, seed, p, step_length, exit_av_share, roles(spec, up.kind).index("AV"), end_on_av)
    vehicles += _ramp_vehicles(duration, seed, ramp_rates)
    vehicles += _general_vehicles(duration, seed, general_veh_h)
    vehicles += _general_avs(duration, seed, general_av_veh_h, spec, up, end_on_av)
    vehicles += _entry_avs(duration, seed, entry_av_veh_h, end_on_av)
    return _write(Path(folder) / ROUTE_FILE, _head(p, _routes(spec, edges)), vehicles)


def _write(path: Path, head: list[str], vehicles: list[Vehicle]) -> Path:
    """The route file: its head, then the vehicles by departure (to the millisecond written), then group."""
    ordered = sorted(vehicles, key=lambda v: (round(v[0], 3), v[1]))
    body = head + [f"    {xml}" for _, _, xml in ordered] + ["</routes>"]
    path.write_text("\n".join(body) + "\n", encoding="utf-8")
    return path


def sumo_args(folder: str | Path, duration: float, step_length: float = 0.1, seed: int = 1) -> list[str]:
    """SUMO options (without the binary) for a corridor built into ``folder``: ballistic steps of
    ``step_length``, physical-overlap collisions (warned and written to ``collisions.xml``), no
    teleporting, quiet; SUMO's own seed (hdv driving) derived from ``seed``."""
    folder = Path(folder)
    files = ["-n", str(folder / NET_FILE), "-r", str(folder / ROUTE_FILE)]
    steps = ["--step-length", f"{step_length:g}", "--step-method.ballistic", "true", "--end", f"{duration:g}"]
    quiet = ["--no-step-log", "true", "--no-warnings", "true", "--time-to-teleport", "-1"]
    collisions = ["--collision.action", "warn", "--collision.mingap-factor", "0"]
    collisions += ["--collision-output", str(folder / "collisions.xml")]
    return files + steps + quiet + collisions + ["--seed", str(sumo_seed(seed))]
