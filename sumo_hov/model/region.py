"""The rules for m inside the merge region (0 < x_m < L): Eqs. (5), (13)-(16), as pure functions.

Notation as in :mod:`sumo_hov.model.gate`; the interpretations of ambiguous passages are
decisions 2-5 of ``docs/MODEL.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

from sumo_hov.model.acc import follow_demand
from sumo_hov.model.gate import gap_verified, gate_open, s_a, s_b
from sumo_hov.model.params import ModelParams
from sumo_hov.model.safety import absorbs


def eq14_demand(x_a, v_a, x_b, v_b, x_m, v_m, a_m, use_b: bool, p: ModelParams):
    """Eq. (14): demand of m when verification fails.

    ``use_b`` selects Eq. (14c) (position m ahead of b) instead of Eq. (14b) (follow a).
    With ``p.eq14_with_d`` the spacing includes D as in Eqs. (1), (4), (5) (decision 3).
    """
    d = p.D if p.eq14_with_d else 0.0
    if use_b:
        big_a = -(p.alpha / p.h * (x_m - x_b - d - p.h * v_b) + p.k * (v_m - v_b))
    else:
        big_a = p.alpha / p.h * (x_a - x_m - d - p.h * v_m) + p.k * (v_a - v_m)
    return min(max(-p.d_max, big_a - p.xi * a_m), p.a_max)


@dataclass(frozen=True)
class RegionDecision:
    """What the rules decide for m (and possibly b) at one decision tick in 0 < x_m < L."""

    m_demand: float
    """Desired acceleration of m [m/s^2]."""
    b_demand: float | None
    """Desired acceleration imposed on b (Eqs. 13, 16), or None to leave b to its ACC."""
    merge: bool
    """True when the gate of Eq. (4) and the 10 m gap allow the lane change now."""
    rule: str
    """Which equation decided: merge, eq5, eq5+eq13, eq14b, eq14c, eq15, eq16."""
    s_a: float
    s_b: float
    verified: bool


def region_decision(x_a, v_a, x_b, v_b, x_m, v_m, a_m, merge_length: float, p: ModelParams) -> RegionDecision:
    """Rules for an unmerged m inside the merge region (Eqs. 4, 5, 13-16; decisions 2, 4, 5).

    Order: (i) merge if the gap is verified, S_a >= 0, S_b >= 0, x_a - x_m - D is at
    least ``merge_min_gap`` and the AVs behind can absorb m's speed (decision 24; if they cannot,
    m follows Eq. 5 and gains speed, rule ``absorb``); (ii) past L/2, Eq. (15) if S_a < 0, else Eq. (16) if
    S_b < 0 (Eq. 16 first where both are negative with ``midpoint_priority = "eq16"``);
    (iii) in a verified gap Eq. (5) for m, with Eq. (13) for b if S_b < 0; (iv) otherwise
    Eq. (14): (14c) if only S_b < 0, else (14b).
    """
    sa = float(s_a(x_a, v_a, x_m, v_m, p))
    sb = float(s_b(x_m, v_m, x_b, v_b, p))
    verified = bool(gap_verified(x_a, x_b, p))
    follow_a = float(follow_demand(x_a, v_a, x_m, v_m, a_m, p))

    def decide(m_demand, rule, b_demand=None, merge=False):
        return RegionDecision(float(m_demand), b_demand, merge, rule, sa, sb, verified)

    if gate_open(sa, sb, verified, x_a, x_m, p):
        if absorbs(x_a, v_a, x_m, v_m, x_b, v_b, p):
            return decide(follow_a, "merge", merge=True)
        return decide(follow_a, "absorb")  # decision 24: the AVs behind could not absorb m's speed yet
    if x_m >= 0.5 * merge_length:
        eq15_first = p.midpoint_priority == "eq15"
        if sa < 0 and (eq15_first or sb >= 0):
            return decide(-0.5 * p.d_max, "eq15")
        if sb < 0:
            return decide(0.0, "eq16", b_demand=-p.d_max)
    if verified:
        if sb < 0:
            return decide(follow_a, "eq5+eq13", b_demand=-p.d_max)
        return decide(follow_a, "eq5")
    use_b = sb < 0 <= sa
    m_demand = eq14_demand(x_a, v_a, x_b, v_b, x_m, v_m, a_m, use_b, p)
    return decide(m_demand, "eq14c" if use_b else "eq14b")
