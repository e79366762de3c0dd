"""The controller's arguments: checked, and its sites' state machines built from them."""

from __future__ import annotations

import numpy as np

from sumo_hov.control.geometry import MergeSite
from sumo_hov.control.records import StepTiming, VehicleState
from sumo_hov.control.site_logic import SimReader, SiteLogic
from sumo_hov.model.params import ModelParams

REFILLS = ("gate", "merged")
FAILED_MERGES = ("remove", "stop")
"""What happens to a ramp vehicle that reaches L unmerged: removed (the paper), or it stops at L
and merges from there (decision 25)."""


def shared_av_lane(sites: list[MergeSite], refill: str) -> dict[str, float]:
    """The AV lane (lane -> s of its start) every site shares; ValueError for no sites, an
    unknown ``refill``, or sites on different AV lanes."""
    if not sites:
        raise ValueError("at least one merge site is needed")
    if refill not in REFILLS:
        raise ValueError(f"refill: {refill!r} is not 'gate' or 'merged'")
    av_lanes = sites[0].av_lanes
    if any(dict(site.av_lanes) != dict(av_lanes) for site in sites):
        raise ValueError("all merge sites must share one AV lane (the same lanes and offsets)")
    return av_lanes


def site_logics(
    sites: list[MergeSite], p: ModelParams, timing: StepTiming, reader: SimReader, ramp_state: dict[str, VehicleState],
    events: list[dict], refill: str, ramp_arrivals: dict[str, np.ndarray] | None, failed_merges: str = "remove",
) -> list[SiteLogic]:  # fmt: skip
    """Each site's :class:`SiteLogic`, numbered in order (the index its disturbances carry)."""
    if failed_merges not in FAILED_MERGES:
        raise ValueError(f"failed_merges: {failed_merges!r} is not 'remove' or 'stop'")
    arrivals, late = ramp_arrivals or {}, failed_merges == "stop"
    logics = [SiteLogic(site, p, timing, reader, ramp_state, events, refill, arrivals.get(site.name), late)
              for site in sites]  # fmt: skip
    for k, logic in enumerate(logics):
        logic.index = k
    return logics
