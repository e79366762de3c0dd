"""The approach on a ramp with speed limits (decision 20 of docs/MODEL.md).

A ramp's lanes may be slower than the paper's constant-a_max approach assumes. Then m follows
Eq. (12) towards the lower of v_m0 and what the limits ahead allow, and the release rule's
prediction of its arrival at x = 0 (T_m, v_m0 of Eqs. 10c, 11) is shifted by what the limits
change (:func:`limited_arrival`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sumo_hov.model.acc import speed_limits
from sumo_hov.model.approach import approach_flow, approach_step
from sumo_hov.model.params import ModelParams
from sumo_hov.model.release import Arrival, expected_entry_speed


@dataclass(frozen=True)
class SpeedLimits:
    """Speed limits along a ramp's path, in the site's x (decision 20).

    ``pieces`` are (x_start, x_end, limit) of the ramp's lanes, junction internal lanes and
    acceleration lanes, in any order; a vehicle is subject to the limit of the lane its front
    is on. The *envelope* at x is the highest speed from which every limit ahead can be met
    braking at ``decel``: min over the lanes ahead of sqrt(limit^2 + 2 decel (x_start - x)),
    and the current lane's limit.
    """

    pieces: tuple[tuple[float, float, float], ...]
    decel: float

    def envelope(self, x: float, v_cap: float) -> float:
        v = v_cap
        for x0, x1, limit in self.pieces:
            if x1 <= x or limit >= v:
                continue
            v = min(v, limit if x0 <= x else math.sqrt(limit * limit + 2.0 * self.decel * (x0 - x)))
        return v

    def lowest(self, lo: float, hi: float) -> float:
        """The lowest limit on [lo, hi) (inf without one)."""
        return min((limit for x0, x1, limit in self.pieces if x1 > lo and x0 < hi), default=math.inf)


def limited_step(v: float, a: float, x: float, dt: float, v_free: float, a_free: float, limits: SpeedLimits,
                 p: ModelParams) -> tuple[float, float]:  # fmt: skip
    """Eq. (3b) with the lanes' limits: the step's speed ``v_free`` (state ``a_free``) is capped
    by the envelope at both ends of the step (the front may reach x + max(v, v_free) dt)."""
    cap = min(limits.envelope(x, p.v_max), limits.envelope(x + max(v, v_free) * dt, p.v_max))
    if v_free <= cap:
        return v_free, a_free
    return speed_limits(v_free, a_free, cap)


def limited_approach_step(v: float, a: float, x: float, dt: float, v_m0: float, p: ModelParams,
                          limits: SpeedLimits) -> tuple[float, float]:  # fmt: skip
    """One step of the approach on a ramp with speed limits (decision 20): Eq. (12) with the
    lag, integrated exactly, towards the lower of v_m0 and the envelope where m will be after
    its response time tau + 1/k, held over the step; then the envelope as a speed limit."""
    look = x + v * (p.tau + (1.0 / p.k if p.k > 0 else 0.0))
    target = min(v_m0, limits.envelope(look, p.v_max))
    v_free, a_free = approach_flow(v, a, dt, target, p)
    return limited_step(v, a, x, dt, v_free, a_free, limits, p)


def predict_arrival(hold_x: float, p: ModelParams, limits: SpeedLimits | None, dt: float = 0.01):
    """Time from release at x_g to x = 0, and the speed there, of the approach from rest
    (Eq. 12 with the lag; with ``limits`` the limited profile), by steps of ``dt`` with SUMO's
    ballistic positions, interpolated at x = 0."""
    v_m0 = expected_entry_speed(hold_x, p)
    x, v, a, t = hold_x, 0.0, 0.0, 0.0
    while x < 0.0:
        if limits is None:
            v_new, a_new = approach_step(v, a, dt, v_m0, p)
        else:
            v_new, a_new = limited_approach_step(v, a, x, dt, v_m0, p, limits)
        x_new = x + 0.5 * (v + v_new) * dt
        if x_new >= 0.0:
            u = (0.0 - x) / (x_new - x)
            return t + u * dt, v + u * (v_new - v)
        x, v, a, t = x_new, v_new, a_new, t + dt
        if t > 3600.0:
            raise ValueError(f"the approach from x_g = {hold_x} m never reaches x = 0 under the ramp's speed limits")
    return t, v


def limited_arrival(hold_x: float, p: ModelParams, limits: SpeedLimits) -> Arrival:
    """The release rule's prediction on a ramp whose limits bind (decision 20): the paper's
    T_m and v_m0 (Eqs. 10c, 11), shifted by what the limits change in the approach's time to
    x = 0 and its speed there, so that without binding limits it is exactly the paper's."""
    paper = Arrival.paper(hold_x, p)
    t_free, v_free = predict_arrival(hold_x, p, None)
    t_lim, v_lim = predict_arrival(hold_x, p, limits)
    return Arrival(paper.t_m + (t_lim - t_free), paper.v_m0 - (v_free - v_lim))


def ramp_limits_bind(hold_x: float, merge_length: float, p: ModelParams, limits: SpeedLimits) -> bool:
    """Whether the limits change anything: somewhere from x_g to L the envelope is below
    v_max (the region rules may drive m up to v_max), or the approach's target v_m0."""
    return limits.lowest(hold_x, merge_length) < p.v_max or any(
        limits.envelope(x, p.v_max) < min(p.v_max, expected_entry_speed(hold_x, p))
        for x in np.linspace(hold_x, 0.0, 301)
    )
