"""The ACC law and vehicle dynamics: Eqs. (1), (2), (3a), (3b) and (5), vectorised.

Positions ``x`` are front-bumper positions along the AV lane [m], speeds ``v`` [m/s],
accelerations ``a`` [m/s^2]. Every function accepts numpy arrays or scalars and has no
knowledge of SUMO.
"""

from __future__ import annotations

import math

import numpy as np

from sumo_hov.model.params import ModelParams


def acc_demand(x_lead, v_lead, x, v, a, p: ModelParams):
    """Eq. (1): unclipped desired acceleration of a vehicle following a leader.

    A vehicle with no leader is passed ``x_lead = inf``; its demand is then ``+inf`` and
    Eq. (3a) turns it into ``a_max`` (free road).
    """
    return p.alpha / p.h * (x_lead - x - p.D - p.h * v) + p.k * (v_lead - v) - p.xi * a


def held_demand(x_lead, v_lead, a_lead, x, v, a, dt: float, mid_lag: float, p: ModelParams):
    """Eq. (1), unclipped, at the middle of the coming step: the demand to hold over it.

    The controller holds a^d constant over each step. Holding Eq. (1)'s value at the
    start of the step is a first-order scheme (the demand lags by dt/2 on average);
    holding its value at the step's midpoint makes the loop second order
    (docs/MODEL.md, "Time integration"). The midpoint state is predicted from the state
    at the start: gap and speeds advance with the current accelerations (leader and
    follower), and the follower's own acceleration at the midpoint is that of Eq. (2)
    under the held demand, a + (a^d - a) ``mid_lag`` with ``mid_lag`` = 1 - e^(-dt/(2 tau)),
    which makes the xi term implicit: a^d = (L - xi a (1 - mid_lag)) / (1 + xi mid_lag),
    L being the headway and relative-speed terms at the midpoint. A vehicle with no leader
    is passed ``x_lead = inf`` (free road: +inf, a_max after Eq. 3a). At equilibrium
    (equal speeds, no acceleration) it equals Eq. (1) up to the factor 1 / (1 + xi mid_lag).
    """
    half = 0.5 * dt
    gap = (x_lead - x) + (v_lead - v) * half + (a_lead - a) * (0.5 * half * half)
    v_mid = v + a * half
    dv_mid = (v_lead - v) + (a_lead - a) * half
    big_l = p.alpha / p.h * (gap - p.D - p.h * v_mid) + p.k * dv_mid
    return (big_l - p.xi * a * (1.0 - mid_lag)) / (1.0 + p.xi * mid_lag)


def held_demand_of(dt: float, mid_lag: float, p: ModelParams):
    """:func:`held_demand` for one step length and parameter set, as a function of the six
    states only: the constants folded once (the per-step loop's form), the arithmetic in the
    same order, so its results are bit-identical (tested)."""
    half = 0.5 * dt
    half_sq = 0.5 * half * half
    gain, big_d, h, k = p.alpha / p.h, p.D, p.h, p.k
    xi, lag_rest, denominator = p.xi, 1.0 - mid_lag, 1.0 + p.xi * mid_lag

    def demand(x_lead: float, v_lead: float, a_lead: float, x: float, v: float, a: float) -> float:
        dv = v_lead - v
        big_l = gain * ((x_lead - x) + dv * half + (a_lead - a) * half_sq - big_d - h * (v + a * half)) + k * (
            dv + (a_lead - a) * half
        )
        return (big_l - xi * a * lag_rest) / denominator

    return demand


def mid_lag_factor(dt: float, tau: float) -> float:
    """1 - e^(-dt/(2 tau)), the share of the way to a held demand that Eq. (2) covers in half
    a step (1 for tau = 0)."""
    return -math.expm1(-0.5 * dt / tau) if tau > 0 else 1.0


def clip_demand(a_des, p: ModelParams):
    """Eq. (3a): limit a desired acceleration to [-d_max, a_max]."""
    if isinstance(a_des, float):  # plain floats (and numpy scalars) without numpy's overhead
        return min(max(a_des, -p.d_max), p.a_max)
    return np.minimum(np.maximum(a_des, -p.d_max), p.a_max)


