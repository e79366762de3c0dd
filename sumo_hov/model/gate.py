"""The merge gate of the paper: Eq. (4) and the verification of Sec. 2, as pure functions.

Notation follows the paper: ``m`` is the ramp vehicle, ``a`` the AV-lane vehicle ahead of
it and ``b`` the one behind; ``x`` is the front-bumper position along the AV lane with
x = 0 at the start of the merge region. A missing ``a`` is passed as ``x_a = +inf`` and a
missing ``b`` as ``x_b = -inf``. The interpretations of ambiguous passages are numbered
decisions in ``docs/MODEL.md``.
"""

from __future__ import annotations

from sumo_hov.model.kinematics import equilibrium_spacing
from sumo_hov.model.params import ModelParams


def s_a(x_a, v_a, x_m, v_m, p: ModelParams):
    """Eq. (4a): S_a = x_a - x_m - D - h v_m + T_v (v_a - v_m)."""
    return x_a - x_m - p.D - p.h * v_m + p.t_v * (v_a - v_m)


def s_b(x_m, v_m, x_b, v_b, p: ModelParams):
    """Eq. (4b): S_b = x_m - x_b - D - h v_b + T_v (v_m - v_b)."""
    return x_m - x_b - p.D - p.h * v_b + p.t_v * (v_m - v_b)


def min_merge_spacing(p: ModelParams) -> float:
    """Smallest spacing x_a - x_b of a mergeable gap: 2 (h v_max + D) (Sec. 2, decision 1)."""
    return 2.0 * equilibrium_spacing(p)


def gap_verified(x_a, x_b, p: ModelParams):
    """Verification of Sec. 2: the gap between a and b is at least 2 h v_max + D.

    Written as spacing, x_a - x_b >= 2 (h v_max + D) (decision 1); ``gap_reading = "spacing"``
    reads the printed 2 h v_max + D as a spacing instead (the ablation).
    """
    return x_a - x_b >= (min_merge_spacing(p) if p.gap_reading == "gap" else 2.0 * p.h * p.v_max + p.D)


def gate_open(sa: float, sb: float, verified: bool, x_a, x_m, p: ModelParams) -> bool:
    """Whether m may change lanes now: a verified gap, S_a >= 0 and S_b >= 0 (Eq. 4), and
    at least ``merge_min_gap`` between m and a (x_a - x_m - D, decision 2; without D where
    ``min_gap_with_d`` is false, the ablation)."""
    gap = x_a - x_m - p.D if p.min_gap_with_d else x_a - x_m
    return verified and sa >= 0 and sb >= 0 and gap >= p.merge_min_gap
