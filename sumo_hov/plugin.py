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

``find_sites(net, av_lanes, ...)`` reads the SiteSpecs of a network's on-ramps from its
``.net.xml`` and ``describe`` shows their resolved geometry (:mod:`sumo_hov.sumo.discovery`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

from sumo_hov.control.arguments import FAILED_MERGES
from sumo_hov.control.controller import ControlError, HovController
from sumo_hov.control.entry import speed_warning
from sumo_hov.control.geometry import MergeSite, SiteError
from sumo_hov.model.params import Comms, ModelParams
from sumo_hov.model.release import open_lane_releases
from sumo_hov.sumo.av_lane import av_lane_of_class, trace_av_lane
from sumo_hov.sumo.discovery import describe, find_sites
from sumo_hov.sumo.session import Session
from sumo_hov.sumo.sites import SiteSpec, check_ids, check_number, resolve_sites

__all__ = [
    "Comms",
    "ControlError",
    "SiteError",
    "SiteSpec",
    "SiteWarning",
    "MergeSite",
    "HovController",
    "attach",
    "av_lane_of_class",
    "describe",
    "find_sites",
    "trace_av_lane",
]


def attach(
    api,
    av_lanes: Sequence[str],
    sites: Sequence[SiteSpec],
    params: ModelParams | None = None,
    av_types: Sequence[str] = ("av",),
    decision_interval: float = 0.1,
    backend: str | None = None,
    handback_distance: float = 1000.0,
    comms: Comms | None = None,
    seed: int = 0,
    failed_merges: str = "stop",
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
        handback_distance: an AV whose route leaves the AV lane is given back to SUMO this
            far [m] before the end of the last AV-lane lane it may use (docs/PLUGIN.md).
        comms: what the rules see of the other vehicles: delay, loss, noise (docs/MODEL.md,
            *Imperfect communication*); default: ideal, as in the paper.
        seed: seed of the communication errors' random stream (with ``comms``).
        failed_merges: ``"stop"``: a ramp vehicle that reaches the end of its merge region
            unmerged stops there and merges late (no vehicle is removed); ``"remove"``: the paper's.

    Raises:
        SiteError: a site does not fit the network (unknown lane, hold point outside the
            ramp, merge region longer than the acceleration lane, ...), a named vType is not
            loaded, or SUMO does not run with ballistic steps.

    Warns:
        SiteWarning: SUMO may teleport vehicles, or a site sees too little of the AV lane upstream.
    """
    session = Session.attach(api, backend)
    params = _check_arguments(params, comms, seed, av_types, handback_distance, failed_merges)
    step = _decision_step(session.step_length(), decision_interval, comms)
    resolved = _resolve(api, session, av_lanes, sites, av_types, params)
    ctrl = HovController(session, resolved, params, step, decision_interval, av_types=_driven_types(av_types, sites),
                         handback_distance=handback_distance, comms=comms, comms_seed=seed,
                         failed_merges=failed_merges)  # fmt: skip
    _warn_speed_limits(ctrl, params)
    return ctrl


def _check_arguments(params: ModelParams | None, comms: Comms | None, seed: int, av_types: Sequence[str],
                     handback_distance: float, failed_merges: str = "stop") -> ModelParams:  # fmt: skip
    """The arguments of :func:`attach` that need no simulation; the model parameters to use."""
    if params is not None and not isinstance(params, ModelParams):
        raise SiteError(f"params: expected a ModelParams, got {type(params).__name__}")
    if comms is not None and not isinstance(comms, Comms):
        raise SiteError(f"comms: expected a sumo_hov.model.params.Comms, got {type(comms).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SiteError(f"seed: expected a whole number >= 0, got {seed!r}"[:120])
    check_ids(av_types, "av_types")
    check_number(handback_distance, "handback_distance")
    if handback_distance < 0:
        raise SiteError(f"handback_distance: must be >= 0, got {handback_distance}")
    if failed_merges not in FAILED_MERGES:
        raise SiteError(f"failed_merges: expected 'stop' or 'remove', got {failed_merges!r}"[:120])
    return params or ModelParams()


def _decision_step(step: float, decision_interval: float, comms: Comms | None) -> float:
    """SUMO's step length ``step`` [s], after checking that the decision interval and the
    communication delay are whole multiples of it (decisions and messages fall on steps)."""
    ratio = check_number(decision_interval, "decision_interval", positive=True) / step
    if not math.isfinite(ratio):  # finite, but so large that it overflows in steps
        raise SiteError(f"decision_interval: {decision_interval} s is too large for SUMO's step ({step} s)")
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise SiteError(f"decision_interval: {decision_interval} s must be a whole multiple of SUMO's step ({step} s)")
    if comms is not None and abs(comms.delay / step - round(comms.delay / step)) > 1e-9:
        raise SiteError(f"comms.delay: {comms.delay} s must be a whole multiple of SUMO's step ({step} s)")
    return step


def _resolve(api, session: Session, av_lanes: Sequence[str], sites: Sequence[SiteSpec], av_types: Sequence[str],
             params: ModelParams) -> list[MergeSite]:  # fmt: skip
    """The sites resolved on the running network, after the checks of the simulation's vTypes
    and options; warns of a site that sees too little of the AV lane upstream."""
    resolved = resolve_sites(api, av_lanes, sites)
    check_types(session.vehicle_types(), av_types, sites)
    check_options(session, stacklevel=4)
    for site in resolved:
        if not open_lane_releases(site.upstream_end, site.hold_x, params):
            warnings.warn(
                f"site {site.name!r}: the AV lane starts only {-site.upstream_end:.0f} m before x = 0; an AV unseen "
                "there could reach the merge region before a ramp vehicle released now, so none is released onto an "
                "empty lane "
                "(docs/MODEL.md, decision 21): list AV lanes further upstream",
                SiteWarning,
                stacklevel=3,  # attach's caller
            )
    return resolved


def _driven_types(av_types: Sequence[str], sites: Sequence[SiteSpec]) -> tuple[str, ...]:
    """The vTypes the controller drives: the mainline AVs', then every site's ramp types."""
    return tuple(av_types) + tuple(t for spec in sites for t in spec.ramp_types)


def _warn_speed_limits(ctrl: HovController, params: ModelParams) -> None:
    """Warns of each site whose ramp speed limits bind (:func:`sumo_hov.control.entry.speed_warning`,
    the same words as ``sumo-hov sites``)."""
    for logic in ctrl.sites:
        text = speed_warning(logic.site, params)
        if text is not None:
            warnings.warn(text, SiteWarning, stacklevel=3)  # attach's caller


class SiteWarning(UserWarning):
    """The simulation runs, but not as the paper's method needs (the message says why)."""


def check_types(loaded: Sequence[str], av_types: Sequence[str], sites: Sequence[SiteSpec]) -> None:
    """Every named AV and ramp type must be one the simulation has loaded."""
    known = set(loaded)
    named = [("av_types", t) for t in av_types] + [
        (f"site {s.name!r} ramp_types", t) for s in sites for t in s.ramp_types
    ]
    for where, vtype in named:
        if vtype not in known:
            custom = sorted(t for t in known if not t.startswith("DEFAULT_"))
            raise SiteError(
                f"{where}: vType {vtype!r} is not loaded in the simulation (loaded: {', '.join(custom) or 'none'}); "
                "name the vTypes of your route files"
            )
    overlap = set(av_types) & {t for s in sites for t in s.ramp_types}
    if overlap:
        raise SiteError(f"vType(s) {', '.join(sorted(overlap))} are named both as AV types and as ramp types")


def check_options(session: Session, stacklevel: int = 3) -> None:
    """SUMO options the controller needs: ballistic steps (an error); no teleports (a warning:
    a teleport of a controlled vehicle stops the run; ``stacklevel`` as for ``warnings.warn``,
    from here)."""
    if session.option("step-method.ballistic").lower() not in ("true", "1"):
        raise SiteError("SUMO runs with Euler steps: start it with --step-method.ballistic true (docs/PLUGIN.md)")
    try:
        teleport = float(session.option("time-to-teleport"))
    except ValueError:
        teleport = 0.0
    if teleport >= 0:
        warnings.warn(
            f"SUMO teleports vehicles stuck for {teleport:g} s (--time-to-teleport): a queued ramp vehicle would be "
            "teleported onto the AV lane and the controller would stop with an error; start SUMO with "
            "--time-to-teleport -1",
            SiteWarning,
            stacklevel=stacklevel,
        )
