"""The safety condition of a merge (decision 24): the spacings b and its followers need to absorb m's speed."""

import numpy as np
import pytest

from sumo_hov.model.kinematics import absorbed_speed_difference
from sumo_hov.model.params import ModelParams
from sumo_hov.model.safety import (
    absorbs,
    accelerate_spacing,
    chain_min_spacing,
    entry_spacing,
    hold_spacing,
    m_is_free,
)

P = ModelParams()


@pytest.mark.parametrize("dv", [1.0, 5.0, 10.0, 12.0])
def test_the_hold_spacing_keeps_the_chain_at_least_d_apart_and_a_metre_less_does_not(dv):
    s = hold_spacing(dv, P)
    enough, short = chain_min_spacing(np.array([s, s - 1.0]), P.v_max - dv, P.v_max, P)
    assert enough >= P.D
    assert short < P.D


def test_beyond_the_hold_limit_b_reaches_a_steady_m_from_any_spacing():
    limit = absorbed_speed_difference(P)  # 12.33 m/s for Table 1 at 38 m/s
    far = chain_min_spacing(np.array([100.0, 300.0]), P.v_max - limit - 0.5, P.v_max, P)
    assert np.all(far < P.D)
    assert np.all(chain_min_spacing(np.array([100.0, 300.0]), P.v_max - limit + 0.5, P.v_max, P) >= P.D)


@pytest.mark.parametrize("v_m", [0.0, 5.0, 11.1, 20.0, 28.0])
def test_an_accelerating_m_needs_at_most_the_accelerate_spacing(v_m):
    s = accelerate_spacing(v_m, P)
    assert chain_min_spacing(np.array([s]), v_m, P.v_max, P, m_demand=P.a_max)[0] >= P.D


def test_a_standing_m_needs_a_far_b_and_a_free_road_ahead():
    assert not absorbs(np.inf, P.v_max, 0.0, 0.0, -100.0, P.v_max, P)
    assert absorbs(np.inf, P.v_max, 0.0, 0.0, -accelerate_spacing(0.0, P), P.v_max, P)
    assert not absorbs(20.0, P.v_max, 0.0, 0.0, -accelerate_spacing(0.0, P), P.v_max, P)  # a too close: m not free


def test_m_is_free_when_a_is_an_equilibrium_spacing_ahead_and_not_slower_than_b():
    assert m_is_free(P.D + P.h * 38.0, 38.0, 0.0, 38.0, P)
    assert not m_is_free(P.D + P.h * 38.0 - 0.1, 38.0, 0.0, 38.0, P)
    assert not m_is_free(1000.0, 30.0, 0.0, 38.0, P)


@pytest.mark.parametrize("t_v", [0.0, 1.0, 2.5, 4.0])
@pytest.mark.parametrize("v_m", [28.0, 32.0, 38.0])
def test_the_condition_does_not_bind_where_the_gate_admits_a_merge_at_the_papers_entry_speeds(t_v, v_m):
    p = ModelParams(t_v=t_v)
    v_b = p.v_max
    spacing = p.D + p.h * v_b + t_v * (v_b - v_m)  # S_b = 0 (Eq. 4b): the closest the gate lets b be
    assert absorbs(0.0 + 10.0 + p.D, v_b, 0.0, v_m, -spacing, v_b, p)  # a only 10 m ahead: m not free


def test_behind_a_faster_m_there_is_nothing_to_absorb():
    assert absorbs(np.inf, 38.0, 0.0, 30.0, -P.D, 25.0, P)
    assert absorbs(15.0, 38.0, 0.0, 30.0, -3.0, 25.0, P)  # how close Eq. (4) lets b be stays the paper's
    assert entry_spacing(30.0, 25.0, P) == -np.inf


def test_the_release_rule_leaves_the_hold_spacing_where_eq_1_absorbs_and_else_the_accelerate_spacing():
    assert entry_spacing(30.0, 38.0, P) == hold_spacing(8.0, P)
    assert entry_spacing(11.1, 36.0, P) == accelerate_spacing(11.1, P)


def test_the_condition_binds_where_the_gate_admits_a_speed_difference_eq_1_cannot_absorb():
    p = ModelParams(t_v=0.0)
    v_m = 26.0  # dv = 12 m/s: S_b = 0 leaves 45.5 m, braking at d_max with the lag needs 49.5 m
    assert not absorbs(10.0 + p.D, p.v_max, 0.0, v_m, -(p.D + p.h * p.v_max), p.v_max, p)
    assert chain_min_spacing(np.array([p.D + p.h * p.v_max]), v_m, p.v_max, p)[0] < p.D
