"""Eqs. (4), (8)-(16) and the Appendix A rules, without SUMO."""

import dataclasses
import math

import numpy as np
import pytest
from helpers import approach_reference, crossing

from sumo_hov.model.appendix_a import appendix_a_release, appendix_a_trigger
from sumo_hov.model.approach import approach_demand
from sumo_hov.model.gate import gap_verified, gate_open, min_merge_spacing, s_a, s_b
from sumo_hov.model.params import ModelParams
from sumo_hov.model.region import eq14_demand, region_decision
from sumo_hov.model.release import (
    a_side_open,
    b_side_open,
    expected_entry_speed,
    hold_time,
    open_lane_releases,
    pair_releases,
    release_lookahead,
    release_pair,
)

P = ModelParams()  # Table 1, T_v = 2.5 s, v_max = 38 m/s
L = 500.0
X_G = -150.0


def test_gate_values_follow_eq_4():
    # x_a - x_m = 60, v_a = 38, v_m = 28: 60 - 7.5 - 28 + 2.5 * 10
    assert s_a(60.0, 38.0, 0.0, 28.0, P) == pytest.approx(49.5)
    # x_m - x_b = 60, v_b = 38: 60 - 7.5 - 38 + 2.5 * (-10)
    assert s_b(0.0, 28.0, -60.0, 38.0, P) == pytest.approx(-10.5)


def test_a_slow_merger_needs_more_room_behind_than_ahead():
    """T_v moves the merge point forward: S_b loses what S_a gains (Fig. 1b)."""
    p0 = ModelParams(t_v=0.0)
    assert s_a(60.0, 38.0, 0.0, 28.0, P) > s_a(60.0, 38.0, 0.0, 28.0, p0)
    assert s_b(0.0, 28.0, -60.0, 38.0, P) < s_b(0.0, 28.0, -60.0, 38.0, p0)


def test_hold_time_and_expected_entry_speed_for_table_1():
    assert hold_time(X_G, P) == pytest.approx(10.0)
    assert expected_entry_speed(X_G, P) == pytest.approx(30.0)


def test_minimum_mergeable_spacing_is_twice_headway_plus_d():
    assert min_merge_spacing(P) == pytest.approx(2 * (38.0 + 7.5))
    assert gap_verified(91.0, 0.0, P)
    assert not gap_verified(90.9, 0.0, P)


def _pair(x_b, spacing, v=38.0):
    return np.array([x_b, x_b + spacing]), np.array([v, v])


def _release_window(p):
    """Range of x_b for which a pair with spacing 150 m allows release (Eqs. 10-11)."""
    t_m = hold_time(X_G, p)
    v_m0 = p.a_max * t_m
    v, spacing = 38.0, 150.0
    # 11a: t_m > -x_a/v + D/v + (h + T_v) v_m0 / v - T_v  ->  x_a > ...
    xa_min = -v * (t_m - p.D / v - (p.h + p.t_v) * v_m0 / v + p.t_v)
    # 11b: t_m < -x_b/v - D/v - h - T_v + T_v v_m0 / v  ->  x_b < ...
    xb_max = -v * (t_m + p.D / v + p.h + p.t_v - p.t_v * v_m0 / v)
    return xa_min - spacing, xb_max


def test_ramp_vehicle_is_released_when_a_large_gap_arrives_on_time():
    lo, hi = _release_window(P)
    assert lo < hi
    x, v = _pair(0.5 * (lo + hi), 150.0)
    assert release_pair(x, v, X_G, P) == 0


def test_ramp_vehicle_is_not_released_when_gap_arrives_too_early():
    lo, hi = _release_window(P)
    x, v = _pair(hi + 1.0, 150.0)  # b already too close to the merge region
    assert release_pair(x, v, X_G, P) is None


def test_ramp_vehicle_is_not_released_when_gap_is_still_too_far():
    lo, hi = _release_window(P)
    x, v = _pair(lo - 1.0, 150.0)  # a has not come close enough (11a fails)
    assert release_pair(x, v, X_G, P) is None


def test_gap_smaller_than_eq_9_is_never_used():
    lo, hi = _release_window(P)
    spacing = 2 * (P.h * 38.0 + P.D) - 0.1
    x, v = _pair(0.5 * (lo + hi), spacing)
    assert release_pair(x, v, X_G, P) is None


