"""Safe merging at any entry speed: can the AVs behind m absorb its speed? (docs/MODEL.md, decision 24)

When m changes onto the AV lane at v_m in front of b arriving at v_b > v_m, b and the AVs behind
it must come down to m's speed under their own ACC law, Eqs. (1)-(3) with the lag of Eq. (2),
braking at most d_max (Eq. 3a). Whether they can depends on the spacing s = x_m - x_b and on what
m does next. With dv = v_b - v_m:

- m **holds** its speed. If b brakes at d_max at once, its acceleration reaches -d_max through
  the lag, a(t) = -d_max (1 - e^(-t/tau)), so its speed has dropped by d_max (t - tau (1 - e^(-t/tau)))
  >= d_max (t - tau): the spacing it uses up is at most tau dv + dv^2 / (2 d_max), and
  :func:`hold_spacing` = D + tau dv + dv^2 / (2 d_max) keeps it >= D. Eq. (1) brakes that early only up
  to the speed difference of :func:`~sumo_hov.model.kinematics.absorbed_speed_difference` (12.3 m/s
  for Table 1 at 38 m/s): beyond it the law brakes once the spacing is down to D + h v_b +
  (h k / alpha) dv, too late, and, clipped at -d_max, b reaches m whatever the spacing was. A b
  slower now but far behind arrives at up to v_max, so the limit is on v_max - v_m.
- m **accelerates** at a_max, as Eq. (5) has it when a leaves it free (:func:`m_is_free`). b's
  speed never exceeds v_max and m's has risen by a_max (t - tau) after t, so the spacing used up is
  at most tau dv' + dv'^2 / (2 a_max) with dv' = v_max - v_m, whatever b does: ``accelerate_spacing``.
  A standing or slow m needs a large spacing (about 267 m from rest at 38 m/s), but one always exists.

:func:`chain_min_spacing` checks both by simulating the chain (m, b and ``FOLLOWERS`` AVs behind b
at the equilibrium spacing) with the controller's own integration (tests/unit/test_safety.py).
:func:`absorbs` is the condition the release rule and the gate respect. At the paper's entry speed
(28 m/s into 38 m/s, dv = 10 m/s) the hold spacing is 37.5 m, below the 45.5 m that S_b >= 0
implies at T_v = 0, so the condition does not bind there.
"""

from __future__ import annotations

import math

import numpy as np

from sumo_hov.model.acc import clip_demand, held_demand, integrate_step, mid_lag_factor
from sumo_hov.model.kinematics import absorbed_speed_difference, stopping_point
from sumo_hov.model.params import ModelParams

FOLLOWERS = 4
"""AVs simulated behind b, at the equilibrium spacing and at v_b (a platoon arriving behind the gap)."""
TABLE_DT = 0.1
"""[s] Step of :func:`chain_min_spacing` (the paper's decision interval)."""
SETTLE = 20.0
"""[s] Simulated beyond the time the speed difference takes to close at d_max."""


def hold_spacing(dv: float, p: ModelParams) -> float:
    """D + tau dv + dv^2 / (2 d_max) [m]: the spacing b braking at d_max with the lag needs to
    come down by ``dv`` behind a vehicle that holds its speed (its stopping point, relative)."""
    return stopping_point(0.0, max(dv, 0.0), p)


def accelerate_spacing(v_m: float, p: ModelParams) -> float:
    """D + tau dv' + dv'^2 / (2 a_max) with dv' = v_max - v_m [m]: the spacing m accelerating at
    a_max with the lag needs ahead of any b that cannot exceed v_max."""
    dv = max(p.v_max - v_m, 0.0)
    return p.D + p.tau * dv + dv * dv / (2.0 * p.a_max)


