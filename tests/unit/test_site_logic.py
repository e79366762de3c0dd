"""The site state machine (sumo_hov.control.site_logic) against a fake lane view: no SUMO.

Each test builds an AV-lane line-up and a ramp vehicle by hand and checks what one
decision tick decides and which commands it returns: release timing, the gate, each
region rule, Appendix A's trigger and release, a failed merge, the refill.
"""

from __future__ import annotations

import dataclasses
from bisect import bisect_left
from dataclasses import replace

import pytest

from sumo_hov.control.commands import AddVehicle, ChangeLane, Remove, SetSpeed
from sumo_hov.control.geometry import MergeSite
from sumo_hov.control.records import Phase, Role, StepTiming
from sumo_hov.control.site_logic import SiteLogic
from sumo_hov.model.gate import min_merge_spacing
from sumo_hov.model.params import ModelParams
from sumo_hov.model.release import hold_time

P = ModelParams()
S0 = 1000.0  # s of the merge region's start
X_G = -150.0
L = 500.0
SITE = MergeSite(
    name="ramp",
    av_lanes={"av_0": 0.0},
    s0=S0,
    ramp_lanes={"ramp_0": -200.0, "accel_0": 0.0},
    accel_lanes={"accel_0": 1},
    merge_length=L,
    hold_x=X_G,
    hold_lane="ramp_0",
    ramp_route="ramp",
    ramp_types=("ramp_av",),
)
HOLD_POS = X_G + 200.0  # lane position of x_g on ramp_0


class FakeView:
    """The AV lane as :class:`sumo_hov.control.lane_view.LaneView` presents it: vehicles in increasing s."""

    def __init__(self, vehicles: list[tuple[str, float, float]]):
        self.ids = tuple(vid for vid, _, _ in vehicles)
        self.index = {vid: i for i, vid in enumerate(self.ids)}
        self._x = [x + S0 for _, x, _ in vehicles]  # given in the site's x
        self._v = [v for _, _, v in vehicles]
        self.active_ids = None  # treat all as active: every pair is evaluated

    def x(self, i):
        return self._x[i]

    def v(self, i):
        return self._v[i]

    def first_at_or_after(self, x, s0):
        return bisect_left(range(len(self.ids)), x, key=lambda i: self._x[i] - s0)


class FakeReader:
    """Where the ramp vehicles are: vid -> (lane, lane position, speed)."""

    def __init__(self):
        self.where: dict[str, tuple[str, float, float]] = {}

    def vehicle_state(self, vid):
        return self.where[vid]

    def stopped_at(self, vid, lane):
        return False


def make_logic(refill="gate", p=P) -> tuple[SiteLogic, FakeReader, list[dict]]:
    reader, events = FakeReader(), []
    logic = SiteLogic(SITE, p, StepTiming.of(0.1, 0.1, p.tau), reader, {}, events, refill=refill)
    return logic, reader, events


def waiting_head(logic: SiteLogic, reader: FakeReader, t: float = 0.1) -> str:
    """Place the first head (a managed queue adds it) and let it appear at x_g at rest."""
    out = logic.decide(t, FakeView([]), {})
    assert out == [AddVehicle("ramp.0", "ramp", "ramp_av", 0, SITE.hold_pos, 0.0)]
    assert logic.attempt.phase is Phase.PLACED
    assert logic.head_departed("ramp.0", t + 0.1) == [SetSpeed("ramp.0", 0.0)]
    assert logic.attempt.phase is Phase.WAITING
    reader.where["ramp.0"] = ("ramp_0", HOLD_POS, 0.0)
    logic.read_m()
    return "ramp.0"


def releasing_pair(shift: float = 0.0) -> FakeView:
    """A wide gap whose a reaches x = 0 before m could and whose b after, by Eq. (11)."""
    v, t_m = P.v_max, hold_time(X_G, P)
    v_m0 = P.a_max * t_m
    x_a = -v * (t_m - P.D / v - (P.h + P.t_v) * v_m0 / v + P.t_v) + 5.0 + shift  # just inside Eq. (11a)
    x_b = x_a - 3 * min_merge_spacing(P)
    return FakeView([("b", x_b, v), ("a", x_a, v)])


def test_the_first_head_is_placed_then_held_at_rest_from_the_step_it_appears():
    logic, reader, _ = make_logic()
    waiting_head(logic, reader)
    assert logic._ramp["ramp.0"].v_set == 0.0 and logic._ramp["ramp.0"].a == 0.0
    assert logic.command() is None  # already commanded to rest when it appeared


def test_a_waiting_head_is_released_by_the_pair_that_satisfies_eqs_8_to_11():
    logic, reader, events = make_logic()
    waiting_head(logic, reader)
    out = logic.decide(1.0, releasing_pair(), {})
    assert out == [] and logic.attempt.phase is Phase.APPROACH and logic.attempt.release_at == 1.0
    assert events[-1]["event"] == "release" and (events[-1]["a"], events[-1]["b"]) == ("a", "b")
    assert logic.stats.waits == [pytest.approx(0.8)]