def follow_demand(x_lead, v_lead, x, v, a, p: ModelParams):
    """Eq. (5) (and Eq. 1 with 3a): the clipped ACC demand with respect to a leader."""
    return clip_demand(acc_demand(x_lead, v_lead, x, v, a, p), p)


def lag_step(a, a_des, dt: float, tau: float):
    """Eq. (2), tau da/dt + a = a^d, integrated exactly over dt with a^d held constant."""
    if tau == 0.0:
        return np.asarray(a_des, dtype=float)
    decay = np.exp(-dt / tau)
    return a_des + (a - a_des) * decay


SPEED_SNAP = 1e-9
"""[m/s] A new speed within this of v_max is v_max (docs/MODEL.md, decision 18)."""

ACC_SNAP = 1e-8
"""[m/s^2] At v_max, an acceleration state above -ACC_SNAP is 0 (decisions 11, 18): a car
held at v_max does not accelerate, and a state of rounding size does not linger."""


def lag_factors(dt: float, tau: float) -> tuple[float, float]:
    """The two constants of one exact step of Eq. (2) with a^d held: ``(decay, gain)``.

    Over a step of length dt, a(t) = a^d + (a_0 - a^d) e^(-t/tau), so the lagged
    acceleration at the end of the step is a^d + (a_0 - a^d) decay and the speed change,
    its exact integral, is a^d dt + (a_0 - a^d) gain, with decay = e^(-dt/tau) and
    gain = tau (1 - decay) [s]. For tau = 0 the response is immediate: decay = gain = 0.
    """
    if tau <= 0.0:
        return 0.0, 0.0
    decay = math.exp(-dt / tau)
    return decay, -tau * math.expm1(-dt / tau)


def integrate_step(v, a, a_des, dt: float, tau: float, v_max: float):
    """Eqs. (2) and (3b) over one step with a^d held: ``(v_new, a_new)``, vectorised.

    The speed change is the exact integral of the lagged acceleration (docs/MODEL.md,
    "Time integration"); ``a_new`` is the state of the ODE at the end of the step. Where
    a limit of Eq. (3b) binds (v_new = 0 or v_max, or within ``SPEED_SNAP`` below v_max),
    the state is not allowed to push further against it: a car held at v_max does not
    accelerate, so a state above -``ACC_SNAP`` becomes 0 there (and a negative one at
    v = 0); this keeps the lag from winding up while the speed is pinned (decision 11). The realised
    acceleration of the step is (v_new - v) / dt, which is what SUMO's speeds show.
    """
    decay, gain = lag_factors(dt, tau)
    v, a, a_des = np.asarray(v, float), np.asarray(a, float), np.asarray(a_des, float)
    a_new = a_des + (a - a_des) * decay
    v_free = v + a_des * dt + (a - a_des) * gain
    at_top = v_free >= v_max - SPEED_SNAP
    at_bottom = v_free <= 0.0
    v_new = np.where(at_top, v_max, np.maximum(v_free, 0.0))
    a_new = np.where(at_top & (a_new > -ACC_SNAP), 0.0, a_new)
    a_new = np.where(at_bottom & (a_new < 0.0), 0.0, a_new)
    return v_new, a_new


def vehicle_step(
    v: float, a: float, a_des: float, dt: float, decay: float, gain: float, v_max: float
) -> tuple[float, float]:
    """One vehicle's Eq. (2) and (3b) step in plain floats, bit-identical to
    :func:`integrate_step` (``decay, gain`` from :func:`lag_factors`); returns (v_new, a_new)."""
    return speed_limits(v + a_des * dt + (a - a_des) * gain, a_des + (a - a_des) * decay, v_max)


def speed_limits(v_free: float, a_new: float, v_max: float) -> tuple[float, float]:
    """Eq. (3b) on one vehicle's step: the speed limited to [0, v_max] (within ``SPEED_SNAP``
    of v_max is v_max), and an acceleration state that does not push against a binding limit
    (decision 11). Shared by the ACC step and the ramp approach."""
    if v_free >= v_max - SPEED_SNAP:
        return v_max, (0.0 if a_new > -ACC_SNAP else a_new)
    if v_free <= 0.0:
        return 0.0, (0.0 if a_new < 0.0 else a_new)
    return v_free, a_new