def test_pair_whose_trailing_vehicle_passed_x_zero_is_ignored():
    x, v = _pair(1.0, 400.0)
    assert release_pair(x, v, X_G, P) is None


def test_release_picks_the_qualifying_pair_nearest_the_merge_region():
    lo, hi = _release_window(P)
    xb = 0.5 * (lo + hi)
    # three vehicles: the pair (0, 1) is a platoon gap, the pair (1, 2) qualifies
    x = np.array([xb - 45.5, xb, xb + 150.0])
    assert release_pair(x, np.full(3, 38.0), X_G, P) == 1


def test_minimal_gap_admits_a_release_window_at_any_t_v():
    """T_v cancels from the width of the window of Eq. (11): T_b - T_a must exceed 2D/v + h v_m0/v + h."""
    spacing = min_merge_spacing(P)
    for t_v in (0.0, 2.5, 4.0):
        p = ModelParams(t_v=t_v)
        hits = [release_pair(*_pair(xb, spacing), X_G, p) is not None for xb in np.arange(-1000.0, 0.0, 0.5)]
        assert any(hits)
    assert not any(release_pair(*_pair(xb, spacing - 9.0), X_G, P) is not None for xb in np.arange(-1000.0, 0.0, 0.5))


def _release_pairs_by_definition(x, v, p):
    """Every pair (b = i, a = i + 1) with x_b < 0 that satisfies Eqs. (9)-(11), all at once."""
    t_m = hold_time(X_G, p)
    v_m0 = p.a_max * t_m
    x_b, v_b, x_a, v_a = x[:-1], v[:-1], x[1:], v[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_a, t_b = -x_a / v_a, -x_b / v_b
        ok = (x_b < 0) & (x_a >= x_b + 2.0 * (p.h * v_b + p.D)) & (v_a > 0) & (v_b > 0)
        ok &= (t_a < t_m) & (t_m < t_b)
        ok &= t_m > t_a + p.D / v_a + (p.h + p.t_v) * v_m0 / v_a - p.t_v
        ok &= t_m < t_b - p.D / v_b - p.h - p.t_v + p.t_v * v_m0 / v_b
    return np.flatnonzero(ok)


def test_release_pair_agrees_with_the_rule_applied_to_every_pair_at_once():
    """The scan from the merge region upstream (stopping at the first hit) finds the same
    pair as Eqs. (8)-(11) evaluated for all pairs, on random line-ups with stopped vehicles."""
    rng = np.random.default_rng(3)
    found = 0
    for _ in range(2000):
        n = int(rng.integers(0, 12))
        x = np.sort(rng.uniform(-1200.0, 300.0, n))
        v = rng.choice([0.0, 20.0, 38.0], n, p=[0.1, 0.2, 0.7])
        p = ModelParams(t_v=float(rng.choice([0.0, 2.5])))
        hits = _release_pairs_by_definition(x, v, p)
        expected = int(hits[-1]) if hits.size else None
        assert release_pair(list(x), list(v), X_G, p) == expected
        found += expected is not None
    assert found > 50


def test_release_lookahead_is_a_distance_the_line_up_can_advance_without_a_release():
    """While a line-up cruising at v_max advances by less than the lookahead, no pair
    qualifies; a line-up that releases now has none; and the others have one worth having."""
    rng = np.random.default_rng(4)
    aheads = []
    for _ in range(300):
        n = int(rng.integers(2, 10))
        x = np.sort(rng.uniform(-1500.0, 200.0, n))
        p = ModelParams(t_v=float(rng.choice([0.0, 2.5, 4.0])))
        ahead = release_lookahead(list(x), 38.0, X_G, p)
        v = [38.0] * n
        if release_pair(list(x), v, X_G, p) is not None:
            assert ahead == 0.0
            continue
        for shift in np.arange(0.0, min(ahead, 2000.0), 0.25):
            assert release_pair(list(x + shift), v, X_G, p) is None, (list(x), shift, ahead)
        aheads.append(ahead)
    assert len(aheads) > 100 and min(aheads) > 0.0 and np.median(aheads) > 20.0


def _open_lane_pairs_by_definition(x, v, edge, p):
    """Decision 21 by definition: the line-up with a virtual b at ``edge`` (v_max) behind it
    and, if no vehicle has reached x = 0, a virtual a at +inf ahead; every qualifying pair
    at once, as indices into the real line-up (-1: virtual b; len(x) - 1 with a virtual a)."""
    xv = np.concatenate([[edge], x, [np.inf]])
    vv = np.concatenate([[p.v_max], v, [p.v_max]])
    real = _release_pairs_by_definition(x, v, p) if len(x) > 1 else np.array([], dtype=int)
    hits = set(int(i) for i in real)
    if not (len(x) and x[-1] >= 0.0):  # the last vehicle's virtual a
        i = len(x) - 1
        if i >= 0 and _release_pairs_by_definition(xv[i + 1 : i + 3], vv[i + 1 : i + 3], p).size:
            hits.add(i)
    if _release_pairs_by_definition(xv[:2], vv[:2], p).size:
        hits.add(-1)
    return real, hits


def test_the_open_lane_adds_virtual_vehicles_at_the_edges_and_keeps_the_papers_pairs_first():
    """On random line-ups (empty ones included), with the virtual vehicles of decision 21:
    whenever the paper's pairs release, the same pair is chosen; otherwise the virtual
    a-pair, then the virtual b-pair, exactly when they satisfy Eqs. (8)-(11)."""
    rng = np.random.default_rng(5)
    opened = 0
    for _ in range(3000):
        n = int(rng.integers(0, 8))
        x = np.sort(rng.uniform(-1200.0, 300.0, n))
        v = rng.choice([0.0, 20.0, 38.0], n, p=[0.1, 0.2, 0.7])
        edge = float(rng.uniform(-2000.0, -200.0))
        edge = min(edge, float(x[0]) - 1.0) if n else edge
        p = ModelParams(t_v=float(rng.choice([0.0, 2.5])))
        real, hits = _open_lane_pairs_by_definition(x, v, edge, p)
        got = release_pair(list(x), list(v), X_G, p, edge=edge)
        if real.size:
            assert got == int(real[-1]) == release_pair(list(x), list(v), X_G, p)
        elif n - 1 in hits and n > 0:
            assert got == n - 1
        elif -1 in hits:
            assert got == -1
            opened += 1
        else:
            assert got is None
    assert opened > 200


def test_an_empty_lane_releases_when_the_controller_sees_far_enough_upstream():
    """The virtual b at the AV lane's upstream end reaches x = 0 at -edge / v_max: it must be
    after m (Eq. 10) with Eq. (11b)'s margin: -edge > v_max (T_m + h + T_v) + D - T_v v_m0."""
    for t_v in (0.0, 2.5):
        p = ModelParams(t_v=t_v)
        t_m = hold_time(X_G, p)
        bound = p.v_max * (t_m + p.h + t_v) + p.D - t_v * p.a_max * t_m
        assert open_lane_releases(-bound - 0.01, X_G, p)
        assert not open_lane_releases(-bound + 0.01, X_G, p)
        assert release_pair([], [], X_G, p, edge=-bound - 0.01) == -1
        assert release_pair([], [], X_G, p) is None  # the paper's rule: no pair, no release


def test_release_lookahead_with_the_open_lane_never_skips_a_release():
    """As above, with the virtual b standing still at the AV lane's start while the line-up
    advances: its gap opens (Eq. 9) as the first vehicle drives away."""
    rng = np.random.default_rng(6)
    finite = 0
    for _ in range(300):
        n = int(rng.integers(1, 6))
        x = np.sort(rng.uniform(-1500.0, 200.0, n))
        edge = float(x[0] - rng.uniform(0.0, 1200.0))
        p = ModelParams(t_v=float(rng.choice([0.0, 2.5])))
        v = [38.0] * n
        ahead = release_lookahead(list(x), 38.0, X_G, p, edge=edge)
        if release_pair(list(x), v, X_G, p, edge=edge) is not None:
            assert ahead == 0.0
            continue
        for shift in np.arange(0.0, min(ahead, 2000.0), 0.25):
            assert release_pair(list(x + shift), v, X_G, p, edge=edge) is None, (list(x), edge, shift, ahead)
        finite += math.isfinite(ahead)
    assert finite > 25


def test_approach_acceleration_follows_eq_12():
    assert approach_demand(0.0, 30.0, P) == P.a_max
    assert approach_demand(29.0, 30.0, P) == pytest.approx(1.0)
    assert approach_demand(31.0, 30.0, P) == pytest.approx(-1.0)


def _region(x_a, x_b, x_m, v_m=28.0, v_a=38.0, v_b=38.0, a_m=0.0, p=P):
    return region_decision(x_a, v_a, x_b, v_b, x_m, v_m, a_m, L, p)


def test_the_gate_opens_only_in_a_verified_gap_with_both_s_non_negative_and_room_to_a():
    room = P.D + P.merge_min_gap  # x_a - x_m at exactly the minimum gap
    assert gate_open(0.0, 0.0, True, 100.0 + room, 100.0, P)
    assert not gate_open(0.0, 0.0, False, 100.0 + room, 100.0, P)
    assert not gate_open(-1e-9, 0.0, True, 100.0 + room, 100.0, P)
    assert not gate_open(0.0, -1e-9, True, 100.0 + room, 100.0, P)
    assert not gate_open(0.0, 0.0, True, 100.0 + room - 1e-6, 100.0, P)


def test_eq_11a_wants_a_at_x0_its_margin_before_m_and_eq_11b_b_its_margin_after():
    t_m, v_m0, v = hold_time(X_G, P), expected_entry_speed(X_G, P), P.v_max
    a_last = t_m - P.D / v - (P.h + P.t_v) * v_m0 / v + P.t_v  # the latest t_a Eq. (11a) admits
    b_first = t_m + P.D / v + P.h + P.t_v - P.t_v * v_m0 / v  # the earliest t_b Eq. (11b) admits
    assert a_side_open(a_last - 1e-6, v, t_m, v_m0, P) and not a_side_open(a_last + 1e-6, v, t_m, v_m0, P)
    assert b_side_open(b_first + 1e-6, v, t_m, v_m0, P) and not b_side_open(b_first - 1e-6, v, t_m, v_m0, P)
    assert not a_side_open(t_m, 1e-3, t_m, v_m0, P)  # Eq. (10): a never after m
    assert not b_side_open(t_m, 1e3, t_m, v_m0, P)  # Eq. (10): b never before m


def test_merge_happens_when_both_gate_conditions_hold_in_a_verified_gap():
    d = _region(x_a=150.0, x_b=0.0, x_m=90.0)
    assert d.verified and d.s_a >= 0 and d.s_b >= 0
    assert d.merge and d.rule == "merge"


def test_no_merge_inside_a_platoon_even_if_both_conditions_hold():
    # spacing 90 m < 91 m: not a gap between platoons, although S_a, S_b >= 0
    d = _region(x_a=90.0, x_b=0.0, x_m=40.0, v_m=28.0, v_a=38.0, v_b=28.0)
    assert not d.verified and d.s_a >= 0 and d.s_b >= 0
    assert not d.merge
    assert _region(x_a=91.0, x_b=0.0, x_m=40.0, v_m=28.0, v_a=38.0, v_b=28.0).merge


def test_merge_needs_ten_metres_between_a_and_m():
    # S_a >= 0 through the speed term alone, but x_a - x_m - D < 10 m
    d = _region(x_a=200.0, x_b=0.0, x_m=200.0 - P.D - 5.0, v_m=28.0)
    assert d.s_a >= 0 and d.s_b >= 0
    assert not d.merge


def test_verified_gap_with_s_b_negative_makes_b_brake_at_d_max_eq_13():
    d = _region(x_a=200.0, x_b=0.0, x_m=50.0)
    assert d.verified and d.s_b < 0 <= d.s_a
    assert d.rule == "eq5+eq13" and d.b_demand == -P.d_max and not d.merge


def test_verified_gap_with_s_a_negative_lets_m_follow_a_eq_5():
    d = _region(x_a=140.0, x_b=0.0, x_m=130.0, v_m=30.0)
    assert d.verified and d.s_a < 0
    assert d.rule == "eq5" and d.b_demand is None
    assert d.m_demand == -P.d_max  # Eq. (5) is clipped at -d_max


def test_past_midpoint_s_a_negative_makes_m_brake_at_half_d_max_eq_15():
    d = _region(x_a=L / 2 + 20.0, x_b=L / 2 - 200.0, x_m=L / 2 + 1.0, v_m=38.0)
    assert d.s_a < 0
    assert d.rule == "eq15" and d.m_demand == -P.d_max / 2


def test_past_midpoint_s_b_negative_holds_m_and_brakes_b_eq_16():
    d = _region(x_a=L / 2 + 200.0, x_b=L / 2 - 20.0, x_m=L / 2 + 1.0)
    assert d.s_b < 0 <= d.s_a
    assert d.rule == "eq16" and d.m_demand == 0.0 and d.b_demand == -P.d_max


def test_before_midpoint_the_same_situation_uses_eq_13_not_eq_16():
    d = _region(x_a=L / 2 + 200.0 - 10.0, x_b=L / 2 - 20.0 - 10.0, x_m=L / 2 - 9.0)
    assert d.rule == "eq5+eq13"


def test_unverified_gap_uses_eq_14b_or_eq_14c_by_the_signs():
    near_a = _region(x_a=60.0, x_b=0.0, x_m=50.0)
    assert not near_a.verified and near_a.s_a < 0
    assert near_a.rule == "eq14b"
    near_b = _region(x_a=85.0, x_b=0.0, x_m=30.0, v_m=38.0)
    assert not near_b.verified and near_b.s_b < 0 <= near_b.s_a
    assert near_b.rule == "eq14c"


def test_eq_14_is_bounded_and_includes_d_only_when_asked():
    # x_a - x_m = 38 m, equal speeds: with D the demand is alpha/h (38 - 7.5 - 30) = 1
    with_d = eq14_demand(68.0, 30.0, 0.0, 38.0, 30.0, 30.0, 0.0, False, P)
    without_d = eq14_demand(68.0, 30.0, 0.0, 38.0, 30.0, 30.0, 0.0, False, ModelParams(eq14_with_d=False))
    assert with_d == pytest.approx(1.0)
    assert without_d == P.a_max  # alpha/h (38 - 30) = 16, limited by Eq. (14a)
    # Eq. (14c): m 20 m ahead of b at equal speeds; with D: -(2 (20 - 7.5 - 38)) = 51 -> a_max
    assert eq14_demand(np.inf, 38.0, 0.0, 38.0, 20.0, 38.0, 0.0, True, P) == P.a_max
    assert eq14_demand(np.inf, 38.0, 0.0, 38.0, 46.0, 38.0, 0.0, True, P) == pytest.approx(-1.0)
    assert -P.d_max <= eq14_demand(-1e3, 0.0, 0.0, 38.0, 30.0, 30.0, 0.0, False, P) <= P.a_max


def test_missing_neighbours_count_as_infinitely_far():
    d = _region(x_a=math.inf, x_b=-math.inf, x_m=10.0)
    assert d.merge


def test_appendix_a_triggers_when_bs_linear_demand_turns_negative():
    # b at v_max exactly at equilibrium distance behind a slower merged m
    x_b = -(P.D + P.h * 38.0)
    assert appendix_a_trigger(0.0, 28.0, x_b, 38.0, P)
    assert not appendix_a_trigger(0.0, 38.0, x_b - 1.0, 38.0, P)


def test_appendix_a_braking_stops_once_speed_difference_is_below_d_prime_times_t():
    d_prime, big_t = 1.5 * P.d_max, 2.0
    far = -200.0
    assert not appendix_a_release(0.0, 28.0, far, 28.0 + d_prime * big_t + 0.1, P)
    assert appendix_a_release(0.0, 28.0, far, 28.0 + d_prime * big_t - 0.1, P)
    # close behind: demand below -d'_max keeps braking even with a small speed difference
    assert not appendix_a_release(0.0, 28.0, -(P.D + P.h * 30.0) + 3.0, 30.0, P)
    # b already slower than m: nothing left to brake for
    assert appendix_a_release(0.0, 28.0, -10.0, 27.0, P)


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.02])
def test_the_approach_reaches_x0_when_and_as_fast_as_the_exact_solution_says(dt):
    """Eq. (12) is integrated exactly per step, so the step length only enters through the
    ballistic position update: arrival time and speed at x = 0 within 1e-3 s and 1e-3 m/s."""
    from sumo_hov.model.approach import approach_step

    t_ref, v_ref = approach_reference(P, X_G)
    assert 10.4 < t_ref < 10.6 and 29.3 < v_ref < 29.5  # Table 1: slower than v_m0 = 30 m/s
    v_m0 = expected_entry_speed(X_G, P)
    x, v, a, t = X_G, 0.0, 0.0, 0.0
    while True:
        v_new, a = approach_step(v, a, dt, v_m0, P)
        x_new = x + 0.5 * (v + v_new) * dt
        if x_new >= 0.0:
            t_cross, v_cross = crossing(t, x, v, v_new, dt)
            break
        x, v, t = x_new, v_new, t + dt
    assert t_cross == pytest.approx(t_ref, abs=1e-3)
    assert v_cross == pytest.approx(v_ref, abs=1e-3)