def test_a_gap_that_would_arrive_too_early_does_not_release_yet():
    logic, reader, events = make_logic()
    waiting_head(logic, reader)
    logic.decide(1.0, releasing_pair(shift=-20.0), {})  # a 20 m further upstream: Eq. (11a) fails
    assert logic.attempt.phase is Phase.WAITING and not [e for e in events if e["event"] == "release"]


def test_a_platoon_gap_never_releases():
    logic, reader, _ = make_logic()
    waiting_head(logic, reader)
    view = releasing_pair()
    view._x[0] = view._x[1] - (P.h * P.v_max + P.D)  # b at platoon spacing behind a: Eq. (9) fails
    logic.decide(1.0, view, {})
    assert logic.attempt.phase is Phase.WAITING


def released_in_region(x_m: float, v_m: float, view: FakeView, p=P, refill="gate"):
    logic, reader, events = make_logic(refill, p)
    waiting_head(logic, reader)
    logic.attempt.phase = Phase.REGION  # as after release and entry
    logic._ramp["ramp.0"].a = 0.0
    reader.where["ramp.0"] = ("accel_0", x_m, v_m)
    logic.read_m()
    overrides: dict[str, float] = {}
    out = logic.decide(20.0, view, overrides)
    return logic, out, overrides, events


def test_the_gate_opens_in_a_verified_gap_with_both_conditions_of_eq_4():
    view = FakeView([("b", -60.0, 38.0), ("a", 120.0, 38.0)])
    logic, out, overrides, events = released_in_region(10.0, 29.4, view)
    assert out[0] == ChangeLane("ramp.0", 1, 0.1) and logic.attempt.phase is Phase.MERGING
    assert isinstance(out[1], AddVehicle) and logic.next_attempt.vid == "ramp.1"  # refill at the gate
    merge = events[-1]
    assert merge["event"] == "merge" and merge["rule"] == "merge" and merge["s_a"] >= 0 and merge["s_b"] >= 0
    assert merge["spacing"] == pytest.approx(180.0) and overrides == {}


def test_with_the_old_refill_rule_no_head_is_placed_at_the_gate():
    view = FakeView([("b", -60.0, 38.0), ("a", 120.0, 38.0)])
    logic, out, _, _ = released_in_region(10.0, 29.4, view, refill="merged")
    assert out == [ChangeLane("ramp.0", 1, 0.1)] and logic.next_attempt is None


def test_the_gate_stays_closed_when_b_is_too_close_and_b_is_made_to_brake_by_eq_13():
    view = FakeView([("b", -10.0, 38.0), ("a", 150.0, 38.0)])  # S_b < 0 in a verified gap
    logic, out, overrides, _ = released_in_region(10.0, 29.4, view)
    assert out == [] and logic.attempt.phase is Phase.REGION
    assert overrides == {"b": -P.d_max} and logic.attempt.m_demand > 0  # m follows a by Eq. (5)


def test_past_the_midpoint_m_brakes_by_eq_15_when_too_close_to_a():
    view = FakeView([("b", 100.0, 38.0), ("a", 270.0, 30.0)])  # S_a < 0
    logic, out, overrides, _ = released_in_region(260.0, 30.0, view)
    assert out == [] and logic.attempt.m_demand == -0.5 * P.d_max and overrides == {}


def test_past_the_midpoint_b_brakes_by_eq_16_when_too_close_to_m():
    view = FakeView([("b", 250.0, 38.0), ("a", 500.0, 38.0)])  # S_b < 0, S_a > 0
    logic, out, overrides, _ = released_in_region(260.0, 30.0, view)
    assert out == [] and logic.attempt.m_demand == 0.0 and overrides == {"b": -P.d_max}


def test_alongside_a_platoon_m_keeps_behind_a_by_eq_14b():
    step = P.h * P.v_max + P.D
    view = FakeView([("b", 10.0 - step, 38.0), ("a", 10.0, 38.0)])  # an unverified gap
    logic, out, _, _ = released_in_region(5.0, 29.4, view)
    assert out == [] and logic.attempt.m_demand == -P.d_max  # far too close to a: brake


def test_a_vehicle_about_to_pass_the_end_unmerged_is_removed_as_a_failed_merge_and_replaced():
    view = FakeView([("b", 480.0, 38.0), ("a", 505.0, 38.0)])
    logic, out, _, events = released_in_region(L - 2.0, 29.4, view)
    assert out[0] == Remove("ramp.0") and isinstance(out[1], AddVehicle)
    assert logic.stats.failed_merges == 1 and events[-1]["event"] == "failed"
    assert logic.attempt.vid == "ramp.1" and logic.attempt.phase is Phase.PLACED


