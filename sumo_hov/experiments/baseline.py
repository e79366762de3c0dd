"""SUMO's own merging on sumo-hov's network and demand: the baselines of ``sumo-hov compare``.

What a SUMO user gets without sumo-hov: the same generated network (sumo_hov.scenario.network), the
same seeded mainline platoons (sumo_hov.scenario.demand, Eqs. 17-18, inserted exactly as under the
controller), the same ramp demand, and the AVs driven by one of SUMO's car-following models
with its lane changer merging the ramp vehicles from the acceleration lane into the AV lane
by itself: no hold point, no release rule, no gate. The settings of each configuration and
why they are SUMO's best honest ones are in docs/BASELINES.md.

Ramp demand: an unlimited queue (``ramp_veh_per_h = 0``) keeps one ramp vehicle waiting in
SUMO's insertion queue at x_g at every step (a new one is added the step the last one is
inserted), so a vehicle starts from rest at x_g whenever SUMO finds room there (a dense flow
would do the same but grows SUMO's insertion backlog without bound, and SUMO tries every
pending vehicle every step); finite demand is the same Poisson arrivals as under the
controller (``streams(seed)["ramp"]``), inserted at rest at x_g. Ramp vehicles are named
``ramp.<n>`` under both.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sumo_hov.experiments.runner import ROUTES, advance, start_folder, write_sumocfg
from sumo_hov.experiments.runner import sumo_options as hov_options
from sumo_hov.scenario.config import Scenario, to_toml
from sumo_hov.scenario.demand import ramp_arrivals, streams, write_routes
from sumo_hov.scenario.ids import MAIN_PREFIX, RAMP_ROUTE, RAMP_TYPE
from sumo_hov.scenario.network import NetworkSpec
from sumo_hov.sumo.session import Session

RAMP_ROUTES = "ramp.rou.xml"


@dataclass(frozen=True)
class SumoMethod:
    """One configuration of SUMO's own models for the AVs (mainline and ramp alike)."""

    name: str
    car_follow_model: str
    """SUMO's carFollowModel of the AV vTypes."""
    lc_model: str = "LC2013"
    cf_params: dict[str, str] = field(default_factory=dict)
    """Further vType attributes of the car-following model (beyond tau = h, accel, decel, ...)."""
    lc_params: dict[str, str] = field(default_factory=dict)
    """Lane-change model attributes (lcCooperative, lcAssertive, ...)."""
    sumo_args: tuple[str, ...] = ()
    """Further SUMO options the configuration needs (SL2015: a lateral resolution)."""
    summary: str = ""

    def vtype_attrs(self) -> dict[str, str]:
        return {"carFollowModel": self.car_follow_model, "laneChangeModel": self.lc_model,
                **self.cf_params, **self.lc_params}  # fmt: skip


LC2013 = {"lcStrategic": "1.0", "lcCooperative": "1.0", "lcSpeedGain": "1.0", "lcKeepRight": "1.0",
          "lcAssertive": "1.0", "lcSigma": "0"}  # fmt: skip
"""LC2013 at SUMO's documented defaults, written out so that the run records them: full
cooperation (followers on the AV lane slow down to open a gap for a blocked ramp vehicle),
strategic changes on (a ramp vehicle must leave the acceleration lane before its end)."""

METHODS: dict[str, SumoMethod] = {
    m.name: m
    for m in (
        SumoMethod("sumo_krauss", "Krauss", lc_params=LC2013,
                   summary="SUMO's default car-following model (Krauss, sigma = 0, tau = h) and LC2013"),
        SumoMethod("sumo_krauss_nocoop", "Krauss", lc_params={**LC2013, "lcCooperative": "0"},
                   summary="Krauss and LC2013 without cooperation: AV-lane vehicles never slow down to let a "
                           "ramp vehicle in, which merges only into gaps it finds"),
        SumoMethod("sumo_idm", "IDM", lc_params=LC2013,
                   summary="IDM (tau = h, delta = 4, SUMO's defaults) and LC2013"),
        SumoMethod("sumo_acc", "ACC", lc_params=LC2013,
                   summary="SUMO's ACC model (Milanés & Shladover; tau = h, default gains) and LC2013"),
        SumoMethod("sumo_cacc", "CACC", lc_params=LC2013,
                   summary="SUMO's CACC model (tau = h, default gains; ACC towards a non-CACC leader) and LC2013"),
        SumoMethod("sumo_cacc_nocoop", "CACC", lc_params={**LC2013, "lcCooperative": "0"},
                   summary="CACC and LC2013 without cooperation"),
        SumoMethod("sumo_cacc_sl2015", "CACC", lc_model="SL2015",
                   lc_params={"lcStrategic": "1.0", "lcCooperative": "1.0", "lcSpeedGain": "1.0",
                              "lcKeepRight": "1.0", "lcAssertive": "1.0", "lcSigma": "0"},
                   sumo_args=("--lateral-resolution", "0.8"),
                   summary="SUMO's CACC model and the sublane lane changer SL2015 (lateral resolution 0.8 m)"),
    )
}  # fmt: skip
OVERTAKE_RIGHT = ("--lanechange.overtake-right", "true")
"""SUMO's switch that lets a vehicle pass a slower one in the lane to its left: the ramp's
acceleration lane is left of the AV lane, so without it LC2013 and SL2015 keep the AV-lane
vehicles from passing a slow ramp vehicle beside them above 60 km/h (docs/BASELINES.md)."""
METHODS.update({
    f"{m.name}_otr": dataclasses.replace(m, name=f"{m.name}_otr", sumo_args=(*m.sumo_args, *OVERTAKE_RIGHT),
                                         summary=f"{m.summary}; overtaking on the right allowed")
    for m in list(METHODS.values())
})  # fmt: skip
"""The SUMO configurations ``compare`` can run (docs/BASELINES.md says why each setting), each
also as ``<name>_otr`` with overtaking on the right allowed."""


