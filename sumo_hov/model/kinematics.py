"""Kinematics the rules and the demand share: the equilibrium spacing of Eq. (1)."""

from __future__ import annotations

from sumo_hov.model.params import ModelParams


def equilibrium_spacing(p: ModelParams) -> float:
    """h v_max + D [m]: the front-to-front spacing at which Eq. (1) holds a follower at v_max."""
    return p.h * p.v_max + p.D