@pytest.mark.parametrize("params", [ModelParams(), ModelParams(tau=0.0), ModelParams(k=3.0, tau=0.05),
                                    ModelParams(tau=0.1, k=2.5)])  # fmt: skip
def test_the_approach_flow_does_not_depend_on_how_time_is_cut_into_steps(params):
    """Under- and overdamped approaches, and tau = 0: 10 s in one piece or in 997 steps."""
    from sumo_hov.model.approach import approach_flow

    v_m0 = expected_entry_speed(X_G, params)
    whole = approach_flow(0.0, 0.0, 10.0, v_m0, params)
    v, a = 0.0, 0.0
    for _ in range(997):
        v, a = approach_flow(v, a, 10.0 / 997, v_m0, params)
    assert v == pytest.approx(whole[0], abs=1e-9)
    assert a == pytest.approx(whole[1], abs=1e-9)


def test_past_the_midpoint_with_both_gates_negative_the_priority_switch_picks_eq15_or_eq16():
    # m alongside a platoon past L/2 at its speed: too close to a and to b (an unverified gap)
    x_b, x_m, x_a = 240.0, 260.0, 280.0
    default = region_decision(x_a, 38.0, x_b, 38.0, x_m, 38.0, 0.0, 500.0, P)
    assert default.s_a < 0 and default.s_b < 0
    assert default.rule == "eq15" and default.m_demand == -0.5 * P.d_max and default.b_demand is None
    other = region_decision(
        x_a, 38.0, x_b, 38.0, x_m, 38.0, 0.0, 500.0, dataclasses.replace(P, midpoint_priority="eq16")
    )
    assert other.rule == "eq16" and other.m_demand == 0.0 and other.b_demand == -P.d_max


