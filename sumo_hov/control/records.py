"""Plain records of the controller: per-vehicle state, phases, attempts, statistics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from sumo_hov.model.acc import lag_factors, mid_lag_factor


class Phase(StrEnum):
    """Where the one ramp vehicle of a site is in its merge (docs/MODEL.md)."""

    PLACED = "placed"
    """Added at x_g by a managed queue, not yet in the simulation."""
    WAITING = "waiting"
    """At rest at x_g, waiting for the release rule (Eqs. 8-11)."""
    APPROACH = "approach"
    """Released, x_g < x_m < 0 (Eq. 12)."""
    REGION = "region"
    """In the merge region 0 <= x_m < L, under the region rules (Eqs. 4, 5, 13-16)."""
    MERGING = "merging"
    """The lane change into the AV lane is ordered; SUMO carries it out at the next step."""
    LATE = "late"
    """Reached L unmerged: stopping, or standing, at L until it can merge (decision 25)."""


class Role(StrEnum):
    """What a vehicle is to the controller now (:meth:`HovController.roles`; sumo-gui's colours)."""

    AV = "av"
    """An AV on the AV lane, driven by the ACC law."""
    QUEUED = "queued"
    """A ramp vehicle not yet released: at x_g, or on its way there (a user's demand)."""
    M = "m"
    """The ramp vehicle a site released: approaching, in the merge region, merging."""
    A = "a"
    """The AV ahead of m's merge point (the release pair's, then m's neighbour in the region)."""
    B = "b"
    """The AV behind m's merge point."""


@dataclass(slots=True)
class VehicleState:
    """The controller's state of one vehicle (an AV on the AV lane, or a ramp vehicle)."""

    a: float = 0.0
    """Acceleration state of Eq. (2) at the end of the last step [m/s^2]."""
    v_set: float = math.nan
    """Last speed commanded to SUMO [m/s] (nan: none yet)."""
    v_seen: float | None = None
    """Speed SUMO reported when the vehicle was last read [m/s] (None: not read yet; the
    integrals of Eqs. 6-7 start at the second reading)."""

    cause: int = -1
    """Index of the site whose merge disturbs this vehicle (-1: none; docs/PLUGIN.md,
    *Per-site results*): set by that site's merge, Eq. (13)/(16) or Appendix A braking,
    inherited from a disturbed leader, cleared when the vehicle settles."""

    def copy(self) -> VehicleState:
        return VehicleState(self.a, self.v_set, self.v_seen, self.cause)


@dataclass(frozen=True)
class StepTiming:
    """The step length and the constants of one exact step of Eq. (2) at that length."""

    dt: float
    """SUMO step length [s]."""
    every: int
    """Steps per decision interval."""
    decay: float
    gain: float
    mid_lag: float
    demand_dt: float
    """The step over which Eq. (1) is predicted to its midpoint (0: evaluated at the step's start)."""

    @classmethod
    def of(cls, step_length: float, decision_interval: float, tau: float, first_order: bool = False) -> StepTiming:
        """The constants at ``step_length``; ``first_order``: the earlier scheme (Eq. 1 at the
        step's start, the speed advanced by the end-of-step acceleration), for the ablation."""
        decay, gain = lag_factors(step_length, tau)
        every = max(1, round(decision_interval / step_length))
        if first_order:
            return cls(step_length, every, decay, decay * step_length, 0.0, 0.0)
        return cls(step_length, every, decay, gain, mid_lag_factor(step_length, tau), step_length)


@dataclass
class Attempt:
    """The one ramp vehicle of a site that is at x_g or on its way to merging."""

    vid: str
    queued_at: float
    """Time it joined the queue (arrival for finite demand, else when placed) [s]."""
    head_at: float | None = None
    """Time it stood at x_g as head of the queue [s]."""
    phase: Phase = Phase.PLACED
    release_at: float | None = None
    m_demand: float = 0.0
    """m's desired acceleration decided at the last tick in the region [m/s^2]."""
    rule: str = ""
    """The region rule that decided ``m_demand`` (``RegionDecision.rule``)."""
    late_at: float | None = None
    """Time it reached L unmerged (decision 25) [s]."""
    a: str | None = None
    """The AV ahead of m's merge point the rules last used (None: none, or the open lane's)."""
    b: str | None = None
    """The AV behind it."""
    released: tuple[str | None, str | None] | None = None
    """(a, b) of the pair that released m (None in it: the open lane's virtual vehicle)."""


@dataclass
class LaneStats:
    """Running sums and extremes on the AV lane, from SUMO's reported speeds and positions."""

    acc_sq: float = 0.0
    """Sum over AV-lane vehicles of the integral of theta(a) a^2 dt (Eq. 6) [m^2/s^3]."""
    dec_sq: float = 0.0
    """Same for theta(-a) a^2 (Eq. 7)."""
    min_gap: float = float("inf")
    """Smallest bumper-to-bumper gap on the AV lane [m]."""
    max_decel: float = 0.0
    """Largest deceleration of an AV-lane vehicle between two steps [m/s^2]."""
    speed_violations: int = 0
    """AV-lane samples with a speed outside [0, v_max]."""
    emergency_steps: int = 0
    """AV updates in which the emergency layer braked harder than d_max (decision 26)."""
    emergency_max: float = 0.0
    """The hardest deceleration it demanded [m/s^2]."""
    negative_gaps: int = 0


@dataclass
class SiteStats:
    """What one merge site measured."""

    merges: int = 0
    failed_merges: int = 0
    late_merges: int = 0
    """Ramp vehicles that reached L unmerged and stopped there to merge late (decision 25; one
    still waiting at the end of the run counts too)."""
    late_waits: list[float] = field(default_factory=list)
    """The time from reaching L to the merge of those that merged [s]."""
    waits: list[float] = field(default_factory=list)
    """Head-of-queue waits at x_g [s]."""
    queue_times: list[float] = field(default_factory=list)
    """Release time minus the time the vehicle joined the queue [s]."""
    entry_speeds: list[float] = field(default_factory=list)
    queue_samples: int = 0
    queue_sum: float = 0.0
    queue_max: int = 0
    releases: int = 0
    spill_samples: int = 0
    """Decision ticks at which the queue reached back to the ramp's first lane (demand mode)."""
    pending_max: int = 0
    """Most of this ramp's vehicles waiting at once to be inserted by SUMO (demand mode)."""
    pending: int = 0
    """This ramp's vehicles waiting to be inserted at the last tick (demand mode)."""


def event(t: float, site: str, kind: str, vid: str, x: float | None = None, v: float | None = None, **extra) -> dict:
    """One row of the events table (releases, merges, failed merges, Appendix A episodes)."""
    return {"time": round(t, 6), "site": site, "event": kind, "vehicle": vid, "x": x, "speed": v, **extra}
