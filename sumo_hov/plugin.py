"""Attach the controller to your own SUMO simulation (see docs/PLUGIN.md).

    import libsumo  # or traci
    from sumo_hov.plugin import SiteSpec, attach

    libsumo.start(["sumo", "-c", "my_corridor.sumocfg", "--step-method.ballistic", "true"])
    ctrl = attach(libsumo, av_lanes=[...], sites=[SiteSpec(...), ...], av_types=("cav",))
    while libsumo.simulation.getMinExpectedNumber() > 0:
        libsumo.simulationStep()
        ctrl.step()                     # or: libsumo.addStepListener(ctrl.step_listener())
    print(ctrl.site_metrics(), ctrl.lane_metrics())
    ctrl.events_frame().to_csv("events.csv")

The AV lane must admit AVs only (lane permissions); the controller commands every vehicle
on it and refuses to go on if it meets one of another type. Vehicles that are not AVs
are left to SUMO. Ramp vehicles (a site's ``ramp_types``) come from your own demand: they
drive to the hold point under SUMO, stop there, and are released and merged by the
controller one at a time per site.
"""

from __future__ import annotations

from collections.abc import Sequence

from sumo_hov.config import ModelParams
from sumo_hov.controller import HovController
from sumo_hov.sim import Session
from sumo_hov.site import MergeSite, SiteError, SiteSpec, resolve_sites

__all__ = ["SiteError", "SiteSpec", "MergeSite", "HovController", "attach"]


def attach(
    api,
    av_lanes: Sequence[str],
    sites: Sequence[SiteSpec],
    params: ModelParams | None = None,
    av_types: Sequence[str] = ("av",),
    decision_interval: float = 0.1,
    backend: str | None = None,
) -> HovController:
    """A controller for a running simulation.

    Args:
        api: the ``libsumo`` module, the ``traci`` module or a ``traci`` connection, after start.
        av_lanes: the normal lanes of the AV lane from upstream to downstream, covering every
            site (junction internal lanes between them are found from the network).
        sites: the merge sites on that AV lane.
        params: model parameters (Table 1 and T_v, v_max); default: the paper's.
        av_types: vTypes of the mainline AVs (the ramp types come from the sites).
        decision_interval: interval of the release and merge decisions [s].
        backend: ``"libsumo"`` or ``"traci"``; guessed from ``api`` if not given.

    Raises:
        SiteError: a site does not fit the network (unknown lane, hold point outside the
            ramp, merge region longer than the acceleration lane, ...).
    """
    session = Session.attach(api, backend)
    resolved = resolve_sites(api, av_lanes, sites)
    step_length = session.step_length()
    ramp_types = tuple(t for spec in sites for t in spec.ramp_types)
    return HovController(
        session,
        resolved,
        params or ModelParams(),
        step_length,
        decision_interval,
        av_types=tuple(av_types) + ramp_types,
    )
