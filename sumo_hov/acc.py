"""The ACC law and vehicle dynamics: Eqs. (1), (2), (3a), (3b) and (5), vectorised.

Positions ``x`` are front-bumper positions along the AV lane [m], speeds ``v`` [m/s],
accelerations ``a`` [m/s^2]. Every function accepts numpy arrays or scalars and has no
knowledge of SUMO.
"""

from __future__ import annotations

import numpy as np

from sumo_hov.config import ModelParams


def acc_demand(x_lead, v_lead, x, v, a, p: ModelParams):
    """Eq. (1): unclipped desired acceleration of a vehicle following a leader.

    A vehicle with no leader is passed ``x_lead = inf``; its demand is then ``+inf`` and
    Eq. (3a) turns it into ``a_max`` (free road).
    """
    return p.alpha / p.h * (x_lead - x - p.D - p.h * v) + p.k * (v_lead - v) - p.xi * a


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


def speed_step(v, a, dt: float, v_max: float):
    """Advance speeds by one step with acceleration ``a`` under Eq. (3b), 0 <= v <= v_max.

    Returns ``(v_new, a_realised)``; where a limit of Eq. (3b) binds, the realised
    acceleration ``(v_new - v) / dt`` is smaller than ``a`` and becomes the vehicle's
    acceleration state (the car cannot accelerate while pinned at v_max). A speed within
    ``SPEED_SNAP`` of v_max is set to v_max, so that a platoon at equilibrium is an exact
    fixed point despite the rounding noise of SUMO's position arithmetic.
    """
    v_new = np.minimum(np.maximum(v + a * dt, 0.0), v_max)
    v_new = np.where(v_max - v_new < SPEED_SNAP, v_max, v_new)
    return v_new, (v_new - v) / dt


def lag_decay(dt: float, tau: float) -> float:
    """The factor e^(-dt/tau) of :func:`lag_step` (0 for tau = 0)."""
    return float(np.exp(-dt / tau)) if tau > 0 else 0.0


def vehicle_step(v: float, a: float, a_des: float, dt: float, decay: float, v_max: float) -> tuple[float, float]:
    """One vehicle's Eq. (2) and (3b) step in plain floats, bit-identical to
    :func:`lag_step` followed by :func:`speed_step`; returns (v_new, a_realised)."""
    a_new = a_des + (a - a_des) * decay
    v_new = min(max(v + a_new * dt, 0.0), v_max)
    if v_max - v_new < SPEED_SNAP:
        v_new = v_max
    return v_new, (v_new - v) / dt


def appendix_a_constants(p: ModelParams) -> dict[str, float]:
    """Eqs. (A2), (A4), (A5): lambda_1, lambda_2, theta and T of the linear ACC response.

    ``T`` is the time scale of Eq. (A5): the largest deceleration of a follower after a
    speed step ``dv`` (neglecting tau and xi) is ``dv / T`` (Eq. A1). For Table 1, T = 2 s.
    Underdamped parameter sets (complex lambdas) are rejected: Appendix A assumes real roots.
    """
    s = p.alpha + p.k
    disc = s * s - 4.0 * p.alpha / p.h
    if disc <= 0.0:
        raise ValueError("Appendix A needs real, distinct eigenvalues: (alpha + k)^2 > 4 alpha / h")
    lam1 = 0.5 * (-s + np.sqrt(disc))
    lam2 = 0.5 * (-s - np.sqrt(disc))
    theta = np.log(lam2 / lam1) / (lam1 - lam2)
    peak = lam1 * lam2 / (lam1 - lam2) * (np.exp(lam1 * theta) - np.exp(lam2 * theta))
    return {"lambda1": float(lam1), "lambda2": float(lam2), "theta": float(theta), "T": float(1.0 / peak)}


def appendix_a_max_decel(dv: float, p: ModelParams) -> float:
    """Eq. (A1): largest deceleration of b after a merge with speed difference ``dv``."""
    return dv / appendix_a_constants(p)["T"]