def chain_min_spacing(
    spacing, v_m, v_b: float, p: ModelParams, dt: float = TABLE_DT, m_demand: float | None = None
) -> np.ndarray:
    """The smallest front-to-front spacing of any consecutive pair (m-b, b-c, ...) while b and the
    ``FOLLOWERS`` behind it absorb the speed of an m that holds ``v_m`` (or, given ``m_demand``,
    holds that demand, e.g. a_max, through the lag), for each (initial spacing
    x_m - x_b, v_m) pair of the broadcast arrays ``spacing`` and ``v_m``; b and its followers start
    at ``v_b`` without acceleration, the followers at the equilibrium spacing h v_b + D."""
    spacing, v_m = (a.ravel() for a in np.broadcast_arrays(np.asarray(spacing, float), np.asarray(v_m, float)))
    n = FOLLOWERS + 2
    x = -(spacing[:, None] + (p.h * v_b + p.D) * np.arange(-1, n - 1))
    x[:, 0] = 0.0
    v = np.full((spacing.size, n), float(v_b))
    v[:, 0] = v_m
    a = np.zeros_like(v)
    mid_lag = mid_lag_factor(dt, p.tau)
    worst = spacing.copy()
    closing = np.maximum(v_b - v_m, 0.5)  # the slowest approach still ends: b reaches m's speed
    approach = float(np.max((spacing - p.D) / closing))
    steps = math.ceil((approach + max(v_b - float(np.min(v_m)), 0.0) / min(p.d_max, p.a_max) + SETTLE) / dt)
    for _ in range(steps):
        a_des = np.full_like(a, m_demand or 0.0)
        a_des[:, 1:] = clip_demand(held_demand(x[:, :-1], v[:, :-1], a[:, :-1], x[:, 1:], v[:, 1:], a[:, 1:],
                                               dt, mid_lag, p), p)  # fmt: skip
        v_new, a_new = integrate_step(v, a, a_des, dt, p.tau, p.v_max)
        if m_demand is None:
            v_new[:, 0], a_new[:, 0] = v_m, 0.0
        x += 0.5 * (v + v_new) * dt  # SUMO's ballistic position update
        v, a = v_new, a_new
        worst = np.minimum(worst, np.min(x[:, :-1] - x[:, 1:], axis=1))
    return worst


def m_is_free(x_a: float, v_a: float, x_m: float, v_b: float, p: ModelParams) -> bool:
    """Whether a leaves m free to accelerate: a is at least b's equilibrium distance ahead of m and
    not slower than b, so Eq. (5) demands at least (alpha + k)(v_b - v_m) > 0 of m."""
    return x_a - x_m - p.D - p.h * v_b >= 0.0 and v_a >= v_b


def absorbs(x_a: float, v_a: float, x_m: float, v_m: float, x_b: float, v_b: float, p: ModelParams) -> bool:
    """The safety condition of a merge (decision 24): b and the AVs behind it come down to m's speed
    with a spacing of at least D, braking at most d_max, whether m holds its speed or, where a
    leaves it free, accelerates."""
    spacing, dv = x_m - x_b, v_b - v_m
    if dv <= 0.0:
        return True  # nothing to absorb: b is not faster (how close Eq. 4 lets it be is the paper's)
    if spacing >= hold_spacing(dv, p) and p.v_max - v_m <= absorbed_speed_difference(p):
        return True
    return m_is_free(x_a, v_a, x_m, v_b, p) and spacing >= accelerate_spacing(v_m, p)


def entry_spacing(v_m: float, v_b: float, p: ModelParams) -> float:
    """The spacing x_m - x_b [m] the release rule leaves for an m entering at ``v_m`` (decision 24):
    the hold spacing where Eq. (1) absorbs m's speed, else the spacing an accelerating m needs
    (the gate then also asks a to leave m free)."""
    if v_m >= v_b:
        return -math.inf  # nothing to absorb: Eq. (11b) alone
    if p.v_max - v_m <= absorbed_speed_difference(p):
        return hold_spacing(v_b - v_m, p)
    return accelerate_spacing(v_m, p)