def test_the_midpoint_priority_matters_only_where_both_gates_are_negative():
    eq16 = dataclasses.replace(P, midpoint_priority="eq16")
    compared = 0
    for x_a, x_b, v_m in ((400.0, 200.0, 28.0), (300.0, 250.0, 28.0), (262.0, 100.0, 38.0), (330.0, 140.0, 30.0)):
        a = region_decision(x_a, 38.0, x_b, 38.0, 260.0, v_m, 0.0, 500.0, P)
        b = region_decision(x_a, 38.0, x_b, 38.0, 260.0, v_m, 0.0, 500.0, eq16)
        if not (a.s_a < 0 and a.s_b < 0):
            assert a == b
            compared += 1
    assert compared == 4


def test_a_set_entry_speed_target_replaces_a_max_t_m_in_eqs_11_and_12():
    p28 = dataclasses.replace(P, v_m0=28.0)
    assert expected_entry_speed(X_G, p28) == 28.0
    assert expected_entry_speed(X_G, P) == pytest.approx(30.0)
    # Eq. (11a) with v_m0 = 28 admits an a that is 2 (h + T_v)/v_a s closer ahead than with 30
    t_m, v = hold_time(X_G, P), P.v_max
    x_b = -v * 12.1
    lead = -v * (t_m - P.D / v - (P.h + P.t_v) * 29.0 / v + P.t_v)  # between the two thresholds of Eq. 11a
    assert not pair_releases(x_b, v, lead + 0.5, v, t_m, P)
    assert pair_releases(x_b, v, lead + 0.5, v, t_m, p28)


