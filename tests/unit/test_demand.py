"""Platoon demand, Eqs. (17)-(19), without SUMO."""

import numpy as np
import pytest

from sumo_hov.model.params import ModelParams
from sumo_hov.scenario.config import Demand
from sumo_hov.scenario.demand import (
    av_vtype,
    expected_flow,
    insertion,
    mean_n_gap,
    mean_separation_factor,
    n_gap,
    platoon_schedule,
    poisson_arrivals,
    ramp_arrivals,
    separation_factor,
    streams,
    sumo_seed,
)

P = ModelParams()


def test_eq_19_gives_2239_vehicles_per_hour_for_the_fig_3_setting():
    assert expected_flow(Demand(l_plat=5.0, n_plat=6), P) * 3600 == pytest.approx(2239, abs=0.5)


def test_eq_19a_and_19b_are_the_means_of_eqs_17_and_18():
    grid = (np.arange(1_000_000) + 0.5) / 1_000_000  # Rnd uniform on (0, 1)
    for n_plat in (2, 3, 6, 9):
        assert n_gap(grid, n_plat).mean() == pytest.approx(mean_n_gap(n_plat), rel=1e-5)
    for l_plat in (1.0, 5.0, 10.0):
        assert separation_factor(grid, l_plat).mean() == pytest.approx(mean_separation_factor(l_plat), rel=1e-5)


@pytest.mark.parametrize("n_plat", [2, 6])
def test_platoon_sizes_follow_eq_17(n_plat):
    """P(N_gap = 2) = 2 / N_plat and P(N_gap = n) = 1 / N_plat for n = 3..N_plat."""
    sched = platoon_schedule(200_000.0, Demand(n_plat=n_plat), P, streams(3)["mainline"])
    sizes = np.bincount(sched.platoon)[:-1]  # the last platoon may be cut by the horizon
    gaps = sizes - 1
    n = gaps.size
    expected = {2: 2 / n_plat, **{g: 1 / n_plat for g in range(3, n_plat + 1)}}
    assert set(np.unique(gaps)) == set(expected)
    for g, prob in expected.items():
        freq = np.mean(gaps == g)
        assert freq == pytest.approx(prob, abs=4 * np.sqrt(prob * (1 - prob) / n))


def test_vehicles_in_a_platoon_are_h_v_max_plus_d_apart():
    sched = platoon_schedule(500.0, Demand(), P, streams(1)["mainline"])
    same = np.diff(sched.platoon) == 0
    spacing = np.diff(sched.times) * P.v_max
    assert spacing[same] == pytest.approx(P.h * P.v_max + P.D)
    # between platoons: max{1, Rnd L_plat} (h v_max + D) measured from the last vehicle
    factors = spacing[~same] / (P.h * P.v_max + P.D)
    assert factors.min() >= 1.0 - 1e-9 and factors.max() <= 5.0


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_schedule_flow_is_within_two_percent_of_eq_19_over_20000_s(seed):
    sched = platoon_schedule(20_000.0, Demand(), P, streams(seed)["mainline"])
    assert sched.times.size / 20_000.0 == pytest.approx(expected_flow(Demand(), P), rel=0.02)


def test_same_seed_gives_the_same_demand_and_different_seeds_differ():
    a = platoon_schedule(1000.0, Demand(), P, streams(5)["mainline"]).times
    b = platoon_schedule(1000.0, Demand(), P, streams(5)["mainline"]).times
    c = platoon_schedule(1000.0, Demand(), P, streams(6)["mainline"]).times
    assert np.array_equal(a, b)
    assert a.size != c.size or not np.array_equal(a, c)
    assert sumo_seed(5) == sumo_seed(5) != sumo_seed(6)


@pytest.mark.parametrize("step", [0.1, 0.05, 0.025, 0.3])
def test_insertion_puts_each_vehicle_where_its_schedule_says_at_every_step_time(step):
    """SUMO first shows a vehicle one step after its depart time, unmoved, at departPos."""
    times = np.array([0.0, 0.01, 1.1973684, 2.3947368, 7.123])
    depart, pos = insertion(times, step, 5.0, 38.0)
    seen = depart + step
    assert np.allclose(np.round(depart / step), depart / step) and np.all(depart >= 0.0)
    assert np.all(seen >= times - 1e-12) and np.all(seen - times < step + 1e-12)
    # position at a common step time t: pos + v (t - seen) = 5 + v (t - t_s)
    t = 30.0
    assert np.allclose(pos + 38.0 * (t - seen), 5.0 + 38.0 * (t - times))


def test_ramp_arrivals_are_poisson_at_the_requested_rate():
    arrivals = ramp_arrivals(360_000.0, 300.0, np.random.default_rng(0))
    assert arrivals.size / 100.0 == pytest.approx(300.0, rel=0.03)
    assert ramp_arrivals(100.0, 0.0, np.random.default_rng(0)).size == 0


def test_poisson_gaps_never_fall_below_the_minimum_and_keep_the_mean():
    times = poisson_arrivals(360_000.0, 8.0, np.random.default_rng(1), min_gap_s=2.5)
    gaps = np.diff(times)
    assert times[0] >= 0.0 and times[-1] < 360_000.0
    assert gaps.min() >= 2.5 - 1e-9
    assert gaps.mean() == pytest.approx(8.0, rel=0.02)


def test_ramp_arrivals_are_the_plain_poisson_stream_of_the_same_draws():
    direct = poisson_arrivals(900.0, 1.0 / (400.0 / 3600.0), np.random.default_rng(4))
    assert np.array_equal(ramp_arrivals(900.0, 400.0, np.random.default_rng(4)), direct)


def test_a_corridor_vtype_leaves_sumos_driver_defaults_and_a_scenario_vtype_pins_them():
    pinned = av_vtype("cav", P, color="1,2,3")
    plain = av_vtype("cav", P, driver_attrs=False, color="1,2,3")
    for attr in ("emergencyDecel=", "speedDev=", f'tau="{P.h:g}"'):
        assert attr in pinned and attr not in plain
    assert plain.startswith('    <vType id="cav" vClass=') and plain.endswith('speedFactor="1" color="1,2,3"/>')