def test_a_merge_seen_on_the_av_lane_completes_and_the_placed_head_takes_over():
    view = FakeView([("b", -60.0, 38.0), ("a", 120.0, 38.0)])
    logic, _, _, _ = released_in_region(10.0, 29.4, view)
    logic.head_departed("ramp.1", 20.1)
    reader = logic._reader
    reader.where["ramp.1"] = ("ramp_0", HOLD_POS, 0.0)
    step = P.h * P.v_max + P.D  # b leads a platoon reaching back past the AV lane's start:
    platoon = [(f"p{k}", -56.2 - k * step, 38.0) for k in range(25, 0, -1)]  # no gap to release into
    after = FakeView([*platoon, ("b", -56.2, 38.0), ("ramp.0", 12.9, 29.5), ("a", 123.8, 38.0)])
    logic.decide(20.1, after, {})
    assert logic.stats.merges == 1 and logic.attempt.vid == "ramp.1" and logic.attempt.phase is Phase.WAITING
    assert [ep.b for ep in logic.episodes] == ["b"]  # Appendix A watches b behind the merged m


def test_appendix_a_brakes_b_once_its_demand_towards_m_turns_negative_and_stops_when_it_recovers():
    logic, _, events = make_logic()
    logic.appendix_a.arm("m", "b", 8.6)
    close = FakeView([("b", -30.0, 38.0), ("m", 10.0, 29.4)])  # gap 32.5 m, h v_b = 38 m: trigger
    logic.appendix_a.update(5.0, close)
    assert list(logic.braking()) == ["b"] and events[-1]["event"] == "appendix_a_start"
    recovered = FakeView([("b", -20.0, 29.5), ("m", 30.0, 29.4)])  # b no faster than m + a bit, far
    logic.appendix_a.update(9.0, recovered)
    assert list(logic.braking()) == [] and events[-1]["event"] == "appendix_a_end" and not logic.episodes


def test_appendix_a_episode_ends_when_b_is_no_longer_behind_m():
    logic, _, events = make_logic()
    logic.appendix_a.arm("m", "b", 8.6)
    logic.appendix_a.update(5.0, FakeView([("b", -30.0, 38.0), ("m", 10.0, 29.4)]))
    logic.appendix_a.update(5.1, FakeView([("b", -30.0, 38.0), ("x", -5.0, 38.0), ("m", 10.0, 29.4)]))
    assert events[-1]["reason"] == "pair broken" and not logic.episodes


@pytest.mark.parametrize(("mode", "watched"), [("demand", True), ("a1", True), ("off", False)])
def test_appendix_a_readings_decide_which_merges_are_watched(mode, watched):
    p = ModelParams(appendix_a=mode)
    logic, _, _ = make_logic(p=p)
    logic.appendix_a.arm("m", "b", 8.6)
    assert bool(logic.episodes) is watched


def test_the_approach_command_follows_eq_12_exactly_from_rest():
    from sumo_hov.model.approach import approach_flow
    from sumo_hov.model.release import expected_entry_speed

    logic, reader, _ = make_logic()
    waiting_head(logic, reader)
    logic.decide(1.0, releasing_pair(), {})
    cmd = logic.command()
    v, a = approach_flow(0.0, 0.0, 0.1, expected_entry_speed(X_G, P), P)
    assert cmd == SetSpeed("ramp.0", v)
    assert (logic._ramp["ramp.0"].a, logic._ramp["ramp.0"].v_set) == (a, v)


def test_on_an_empty_av_lane_the_head_is_released_at_once():
    """Decision 21: with nothing on the AV lane, the virtual b at its upstream end (1000 m
    before x = 0, at v_max) arrives after m with Eq. (11b)'s margin: m goes at once."""
    logic, reader, events = make_logic()
    waiting_head(logic, reader)
    logic.decide(0.2, FakeView([]), {})
    assert logic.attempt.phase is Phase.APPROACH
    assert events[-1]["event"] == "release" and events[-1]["a"] is None and events[-1]["b"] is None


def test_behind_the_last_av_the_open_space_counts_as_a_gap():
    """One AV just upstream of x = 0 and nothing behind it: the pair (virtual b, AV) releases."""
    logic, reader, events = make_logic()
    waiting_head(logic, reader)
    logic.decide(0.2, FakeView([("lone", -60.0, 38.0)]), {})
    assert logic.attempt.phase is Phase.APPROACH
    assert events[-1]["a"] == "lone" and events[-1]["b"] is None