def test_appendix_a_watches_every_merge_or_only_those_eq_a1_calls_hard_or_none():
    from sumo_hov.model.appendix_a import appendix_a_watched

    a1, off = dataclasses.replace(P, appendix_a="a1"), dataclasses.replace(P, appendix_a="off")
    assert appendix_a_watched(1.0, P) and appendix_a_watched(10.0, P)
    # Eq. (A1): the largest deceleration is dv / T with T = 2 s: beyond d_max = 2 for dv > 4 m/s
    assert not appendix_a_watched(3.9, a1) and appendix_a_watched(4.1, a1)
    assert not appendix_a_watched(10.0, off)


def _limited_run(limits, p=P, dt=0.1, x=X_G):
    """The limited approach from rest at x_g with SUMO's ballistic positions: (x, v) per step."""
    from sumo_hov.model.ramp_limits import limited_approach_step

    v, a, out = 0.0, 0.0, []
    v_m0 = expected_entry_speed(X_G, p)
    while x < 0.0:
        v_new, a = limited_approach_step(v, a, x, dt, v_m0, p, limits)
        x, v = x + 0.5 * (v + v_new) * dt, v_new
        out.append((x, v))
    return out


def test_the_envelope_is_the_current_limit_and_a_braking_curve_to_each_limit_ahead():
    from sumo_hov.model.ramp_limits import SpeedLimits

    lim = SpeedLimits(((-200.0, -30.0, 45.0), (-30.0, -25.0, 15.0), (-25.0, 500.0, 45.0)), 2.0)
    assert lim.envelope(-27.0, 38.0) == 15.0
    assert lim.envelope(-130.0, 38.0) == pytest.approx(math.sqrt(15.0**2 + 2 * 2.0 * 100.0))
    assert lim.envelope(-400.0, 38.0) == 38.0 and lim.envelope(0.0, 38.0) == 38.0
    assert lim.lowest(-200.0, 0.0) == 15.0 and lim.lowest(-24.0, 500.0) == 45.0


