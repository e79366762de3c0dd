"""Eqs. (1)-(3), (5), their time integration and the Appendix A constants, without SUMO."""

import math

import numpy as np
import pytest

from sumo_hov.model.acc import (
    acc_demand,
    clip_demand,
    follow_demand,
    held_demand,
    integrate_step,
    lag_factors,
    lag_step,
    mid_lag_factor,
    vehicle_step,
)
from sumo_hov.model.appendix_a import appendix_a_constants, appendix_a_max_decel
from sumo_hov.model.params import ModelParams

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


def test_speed_is_pinned_at_v_max_and_the_state_does_not_wind_up_there():
    v_new, a_new = integrate_step(np.array([38.0, 37.95]), np.array([1.0, 1.0]), np.array([1.0, 1.0]), 0.1, 0.5, 38.0)
    assert v_new.tolist() == [38.0, 38.0]
    assert a_new.tolist() == [0.0, 0.0]  # a car held at v_max does not accelerate


def test_a_vehicle_pinned_at_v_max_brakes_as_soon_as_it_is_asked_to():
    _, a = integrate_step(38.0, 0.0, 3.0, 0.1, 0.5, 38.0)
    v_new, a_new = integrate_step(38.0, a, -2.0, 0.1, 0.5, 38.0)
    decay, gain = lag_factors(0.1, 0.5)
    assert float(v_new) == pytest.approx(38.0 - 2.0 * (0.1 - gain))
    assert float(a_new) == pytest.approx(-2.0 * (1.0 - decay))


def test_speed_never_goes_negative():
    v_new, a_new = integrate_step(0.1, -2.0, -2.0, 0.1, 0.5, 38.0)
    assert v_new == 0.0
    assert a_new == 0.0


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.02, 0.013, 0.25])
@pytest.mark.parametrize(("a0", "a_des"), [(0.0, -2.0), (1.5, -2.0), (-1.0, 3.0)])
def test_one_vehicle_follows_the_analytic_response_to_a_step_in_demand_at_any_step_length(dt, a0, a_des):
    """Eq. (2) with a^d held from t = 0: a(t) = a^d + (a0 - a^d) e^(-t/tau), v = v0 + its integral.

    v(t) is exact to rounding. x(t) advances by SUMO's ballistic rule (v_old + v_new)/2 dt,
    whose error per step is |a - a^d| dt^3 / (12 tau) (the speed is not linear within the
    step), summed over the response: at most |a0 - a^d| dt^2 / 12.
    """
    tau, v0 = P.tau, 20.0
    v, a, x = v0, a0, 0.0
    decay, gain = lag_factors(dt, tau)
    for n in range(1, round(6.0 / dt) + 1):
        v_new, a = vehicle_step(v, a, a_des, dt, decay, gain, 38.0)
        x += 0.5 * (v + v_new) * dt
        v = v_new
        t = n * dt
        e = math.exp(-t / tau)
        assert a == pytest.approx(a_des + (a0 - a_des) * e, abs=1e-12)
        assert v == pytest.approx(v0 + a_des * t + (a0 - a_des) * tau * (1 - e), abs=1e-11)
        x_exact = v0 * t + a_des * t * t / 2 + (a0 - a_des) * tau * (t - tau * (1 - e))
        assert abs(x - x_exact) <= abs(a0 - a_des) * dt * dt / 12 + 1e-9


