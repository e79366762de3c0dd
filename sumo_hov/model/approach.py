"""The ramp vehicle's approach from x_g to x = 0: Eq. (12) with the lag of Eq. (2), exactly.

After its release m accelerates by a_m^d = min{k (v_m0 - v_m), a_max} (Eq. 12). The lag of
Eq. (2) makes this a linear system on each piece of a^d, solved in closed form, so an
approach does not depend on how time is cut into steps (docs/MODEL.md, "Time integration").
"""

from __future__ import annotations

import math

import numpy as np

from sumo_hov.model.acc import lag_factors, speed_limits
from sumo_hov.model.params import ModelParams


def approach_demand(v_m, v_m0: float, p: ModelParams):
    """Eq. (12): a_m^d = min{k (v_m0 - v_m), a_max} while x_g < x_m < 0."""
    if isinstance(v_m, float):
        return min(p.k * (v_m0 - v_m), p.a_max)
    return np.minimum(p.k * (v_m0 - v_m), p.a_max)


def _linear_flow(u: float, a: float, t: float, k: float, tau: float) -> tuple[float, float]:
    """Exact solution after time t of u' = a, tau a' + a = -k u (u = v - v_m0).

    The matrix exponential of A = [[0, 1], [-k/tau, -1/tau]] in closed form:
    e^(At) = e^(mu t) [c(t) I + s(t) (A - mu I)], mu = -1/(2 tau), w^2 = mu^2 - k/tau,
    c = cosh(w t), s = sinh(w t)/w (their trigonometric or polynomial forms where w^2 <= 0).
    For tau = 0 the lag vanishes: a = -k u and u decays as e^(-k t).
    """
    if tau <= 0.0:
        u_t = u * math.exp(-k * t)
        return u_t, -k * u_t
    mu = -0.5 / tau
    w2 = mu * mu - k / tau
    if w2 > 0.0:
        w = math.sqrt(w2)
        c, s = math.cosh(w * t), math.sinh(w * t) / w
    elif w2 < 0.0:
        w = math.sqrt(-w2)
        c, s = math.cos(w * t), math.sin(w * t) / w
    else:
        c, s = 1.0, t
    e = math.exp(mu * t)
    u_t = e * (c * u + s * (-mu * u + a))
    a_t = e * (c * a + s * (-k / tau * u + (-1.0 / tau - mu) * a))
    return u_t, a_t


def _held_flow(v: float, a: float, a_des: float, t: float, tau: float) -> tuple[float, float]:
    """Exact solution after time t of v' = a, tau a' + a = a_des (a_des constant)."""
    decay, gain = lag_factors(t, tau)
    return v + a_des * t + (a - a_des) * gain, a_des + (a - a_des) * decay


class _Pieces:
    """Eq. (12)'s a^d as three pieces in v, each with its exact flow: ``top`` (a_max, while
    v <= lo = v_m0 - a_max/k), ``linear`` (k (v_m0 - v)) and ``bottom`` (Eq. 3a's -d_max,
    above hi = v_m0 + d_max/k); with k = 0 both bounds are +inf."""

    __slots__ = ("v_m0", "p", "lo", "hi")

    def __init__(self, v_m0: float, p: ModelParams) -> None:
        k = p.k
        self.v_m0, self.p = v_m0, p
        self.lo = v_m0 - p.a_max / k if k > 0 else math.inf  # below: a^d = a_max
        self.hi = v_m0 + p.d_max / k if k > 0 else math.inf  # above: a^d = -d_max

    def flow(self, v0: float, a0: float, dt: float, piece: str) -> tuple[float, float]:
        p = self.p
        if piece == "top":
            return _held_flow(v0, a0, p.a_max, dt, p.tau)
        if piece == "bottom":
            return _held_flow(v0, a0, -p.d_max, dt, p.tau)
        if p.k == 0.0:
            return _held_flow(v0, a0, 0.0, dt, p.tau)
        u, a1 = _linear_flow(v0 - self.v_m0, a0, dt, p.k, p.tau)
        return u + self.v_m0, a1

    def piece_of(self, v0: float, a0: float) -> str:
        lo, hi = self.lo, self.hi
        if v0 < lo or (v0 == lo and a0 <= 0.0):
            return "top"
        if v0 > hi or (v0 == hi and a0 >= 0.0):
            return "bottom"
        return "linear"

    def inside(self, piece: str, v1: float) -> bool:
        lo, hi = self.lo, self.hi
        return (
            (piece == "top" and v1 <= lo) or (piece == "bottom" and v1 >= hi) or (piece == "linear" and lo <= v1 <= hi)
        )

    def exit_time(self, v: float, a: float, t: float, piece: str) -> float:
        """When the state (v, a) leaves ``piece`` within t, by bisection to 1e-12 s (the end
        of the bracket, just outside)."""
        lo_t, hi_t = 0.0, t
        while hi_t - lo_t > 1e-12:
            mid = 0.5 * (lo_t + hi_t)
            if self.inside(piece, self.flow(v, a, mid, piece)[0]):
                lo_t = mid
            else:
                hi_t = mid
        return hi_t

    def boundary(self, piece: str, v: float) -> float:
        """The boundary of ``piece`` that a state at ``v`` just crossed."""
        return self.lo if piece == "top" else self.hi if piece == "bottom" else (self.lo if v < self.lo else self.hi)


def approach_flow(v: float, a: float, t: float, v_m0: float, p: ModelParams) -> tuple[float, float]:
    """Eq. (12) with the lag of Eq. (2), integrated exactly over a time t: ``(v, a)``.

    a^d = min{k (v_m0 - v), a_max} is continuous in v and piecewise linear: a_max while
    v <= v_m0 - a_max/k, linear above. Each piece is solved in closed form and the switch
    between them located by bisection (to 1e-12 s), so the result does not depend on how
    t is cut into steps. Eq. (3a)'s lower limit -d_max binds only above v_m0 + d_max/k and
    is a third, held, piece. Speeds are not limited here (see :func:`approach_step`).
    """
    pieces = _Pieces(v_m0, p)
    for _ in range(8):  # a piece boundary is crossed at most a few times in one step
        piece = pieces.piece_of(v, a)
        v1, a1 = pieces.flow(v, a, t, piece)
        if pieces.inside(piece, v1) or t <= 1e-12:
            return v1, a1
        hi_t = pieces.exit_time(v, a, t, piece)
        v, a = pieces.flow(v, a, hi_t, piece)
        v = pieces.boundary(piece, v)
        t -= hi_t
    return pieces.flow(v, a, t, pieces.piece_of(v, a))


def approach_step(v: float, a: float, dt: float, v_m0: float, p: ModelParams) -> tuple[float, float]:
    """One step of the approach (Eq. 12 with Eq. 2, exactly) under Eq. (3b): ``(v_new, a_new)``.

    The limits 0 <= v <= v_max act as in :func:`sumo_hov.model.acc.speed_limits`."""
    return speed_limits(*approach_flow(v, a, dt, v_m0, p), p.v_max)