@pytest.mark.parametrize("dt", [0.1, 0.05])
def test_the_limited_approach_never_exceeds_a_lanes_limit_and_brakes_within_d_max(dt):
    """A 15 m/s junction lane 30 m before x = 0: at no step end is m above the limit of the
    lane its front is on, it never brakes harder than d_max, and it reaches x = 0."""
    from sumo_hov.model.ramp_limits import SpeedLimits

    pieces = ((-200.0, -30.0, 45.0), (-30.0, -25.0, 15.0), (-25.0, 500.0, 45.0))
    lim = SpeedLimits(pieces, P.d_max)
    run = _limited_run(lim, dt=dt)
    limit_at = {x: min(limit for x0, x1, limit in pieces if x0 <= x < x1) for x, _ in run if x < 500.0}
    assert all(v <= limit_at[x] + 1e-9 for x, v in run if x in limit_at)
    speeds = [0.0] + [v for _, v in run]
    # the envelope is met at the step ends: the braking between them is d_max to within 1%
    assert max(a - b for a, b in zip(speeds, speeds[1:], strict=False)) <= 1.01 * P.d_max * dt
    assert run[-1][0] >= 0.0


def test_the_release_rule_predicts_the_limited_profile_and_is_the_papers_without_binding_limits():
    from sumo_hov.model.ramp_limits import SpeedLimits, limited_arrival, predict_arrival, ramp_limits_bind
    from sumo_hov.model.release import Arrival

    free = SpeedLimits(((-200.0, 0.0, 45.0), (0.0, 500.0, 45.0)), P.d_max)
    assert not ramp_limits_bind(X_G, L, P, free)
    assert limited_arrival(X_G, P, free) == Arrival.paper(X_G, P)
    slow = SpeedLimits(((-200.0, -30.0, 45.0), (-30.0, -25.0, 15.0), (-25.0, 500.0, 45.0)), P.d_max)
    assert ramp_limits_bind(X_G, L, P, slow)
    t_free, v_free = predict_arrival(X_G, P, None)
    t_slow, v_slow = predict_arrival(X_G, P, slow)
    assert t_slow > t_free + 0.5 and v_slow < v_free - 5.0
    arr = limited_arrival(X_G, P, slow)
    assert arr.t_m == pytest.approx(hold_time(X_G, P) + t_slow - t_free)
    assert arr.v_m0 == pytest.approx(expected_entry_speed(X_G, P) - (v_free - v_slow))
    # the step length of the prediction does not matter
    assert predict_arrival(X_G, P, slow, dt=0.005)[0] == pytest.approx(t_slow, abs=0.02)


def test_decision_1_the_printed_gap_read_as_a_spacing_verifies_narrower_gaps():
    p = ModelParams()
    spacing = 2 * p.h * p.v_max + p.D + 3.0  # between 2 h v_max + D (83.5 m) and 2 (h v_max + D) (91 m)
    assert not gap_verified(spacing, 0.0, p)
    assert gap_verified(spacing, 0.0, dataclasses.replace(p, gap_reading="spacing"))


def test_decision_2_the_minimum_gap_without_d_lets_m_merge_closer_to_a():
    p = ModelParams()
    x_a = p.merge_min_gap + 3.0  # x_a - x_m = 13 m: a gap of 5.5 m with D
    assert not gate_open(1.0, 1.0, True, x_a, 0.0, p)
    assert gate_open(1.0, 1.0, True, x_a, 0.0, dataclasses.replace(p, min_gap_with_d=False))