def test_a_site_that_sees_too_little_of_the_av_lane_upstream_does_not_release_onto_it():
    """With the AV lane starting 300 m before x = 0 an AV could appear there and reach the
    merge region before m: the virtual b blocks the release (attach warns about such sites)."""
    near = MergeSite(**{**SITE.__dict__, "s0": 300.0, "av_lanes": dict(SITE.av_lanes),
                        "ramp_lanes": dict(SITE.ramp_lanes), "accel_lanes": dict(SITE.accel_lanes)})  # fmt: skip
    reader, events = FakeReader(), []
    logic = SiteLogic(near, P, StepTiming.of(0.1, 0.1, P.tau), reader, {}, events)
    waiting_head(logic, reader)
    logic.decide(0.2, FakeView([]), {})
    assert logic.attempt.phase is Phase.WAITING


def test_with_late_merges_m_can_always_stop_at_l_even_on_a_ramp_without_limits():
    """Decision 25: the stop just past L binds whatever the ramp's own limits (review finding:
    ramp_limits_bind does not look past L, so a straight ramp's m drove on)."""
    import math

    from sumo_hov.control.site_logic import _speed_limits

    assert _speed_limits(SITE, P, late=False) == (None, None)  # the paper's ramp: no limits
    limits, _ = _speed_limits(SITE, P, late=True)
    assert limits.envelope(SITE.merge_length - 20.0, P.v_max) == pytest.approx(math.sqrt(2 * P.d_max * 20.0))
    assert limits.envelope(SITE.merge_length, P.v_max) == 0.0


# --- roles (what sumo-gui colours) --------------------------------------------------------
def test_a_head_placed_or_waiting_at_x_g_is_queued():
    logic, reader, _ = make_logic()
    logic.decide(0.1, FakeView([]), {})
    assert logic.attempt.phase is Phase.PLACED and logic.roles() == {"ramp.0": Role.QUEUED}
    logic.head_departed("ramp.0", 0.2)
    assert logic.roles() == {"ramp.0": Role.QUEUED}


def test_a_released_m_has_the_releasing_pair_as_its_a_and_b():
    logic, reader, _ = make_logic()
    waiting_head(logic, reader)
    logic.decide(1.0, releasing_pair(), {})
    assert logic.roles() == {"ramp.0": Role.M, "a": Role.A, "b": Role.B}


def test_in_the_region_a_and_b_are_ms_neighbours_and_the_next_head_at_the_gate_is_queued():
    view = FakeView([("c", -200.0, 38.0), ("b", -60.0, 38.0), ("a", 120.0, 38.0), ("d", 300.0, 38.0)])
    logic, _, _, _ = released_in_region(10.0, 29.4, view)
    assert logic.attempt.phase is Phase.MERGING and logic.next_attempt.vid == "ramp.1"
    assert logic.roles() == {"ramp.1": Role.QUEUED, "ramp.0": Role.M, "a": Role.A, "b": Role.B}


def test_on_an_empty_av_lane_m_has_no_a_or_b():
    logic, reader, _ = make_logic()
    waiting_head(logic, reader)
    logic.decide(1.0, FakeView([]), {})
    assert logic.attempt.phase is Phase.APPROACH and logic.roles() == {"ramp.0": Role.M}


def test_the_ramp_vehicles_of_a_users_demand_on_their_way_to_x_g_are_queued():
    reader = FakeReader()
    logic = SiteLogic(replace(SITE, queue="demand"), P, StepTiming.of(0.1, 0.1, P.tau), reader, {}, [])
    logic.register_ramp_vehicle("r1", 0.0)
    logic.register_ramp_vehicle("r2", 1.0)
    assert logic.roles() == {"r1": Role.QUEUED, "r2": Role.QUEUED}


def test_decision_21_off_an_empty_av_lane_releases_nobody():
    """The ablation: without the open lane's virtual a and b, Eqs. (8)-(11) need a real pair."""
    logic, reader, _ = make_logic(p=dataclasses.replace(P, open_lane_release=False))
    waiting_head(logic, reader)
    logic.decide(0.2, FakeView([]), {})
    assert logic.attempt.phase is not Phase.APPROACH


def test_decision_14_ablated_the_region_rules_keep_to_the_pair_that_released_m():
    """m drifted past its releasing pair's a: with the default its neighbours are the rules' a and
    b; with region_pair = released, the releasing pair while both are on the AV lane."""
    view = FakeView([("b", -60.0, 38.0), ("a", 5.0, 38.0), ("c", 200.0, 38.0)])
    for pair, expected in (("current", ("c", "a")), ("released", ("a", "b"))):
        p = dataclasses.replace(P, region_pair=pair)
        logic, reader, events = make_logic(p=p)
        waiting_head(logic, reader)
        logic.attempt.phase, logic.attempt.released = Phase.REGION, ("a", "b")
        logic._ramp["ramp.0"].a = 0.0
        reader.where["ramp.0"] = ("accel_0", 10.0, 29.4)
        logic.read_m()
        logic.decide(20.0, view, {})
        assert (logic.attempt.a, logic.attempt.b) == expected