def _platoon(dt: float, n: int = 6, t_end: float = 30.0) -> dict[int, np.ndarray]:
    """Speeds every 0.1 s of a platoon whose leader brakes at d_max for 3 s, then recovers,
    stepped as the controller steps it: Eq. (1) at mid-step held (held_demand), Eq. (3a),
    the exact lag and speed integral, and SUMO's ballistic positions."""
    v, a = np.full(n, P.v_max), np.zeros(n)
    x = -np.arange(n)[::-1] * (P.h * P.v_max + P.D)  # index n - 1 leads
    mid_lag = mid_lag_factor(dt, P.tau)
    every, out = round(0.1 / dt), {}
    for k in range(round(t_end / dt) + 1):
        if k % every == 0:
            out[k // every] = v.copy()
        x_lead, v_lead, a_lead = np.append(x[1:], np.inf), np.append(v[1:], P.v_max), np.append(a[1:], 0.0)
        a_des = clip_demand(held_demand(x_lead, v_lead, a_lead, x, v, a, dt, mid_lag, P), P)
        if 2.0 <= k * dt < 5.0:
            a_des[-1] = -P.d_max
        v_new, a = integrate_step(v, a, a_des, dt, P.tau, P.v_max)
        x = x + 0.5 * (v + v_new) * dt  # SUMO's ballistic position update
        v = v_new
    return out


def test_a_platoon_converges_at_second_order_as_the_step_shrinks():
    """The speed integral is exact and the demand held over a step is Eq. (1) at its
    midpoint, so the whole loop is second order: halving the step quarters the error."""
    ref = _platoon(0.00625)
    errors = [max(np.max(np.abs(run[i] - ref[i])) for i in run) for run in map(_platoon, (0.1, 0.05, 0.025))]
    assert errors[0] < 0.02  # [m/s] at 0.1 s
    for coarse, fine in zip(errors, errors[1:], strict=False):
        assert 3.5 < coarse / fine < 4.6


def test_holding_the_start_of_step_demand_would_be_only_first_order():
    """The reason for held_demand: Eq. (1) at the start of each step halves the error only."""

    def start_of_step(dt):
        v, a = np.full(6, P.v_max), np.zeros(6)
        x = -np.arange(6)[::-1] * (P.h * P.v_max + P.D)
        out = {}
        for k in range(round(30.0 / dt) + 1):
            if k % round(0.1 / dt) == 0:
                out[k // round(0.1 / dt)] = v.copy()
            a_des = follow_demand(np.append(x[1:], np.inf), np.append(v[1:], P.v_max), x, v, a, P)
            if 2.0 <= k * dt < 5.0:
                a_des[-1] = -P.d_max
            v_new, a = integrate_step(v, a, a_des, dt, P.tau, P.v_max)
            x, v = x + 0.5 * (v + v_new) * dt, v_new
        return out

    ref = _platoon(0.00625)
    errors = [max(np.max(np.abs(run[i] - ref[i])) for i in run) for run in map(start_of_step, (0.1, 0.05))]
    assert errors[0] > 0.1 and 1.8 < errors[0] / errors[1] < 2.6


def test_the_held_demand_is_eq_1_at_equilibrium_up_to_the_implicit_xi_factor():
    mid_lag = mid_lag_factor(0.1, P.tau)
    x_lead = 100.0 + P.D + P.h * 30.0 - 4.0  # 4 m short, equal speeds, no acceleration
    held = held_demand(x_lead, 30.0, 0.0, 100.0, 30.0, 0.0, 0.1, mid_lag, P)
    assert held == pytest.approx(acc_demand(x_lead, 30.0, 100.0, 30.0, 0.0, P) / (1 + P.xi * mid_lag))
    # with the lead braking, the midpoint sees a smaller gap and speed difference than the start
    braking = held_demand(x_lead, 30.0, -2.0, 100.0, 30.0, 0.0, 0.1, mid_lag, P)
    assert braking < held
    assert held_demand(np.inf, 38.0, 0.0, 0.0, 20.0, 0.0, 0.1, mid_lag, P) == np.inf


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
    v_new, a_new = integrate_step(np.array([38.0, 38.0]), np.zeros(2), np.array([-3.6e-14, -1e-3]), 0.1, 0.5, 38.0)
    assert v_new[0] == 38.0 and a_new[0] == 0.0
    assert v_new[1] < 38.0


def test_the_single_vehicle_step_is_bit_identical_to_the_vectorised_one():
    rng = np.random.default_rng(0)
    n = 2000
    v = np.concatenate([rng.uniform(0, 38, n - 3), [38.0, 38.0, 0.05]])
    a = rng.uniform(-3, 3, n)
    a_des = rng.uniform(-3, 3, n)
    a_des[-3] = -3.6e-13  # rounding noise at v_max snaps back
    for tau in (0.5, 0.0):
        vec_v, vec_a = integrate_step(v, a, a_des, 0.1, tau, 38.0)
        decay, gain = lag_factors(0.1, tau)
        for i in range(n):
            assert vehicle_step(float(v[i]), float(a[i]), float(a_des[i]), 0.1, decay, gain, 38.0) == (
                vec_v[i],
                vec_a[i],
            )


def test_the_lanes_sums_of_eqs_6_7_add_as_numpys_reduction_does():
    """acc_loop._sum: numpy's order, bit for bit, for every length (sequential below 8, pairwise above)."""
    import numpy as np

    from sumo_hov.control.acc_loop import _sum

    rng = np.random.default_rng(21)
    for _ in range(20000):
        n = int(rng.integers(1, 20))
        values = list((rng.uniform(0.0, 1.0, n) * 10.0 ** rng.integers(-9, 3, n)) ** 2)
        assert _sum(values) == float(np.sum(values))


def test_the_held_demand_with_folded_constants_is_bit_identical():
    """acc.held_demand_of (the ACC loop's form) gives held_demand's value, bit for bit."""
    from sumo_hov.model.acc import held_demand_of

    rng = np.random.default_rng(1)
    for dt, tau in ((0.1, 0.5), (0.05, 0.5), (0.2, 0.0)):
        mid_lag = mid_lag_factor(dt, tau)
        demand = held_demand_of(dt, mid_lag, P)
        for _ in range(3000):
            x = float(rng.uniform(0, 5000))
            row = (x + float(rng.uniform(0, 120)), float(rng.uniform(0, 38)), float(rng.uniform(-9, 3)), x,
                   float(rng.uniform(0, 38)), float(rng.uniform(-9, 3)))  # fmt: skip
            assert demand(*row) == held_demand(*row, dt, mid_lag, P)
        assert demand(np.inf, 38.0, 0.0, 0.0, 20.0, 0.0) == np.inf
