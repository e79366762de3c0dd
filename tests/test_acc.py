"""Eqs. (1)-(3), (5) and the Appendix A constants, without SUMO."""

import math

import numpy as np
import pytest

from sumo_hov.acc import (
    acc_demand,
    appendix_a_constants,
    appendix_a_max_decel,
    clip_demand,
    follow_demand,
    lag_step,
    speed_step,
)
from sumo_hov.config import ModelParams

P = ModelParams()


def test_follower_at_equilibrium_gap_and_equal_speed_wants_no_acceleration():
    v = 38.0
    x_lead = 100.0 + P.D + P.h * v
    assert acc_demand(x_lead, v, 100.0, v, 0.0, P) == pytest.approx(0.0)


def test_demand_combines_headway_error_relative_speed_and_acceleration_feedback():
    # 5 m short of equilibrium, leader 2 m/s slower, current acceleration 1 m/s^2
    v = 30.0
    x_lead = P.D + P.h * v - 5.0
    expected = P.alpha / P.h * (-5.0) + P.k * (-2.0) - P.xi * 1.0
    assert acc_demand(x_lead, v - 2.0, 0.0, v, 1.0, P) == pytest.approx(expected)


def test_demand_is_limited_to_minus_d_max_and_a_max():
    assert clip_demand(-50.0, P) == -P.d_max
    assert clip_demand(50.0, P) == P.a_max
    assert clip_demand(0.3, P) == 0.3


def test_vehicle_without_leader_accelerates_at_a_max():
    assert follow_demand(np.inf, P.v_max, 0.0, 20.0, 0.0, P) == P.a_max


def test_demand_is_vectorised_over_vehicles():
    x = np.array([0.0, 50.0])
    out = follow_demand(np.array([50.0, np.inf]), np.array([38.0, 38.0]), x, np.array([38.0, 38.0]), np.zeros(2), P)
    assert out.shape == (2,)
    assert out[1] == P.a_max


def test_lag_relaxes_towards_the_demand_with_time_constant_tau():
    a = lag_step(0.0, 1.0, dt=P.tau, tau=P.tau)
    assert a == pytest.approx(1.0 - math.exp(-1.0))
    # many small steps converge to the same exact solution
    b = 0.0
    for _ in range(100):
        b = lag_step(b, 1.0, dt=P.tau / 100, tau=P.tau)
    assert b == pytest.approx(a)


def test_zero_response_time_gives_the_demand_at_once():
    assert lag_step(0.0, 2.0, 0.1, 0.0) == 2.0


def test_speed_is_pinned_at_v_max_and_the_realised_acceleration_is_zero_there():
    v_new, a_real = speed_step(np.array([38.0, 37.95]), np.array([1.0, 1.0]), 0.1, 38.0)
    assert v_new.tolist() == [38.0, 38.0]
    assert a_real[0] == 0.0
    assert a_real[1] == pytest.approx(0.5)


def test_speed_never_goes_negative():
    v_new, a_real = speed_step(0.1, -2.0, 0.1, 38.0)
    assert v_new == 0.0
    assert a_real == pytest.approx(-1.0)


def test_appendix_a_time_scale_is_two_seconds_for_table_1():
    c = appendix_a_constants(P)
    assert c["lambda1"] == pytest.approx(-1.0)
    assert c["lambda2"] == pytest.approx(-2.0)
    assert c["theta"] == pytest.approx(math.log(2.0))
    assert c["T"] == pytest.approx(2.0)


def test_largest_deceleration_after_a_ten_metre_per_second_step_is_five():
    assert appendix_a_max_decel(10.0, P) == pytest.approx(5.0)


def test_appendix_a_rejects_underdamped_parameters():
    with pytest.raises(ValueError, match="real"):
        appendix_a_constants(ModelParams(alpha=2.0, k=0.0, h=1.0))


def test_a_speed_within_rounding_noise_of_v_max_snaps_to_v_max():
    v_new, a_real = speed_step(np.array([38.0, 38.0]), np.array([-3.6e-14, -1e-3]), 0.1, 38.0)
    assert v_new[0] == 38.0 and a_real[0] == 0.0
    assert v_new[1] < 38.0


def test_the_single_vehicle_step_is_bit_identical_to_the_vectorised_one():
    from sumo_hov.acc import lag_decay, vehicle_step

    rng = np.random.default_rng(0)
    n = 2000
    v = np.concatenate([rng.uniform(0, 38, n - 3), [38.0, 38.0, 0.05]])
    a = rng.uniform(-3, 3, n)
    a_des = rng.uniform(-3, 3, n)
    a_des[-3] = -3.6e-13  # rounding noise at v_max snaps back
    for tau in (0.5, 0.0):
        vec_v, vec_a = speed_step(v, lag_step(a, a_des, 0.1, tau), 0.1, 38.0)
        for i in range(n):
            assert vehicle_step(float(v[i]), float(a[i]), float(a_des[i]), 0.1, lag_decay(0.1, tau), 38.0) == (
                vec_v[i],
                vec_a[i],
            )
