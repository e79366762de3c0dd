"""Kinematics the rules, the demand and the leaving AVs share: Eq. (1)'s equilibrium spacing,
the speed difference it absorbs, a braking vehicle's stopping point, and the deceleration an
emergency needs."""

from __future__ import annotations

import math

from sumo_hov.model.params import ModelParams


def equilibrium_spacing(p: ModelParams) -> float:
    """h v_max + D [m]: the front-to-front spacing at which Eq. (1) holds a follower at v_max."""
    return p.h * p.v_max + p.D


def absorbed_speed_difference(p: ModelParams) -> float:
    """The largest speed difference dv [m/s] to a slower leader that Eq. (1) absorbs from
    equilibrium spacing (12.3 m/s for Table 1).

    Eq. (1) from equilibrium spacing h v_max + D behind a leader slower by dv starts braking
    when the spacing has shrunk by (h k / alpha) dv, then brakes at d_max after the lag tau:
    it stops short while

        dv^2 / (2 d_max) + tau dv < h v_max + (h k / alpha) dv,

    that is while dv^2 + 2 d_max c dv - 2 d_max h v_max < 0 with c = tau - h k / alpha; the
    positive root of the quadratic is dv = d_max (-c + sqrt(c^2 + 2 h v_max / d_max)).
    """
    c = p.tau - p.h * p.k / p.alpha
    return p.d_max * (-c + math.sqrt(c * c + 2.0 * p.h * p.v_max / p.d_max))


def stopping_point(x: float, v: float, p: ModelParams) -> float:
    """x + v tau + v^2 / (2 d_max) + D [m]: where a vehicle whose front is at ``x`` at speed
    ``v`` must have room up to if it brakes at d_max after the lag tau of Eq. (2) and stops D
    short (the lag covers v tau at the old speed, the braking v^2 / (2 d_max))."""
    return x + v * p.tau + v * v / (2.0 * p.d_max) + p.D


def emergency_decel(room: float, u: float, a: float, tau: float) -> float:
    """The least deceleration A [m/s^2] that keeps a vehicle closing on its leader at ``u`` > 0
    from using up more than ``room`` (its spacing minus D), from its acceleration state ``a``
    through the lag tau of Eq. (2), the leader holding its speed (decision 26); inf where none does.

    Under a held demand -A, a(t) = -A + (a + A) e^(-t/tau), so by time t the speed has dropped by at
    least A t - max(a + A, 0) tau and the spacing used up is at most (u + max(a + A, 0) tau)^2 / (2 A).
    Where A <= -a (already braking harder) that is u^2 / (2 A) <= room: A = u^2 / (2 room). Else
    (u + (a + A) tau)^2 <= 2 A room, a quadratic in A whose smaller root is the answer.
    """
    if room <= 0.0:
        return math.inf
    plain = u * u / (2.0 * room)
    if plain <= -a or tau == 0.0:
        return plain
    c = u + a * tau
    half_b = room - c * tau  # tau^2 A^2 - 2 (room - c tau) A + c^2 <= 0
    disc = half_b * half_b - tau * tau * c * c
    if half_b <= 0.0 or disc < 0.0:
        return math.inf
    root = (half_b - math.sqrt(disc)) / (tau * tau)
    return root if root >= -a else math.inf  # a root below -a is outside the quadratic's case: none suffices


def emergency_need(room: float, v: float, v_lead: float, a_lead: float, a: float, tau: float) -> float:
    """The least deceleration [m/s^2] that keeps a follower at ``v`` (state ``a``) from using up more
    than ``room`` (spacing minus D) behind a leader at ``v_lead`` (decision 26): against a leader
    that holds its speed (:func:`emergency_decel` of the speed difference), and, where the leader
    brakes (``a_lead`` < 0) and may go on to a stop, against its stopping point ahead
    (``v_lead^2 / (2 |a_lead|)`` further). 0 where neither closes in."""
    need = emergency_decel(room, v - v_lead, a, tau) if v > v_lead else 0.0
    if a_lead < 0.0 and v > 0.0:
        need = max(need, emergency_decel(room + v_lead * v_lead / (-2.0 * a_lead), v, a, tau))
    return need
