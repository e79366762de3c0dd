"""Kinematics the rules, the demand and the leaving AVs share: Eq. (1)'s equilibrium spacing,
the speed difference it absorbs, and a braking vehicle's stopping point."""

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
