"""The emergency layer (decision 26): the least deceleration that keeps D, through the lag of Eq. (2)."""

import math

import pytest

from sumo_hov.control.acc_loop import AccLoop
from sumo_hov.control.records import StepTiming
from sumo_hov.model.kinematics import emergency_decel, emergency_need
from sumo_hov.model.params import ModelParams

P = ModelParams()


def used_up(u: float, a: float, decel: float, tau: float, dt: float = 1e-3) -> float:
    """The spacing a follower closing at ``u`` on a leader holding its speed uses up, braking under a
    held demand -decel from the acceleration state ``a`` through the lag tau (fine Euler steps)."""
    used = 0.0
    while u > 0.0:
        a += (-decel - a) * (dt / tau if tau > 0 else 1.0)
        u += a * dt
        used += max(u, 0.0) * dt
    return used


@pytest.mark.parametrize("u, a, room", [(10.0, 0.0, 30.0), (15.0, 1.0, 25.0), (5.0, -3.0, 6.0), (20.0, 3.0, 80.0)])
def test_the_emergency_deceleration_keeps_the_room_and_a_third_less_does_not(u, a, room):
    """A bound, so sufficient and close to the least: the lag's part is taken at its largest."""
    need = emergency_decel(room, u, a, P.tau)
    assert math.isfinite(need)
    assert used_up(u, a, need, P.tau) <= room * 1.002
    assert used_up(u, a, 2.0 / 3.0 * need, P.tau) > room


def test_no_deceleration_keeps_a_room_that_is_gone_or_too_small_for_the_lag():
    assert emergency_decel(0.0, 5.0, 0.0, P.tau) == math.inf
    assert emergency_decel(1.0, 20.0, 3.0, P.tau) == math.inf  # the lag alone uses up more


def test_without_a_lag_it_is_the_kinematic_deceleration():
    assert emergency_decel(25.0, 10.0, 0.0, 0.0) == pytest.approx(2.0)


def test_a_leader_braking_to_a_stop_adds_its_stopping_distance():
    plain = emergency_need(20.0, 30.0, 30.0, 0.0, 0.0, P.tau)
    assert plain == 0.0  # equal speeds, leader holding: nothing to do
    braking = emergency_need(20.0, 30.0, 30.0, -6.0, 0.0, P.tau)
    assert braking == pytest.approx(emergency_decel(20.0 + 30.0**2 / 12.0, 30.0, 0.0, P.tau))


def make_loop(counted: list) -> AccLoop:
    return AccLoop(P, StepTiming.of(0.1, 0.1, P.tau), lambda vid, v: None, True, None, lambda vid: 9.0)


def test_the_layer_leaves_a_demand_that_d_max_makes_safe_alone():
    loop = make_loop([])
    assert loop._emergency("av.1", 60.0, 38.0, 28.0, 0.0, 0.0, -1.0) == -1.0  # u = 10 m/s, 52.5 m of room
    assert loop.stats.emergency_steps == 0


def test_the_layer_brakes_harder_than_d_max_where_d_max_cannot_keep_d_and_counts_it():
    loop = make_loop([])
    demand = loop._emergency("av.1", 30.0, 38.0, 20.0, 0.0, 0.0, -2.0)  # u = 18 m/s, 22.5 m of room
    assert demand == pytest.approx(-min(emergency_decel(22.5, 18.0, 0.0, P.tau), 9.0))
    assert demand < -P.d_max and loop.stats.emergency_steps == 1 and loop.stats.emergency_max == -demand


def test_a_leader_in_appendix_a_braking_is_not_taken_to_stop():
    """Braking at up to d'_max is the paper's own rule (Appendix A): its followers keep Eq. (1)."""
    loop = make_loop([])
    a_des = -1.0
    assert loop._emergency("av.1", 45.0, 38.0, 37.0, -P.brake_factor * P.d_max, 0.0, a_des) == a_des
    assert loop._emergency("av.1", 45.0, 38.0, 37.0, -6.0, 0.0, a_des) < -P.d_max


def test_a_vehicle_braking_harder_than_the_quadratic_allows_gets_no_false_relief():
    """The quadratic's smaller root holds only at or above -a: an AV already braking at 8.5 m/s^2
    that needs more is not told 1.67 m/s^2 (review finding)."""
    need = emergency_decel(2.0, 6.0, -8.5, P.tau)
    assert need == math.inf or need >= 8.5
    assert used_up(6.0, -8.5, min(need, 9.0), P.tau) < used_up(6.0, -8.5, 1.67, P.tau)


def test_a_closing_speed_of_rounding_size_is_no_emergency():
    from sumo_hov.control.acc_loop import CREEP

    assert 0.0 < CREEP <= 0.1