def ramp_routes_xml(scenario: Scenario, spec: NetworkSpec) -> str:
    """Finite ramp demand: the controller's Poisson arrivals, inserted at rest at x_g on the
    ramp (the vTypes and routes are in the main route file); none for an unlimited queue
    (:class:`UnlimitedRamp` feeds it)."""
    run, demand = scenario.run, scenario.demand
    where = f'type="{RAMP_TYPE}" route="{RAMP_ROUTE}" departLane="0" departPos="{spec.hold_pos:g}" departSpeed="0"'
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<routes>"]
    if demand.ramp_veh_per_h > 0:
        arrivals = ramp_arrivals(run.duration, demand.ramp_veh_per_h, streams(run.seed)["ramp"])
        lines += [f'    <vehicle id="ramp.{i}" {where} depart="{t:.3f}"/>' for i, t in enumerate(arrivals)]
    lines.append("</routes>")
    return "\n".join(lines) + "\n"


class UnlimitedRamp:
    """An unlimited queue at x_g for SUMO's own merging: one ramp vehicle always waits in
    SUMO's insertion queue (at rest at x_g); SUMO inserts it when there is room."""

    def __init__(self, session: Session, hold_pos: float):
        self.session, self.hold_pos, self.added = session, hold_pos, 0
        self._waiting: str | None = None

    def step(self) -> None:
        if self._waiting is not None and self._waiting in self.session.pending():
            return
        self._waiting = f"ramp.{self.added}"
        self.session.add_vehicle(self._waiting, RAMP_ROUTE, RAMP_TYPE, 0, self.hold_pos, 0.0)
        self.added += 1


def sumo_options(scenario: Scenario, method: SumoMethod) -> dict[str, str]:
    """The run's SUMO options: sumo-hov's (runner.sumo_options), with the ramp demand added."""
    options = hov_options(scenario)
    options["route-files"] = f"{ROUTES},{RAMP_ROUTES}"
    return options


def prepare(scenario: Scenario, method: SumoMethod, out: Path) -> tuple[NetworkSpec, Path]:
    """Network, routes (mainline as under the controller, AVs on ``method``) and .sumocfg.

    The mainline AVs keep their scheduled departures and positions, but with SUMO's insertion
    checks: once a queue reaches back to the network's start, SUMO delays their insertion (the
    delay counts in the comparison's ``trip_delay_s``) instead of placing them into the queue at
    v_max (which collides).
    Under sumo-hov no insertion is ever delayed (``max_depart_delay_s`` = 0)."""
    spec, schedule = start_folder(scenario, out)
    write_routes(out / ROUTES, scenario, spec, schedule, av_attrs=method.vtype_attrs(), insertion_checks=True)
    (out / RAMP_ROUTES).write_text(ramp_routes_xml(scenario, spec), encoding="utf-8")
    (out / "scenario.toml").write_text(to_toml(scenario), encoding="utf-8")
    return spec, write_sumocfg(out, sumo_options(scenario, method))


def simulate(
    scenario: Scenario, method: SumoMethod, cfg: Path, observer: Callable[[Session], None] | None = None,
    extra_args: list[str] | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Run SUMO alone (its own models move every vehicle); ``observer(session)`` after each step."""
    run = scenario.run
    args = ["-c", str(cfg), *method.sumo_args, *(extra_args or [])]
    started = time.perf_counter()
    with Session(args, backend=run.backend) as session:
        phases = [] if observer is None else [lambda: observer(session)]
        if scenario.demand.ramp_veh_per_h <= 0:
            feed = UnlimitedRamp(session, NetworkSpec(scenario.geometry).hold_pos)
            feed.step()
            phases.append(feed.step)
        advance(session, round(run.duration / run.step_length), phases)
        pending = session.pending()
    mainline = sum(vid.startswith(MAIN_PREFIX) for vid in pending)
    return {"wall_time_s": time.perf_counter() - started, "mainline_pending": mainline}
