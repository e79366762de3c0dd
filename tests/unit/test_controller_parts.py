"""The controller's parts (sumo_hov.control: admission, policing, leaving, changes,
ramp_demand, results) against plain fakes of the session: no SUMO.

Each fake records the calls a part makes on it, so the tests check what is asked of SUMO
(take-overs, hand-backs, lane-change requests, reads of the line-up) as well as the values.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from sumo_hov.analysis.observe import LaneAccounting
from sumo_hov.control.admission import MERGED_MODES, Admission
from sumo_hov.control.changes import LineUpChanges
from sumo_hov.control.commands import KeepLane, SetSpeed, StopAt
from sumo_hov.control.leaving import AvPath, Leaving
from sumo_hov.control.lineup import LineUp
from sumo_hov.control.policing import ControlError, Policing
from sumo_hov.control.ramp_demand import RampDemand
from sumo_hov.control.records import Attempt, LaneStats, Phase, SiteStats, VehicleState
from sumo_hov.control.results import lane_metrics, lane_summary, site_metrics
from sumo_hov.model.kinematics import absorbed_speed_difference, stopping_point
from sumo_hov.model.params import ModelParams

P = ModelParams()
AV_TYPES = frozenset({"av", "ramp_av"})
SUMO_MODES = (95, 0b0110_0101_0101)  # what the fake reports of every vehicle before a take-over


class FakeSession:
    """The session calls of the parts, each recorded in ``calls``."""

    def __init__(self, types=None, routes=None, side=-1, decel_before=7.5):
        self.types, self.routes = dict(types or {}), dict(routes or {})
        self.side, self.decel_before = side, decel_before
        self.departures: tuple[str, ...] = ()
        self.arrivals: tuple[str, ...] = ()
        self.calls: list[tuple] = []

    def departed(self):
        return self.departures

    def arrived(self):
        return self.arrivals

    def vehicle_type(self, vid):
        self.calls.append(("vehicle_type", vid))
        return self.types[vid]

    def take_control(self, vid):
        self.calls.append(("take_control", vid))

    def modes(self, vid):
        self.calls.append(("modes", vid))
        return SUMO_MODES

    def hand_back(self, vid, *args):
        self.calls.append(("hand_back", vid, *args))

    def route_ahead(self, vid):
        return self.routes.get(vid, ())

    def exit_side(self, vid, decel):
        self.calls.append(("exit_side", vid, decel))
        return self.side, self.decel_before

    def request_lane_change(self, vid, side, duration):
        self.calls.append(("request_lane_change", vid, side, duration))

    def side_lane(self, vid, side):
        self.calls.append(("side_lane", vid, side))
        return 0.0, []

    def named(self, name: str) -> list[tuple]:
        return [call for call in self.calls if call[0] == name]


class FakeView:
    """The AV lane's line-up with each vehicle's s and speed."""

    def __init__(self, vehicles: list[tuple[str, float, float]]):
        self.ids = tuple(vid for vid, _, _ in vehicles)
        self.index = {vid: i for i, vid in enumerate(self.ids)}
        self._x = [x for _, x, _ in vehicles]
        self._v = [v for _, _, v in vehicles]

    def x(self, i):
        return self._x[i]

    def v(self, i):
        return self._v[i]


def managed_site(held: str | None = None, attempt: Attempt | None = None):
    """A site with a managed queue whose placed head (``held``) departs, and its current ``attempt``."""
    return SimpleNamespace(
        site=SimpleNamespace(name="r0", ramp_types=("ramp_av",)),
        queue=SimpleNamespace(managed=True),
        attempt=attempt,
        next_attempt=None,
        index=0,
        head_departed=lambda vid, t: [SetSpeed(vid, 0.0)] if vid == held else None,
    )


# an AV lane of two edges: a's lane leads on to b's, to the direct exit "hovexit", and b's to c
LINKS = {"a_1": [("b_1",), ("hovexit_0",)], "b_1": [("c_0",)]}


def av_path() -> AvPath:
    return AvPath(("a_1", "b_1"), (0.0, 500.0), lambda lane: 500.0, LINKS.__getitem__)


def parts(session: FakeSession, sites=None, handback_distance=300.0):
    """Admission with the parts it works with, as the controller wires them."""
    sites = sites if sites is not None else [managed_site()]
    lineup, ramp, applied = LineUp(), {}, []
    demand = RampDemand(session, sites, P, applied.extend)
    police = Policing(sites, AV_TYPES, demand.ramp_types, session.vehicle_type)
    leaving = Leaving(session, av_path(), P, 0.1, {}, handback_distance, 4.5)
    admission = Admission(session, sites, AV_TYPES, lineup, ramp, demand, police, leaving, applied.extend)
    return SimpleNamespace(admission=admission, lineup=lineup, ramp=ramp, leaving=leaving, applied=applied)


def line_up(p, ids: tuple[str, ...]) -> None:
    """One step's change of the line-up, as the controller makes it."""
    new = p.lineup.newcomers(ids)
    p.admission.admit(ids, new)
    p.lineup.realign(ids, new, p.ramp)


# --- admission ----------------------------------------------------------------------------
def test_an_av_that_departs_is_taken_over_when_it_is_seen_on_the_av_lane():
    session = FakeSession(types={"av.0": "av"})
    p = parts(session)
    session.departures = ("av.0",)
    assert p.admission.register(0.1) is True  # the line-up may have changed
    assert session.named("take_control") == []  # not yet on the AV lane
    line_up(p, ("av.0",))
    assert session.calls == [("vehicle_type", "av.0"), ("modes", "av.0"), ("take_control", "av.0")]
    assert p.admission.departed_by_type == {"av": 1} and p.admission.joined == 0


def test_a_step_without_departures_or_arrivals_cannot_change_the_line_up():
    p = parts(FakeSession())
    assert p.admission.register(0.1) is False


def test_an_av_that_joins_from_another_lane_is_taken_over_and_counted():
    session = FakeSession(types={"av.7": "av"})
    p = parts(session)
    p.admission.register(0.1)
    assert p.admission.may_join(("av.7",)) is True
    line_up(p, ("av.7",))
    assert session.calls == [("vehicle_type", "av.7"), ("modes", "av.7"), ("take_control", "av.7")]
    assert p.admission.joined == 1


def test_an_av_that_leaves_the_av_lane_alive_gets_its_modes_back():
    session = FakeSession(types={"av.0": "av"})
    p = parts(session)
    line_up(p, ("av.0",))
    line_up(p, ())
    assert session.named("hand_back") == [("hand_back", "av.0", *SUMO_MODES)]
    assert p.admission.handed_back == 1


def test_an_av_that_arrives_is_not_handed_back():
    session = FakeSession(types={"av.0": "av"})
    p = parts(session)
    line_up(p, ("av.0",))
    session.arrivals = ("av.0",)
    p.admission.register(9.0)
    line_up(p, ())
    assert session.named("hand_back") == [] and p.admission.handed_back == 0


def test_a_merged_ramp_vehicle_is_driven_on_and_given_sumos_default_modes_back():
    attempt = Attempt("r0.0", 0.0, phase=Phase.MERGING)
    session = FakeSession()
    p = parts(session, [managed_site(attempt=attempt)])
    p.ramp["r0.0"] = VehicleState(1.0, 20.0, 20.0)
    line_up(p, ("r0.0",))
    assert session.calls == []  # already the controller's: neither read nor taken over again
    assert p.lineup.state["r0.0"].a == 1.0  # its state carried over
    line_up(p, ())
    assert session.named("hand_back") == [("hand_back", "r0.0", *MERGED_MODES)]


def test_a_placed_ramp_head_is_held_at_x_g_from_the_step_it_departs():
    session = FakeSession(types={"r0.0": "ramp_av"})
    p = parts(session, [managed_site(held="r0.0")])
    session.departures = ("r0.0",)
    p.admission.register(0.2)
    assert session.named("take_control") == [("take_control", "r0.0")]
    assert p.applied == [SetSpeed("r0.0", 0.0)]


# --- policing -----------------------------------------------------------------------------
def test_a_vehicle_of_a_type_that_is_not_an_av_on_the_av_lane_stops_the_run():
    session = FakeSession(types={"car.3": "passenger"})
    p = parts(session)
    session.departures = ("car.3",)
    p.admission.register(0.1)
    with pytest.raises(ControlError, match=r"'car.3' of vType 'passenger' is on the AV lane.*\(av\).*\(ramp_av\)"):
        line_up(p, ("car.3",))


def test_a_ramp_vehicle_on_the_av_lane_without_a_merge_stops_the_run():
    session = FakeSession()
    p = parts(session, [managed_site(attempt=Attempt("r0.0", 0.0, phase=Phase.REGION))])
    p.ramp["r0.0"] = VehicleState()
    with pytest.raises(ControlError, match="ramp vehicle 'r0.0' reached the AV lane without a merge"):
        line_up(p, ("r0.0",))


def test_a_teleport_of_a_vehicle_of_the_controllers_stops_the_run_and_others_do_not():
    Policing.teleports(("car.1",), {"av.0": None}, {"r0.0": None}, set())
    with pytest.raises(ControlError, match="teleported vehicle 'q.2'.*--time-to-teleport -1"):
        Policing.teleports(("car.1", "q.2"), {"av.0": None}, {"r0.0": None}, {"q.2"})


# --- leaving ------------------------------------------------------------------------------
def test_an_av_is_handed_back_only_where_its_route_leaves_the_av_lane_by_a_lane_change():
    """AvPath.leave_point: a route that leaves by a connection of the AV lane itself (a direct
    exit, or the AV lane's end driving on) needs no lane change; one whose next edge is reached
    only from another lane of the edge must leave before the end of that edge (found in review)."""
    path = av_path()
    assert path.leave_point(("a", "hovexit")) is None  # a direct exit from the AV lane
    assert path.leave_point(("b", "c")) is None  # drives on from the AV lane's end
    assert path.leave_point(("a", "b")) is None  # stays on it to its end
    assert path.leave_point(("a", "offramp")) == 500.0  # must change lanes before the end of a


def test_eq1_absorbs_the_speed_difference_whose_stop_just_fits_the_equilibrium_spacing():
    dv = absorbed_speed_difference(P)
    closing = dv * dv / (2.0 * P.d_max) + P.tau * dv
    assert closing == pytest.approx(P.h * P.v_max + P.h * P.k / P.alpha * dv)
    assert dv == pytest.approx(12.33, abs=0.01)  # Table 1: tau = h k / alpha, so dv = sqrt(2 d_max h v_max)


def test_the_stopping_point_adds_the_lag_the_braking_distance_and_d():
    assert stopping_point(100.0, 20.0, P) == pytest.approx(100.0 + 20.0 * P.tau + 400.0 / (2 * P.d_max) + P.D)


# netconvert's off-ramp: u's AV-lane lane 0 splits at the junction into the AddedOffRampEdge's
# AV-lane lane 1 (on to d) and its deceleration lane 0 (to the exit); the AV lane's index changes
SPLIT = {"u_0": [("u-AddedOffRampEdge_0",), ("u-AddedOffRampEdge_1",)], "u-AddedOffRampEdge_1": [("d_0",)],
         "u-AddedOffRampEdge_0": [("exit_0",)], "d_0": []}  # fmt: skip


def test_a_route_to_an_exit_fed_by_a_lane_split_drives_off_without_a_lane_change():
    path = AvPath(("u_0", "u-AddedOffRampEdge_1", "d_0"), (0.0, 800.0, 900.0), lambda lane: 100.0,
                  SPLIT.__getitem__)  # fmt: skip
    assert path.leave_point(("u", "u-AddedOffRampEdge", "exit")) is None  # the split leads there
    assert path.leave_point(("u-AddedOffRampEdge", "exit")) == 900.0  # from the through lane: a change
    assert path.leave_point(("u", "u-AddedOffRampEdge", "d")) is None  # stays on the AV lane
    assert path.leave_point(("u", "u-AddedOffRampEdge", "elsewhere")) == 900.0


def test_a_leaving_av_starts_its_leave_handback_distance_before_its_leave_point():
    session = FakeSession(types={"av.0": "av"}, routes={"av.0": ("a", "offramp")})
    p = parts(session, handback_distance=300.0)
    line_up(p, ("av.0",))
    assert p.leaving.planned == {"av.0": 500.0}
    active: set[str] = set()
    p.leaving.start(FakeView([("av.0", 150.0, P.v_max)]), active, tick=True)
    assert session.named("exit_side") == [] and not p.leaving.floors  # 350 m before its end: not yet
    p.leaving.start(FakeView([("av.0", 200.0, P.v_max)]), active, tick=False)
    assert session.named("exit_side") == [("exit_side", "av.0", 4.5)] and active == {"av.0"}
    assert p.leaving.floors == {"av.0": P.v_max - 0.75 * absorbed_speed_difference(P)} and p.leaving.leavers == 1
    assert session.named("request_lane_change") == []  # asked only at decision ticks
    p.leaving.start(FakeView([("av.0", 210.0, P.v_max)]), active, tick=True)
    assert session.named("request_lane_change") == [("request_lane_change", "av.0", -1, 0.1)]


def test_an_av_handed_back_as_it_leaves_gets_its_decel_back_and_no_speed_gain_changes():
    session = FakeSession(types={"av.0": "av"}, routes={"av.0": ("a", "offramp")}, decel_before=7.5)
    p = parts(session)
    line_up(p, ("av.0",))
    p.leaving.start(FakeView([("av.0", 400.0, P.v_max)]), set(), tick=False)
    line_up(p, ())  # it changed off the AV lane
    speed_mode, lc_mode = SUMO_MODES
    assert session.named("hand_back") == [("hand_back", "av.0", speed_mode, lc_mode & ~0b11_0000, 7.5)]
    assert not p.leaving.floors and not p.leaving.side and not p.leaving.planned


def test_a_leaving_av_that_can_no_longer_stop_before_its_last_lane_ends_stops_the_run():
    session = FakeSession(types={"av.0": "av"}, routes={"av.0": ("a", "offramp")})
    p = parts(session)
    line_up(p, ("av.0",))
    p.leaving.start(FakeView([("av.0", 300.0, 10.0)]), set(), tick=False)
    p.leaving.check(FakeView([("av.0", 300.0, 10.0)]))  # stops by 342.5 m: room enough
    with pytest.raises(ControlError, match="'av.0' must leave the AV lane before s = 500 m"):
        p.leaving.check(FakeView([("av.0", 300.0, 30.0)]))  # needs 547.5 m


# --- line-up change detection -------------------------------------------------------------
class FakeLanes:
    """Two AV-lane lanes, their vehicles in SUMO's listing order; the entry lane is "av_1"."""

    def __init__(self, lanes: dict[str, list[str]], positions: dict[str, float] | None = None):
        self.lanes, self.positions, self.reads = lanes, positions or {}, []

    def lane_counts(self, lanes):
        return [len(self.lanes[lane]) for lane in lanes]

    def lane_ids(self, lane):
        return tuple(self.lanes[lane])

    def lane_vehicles(self, lanes):
        self.reads.append("ids")
        return sum((tuple(self.lanes[lane]) for lane in lanes), ()), self.lane_counts(lanes)

    def lane_vehicles_in_order(self, lanes):
        self.reads.append("in order")
        ordered = [tuple(sorted(self.lanes[lane], key=self.positions.__getitem__)) for lane in lanes]
        return sum(ordered, ()), self.lane_counts(lanes)


def watch(lanes: FakeLanes, always=False, merging=False, leaving=None, may_join=False) -> LineUpChanges:
    return LineUpChanges(lanes, ("av_0", "av_1"), ("av_1",), ("av_1",), always, lambda: merging, leaving or {},
                         lambda ids: may_join)  # fmt: skip


def settled(lanes: FakeLanes, **kwargs) -> tuple[LineUpChanges, tuple[str, ...]]:
    """A watch after its first read (which always reads), with no departures since."""
    changes = watch(lanes, **kwargs)
    known, _ = changes.read(())
    changes.may_change = False
    lanes.reads.clear()
    return changes, known


def test_the_line_up_is_not_read_again_when_nothing_can_have_changed():
    lanes = FakeLanes({"av_0": ["b", "a"], "av_1": ["c"]})
    changes, known = settled(lanes)
    assert changes.read(known) == (("b", "a", "c"), [2, 1]) and lanes.reads == []


def test_the_line_up_is_read_again_after_departures_or_arrivals():
    lanes = FakeLanes({"av_0": ["b", "a"], "av_1": ["c"]})
    changes, known = settled(lanes)
    changes.may_change = True
    changes.read(known)
    assert lanes.reads == ["ids"]


def test_the_line_up_is_read_again_when_a_lane_count_changes():
    lanes = FakeLanes({"av_0": ["b", "a"], "av_1": ["c"]})
    changes, known = settled(lanes)
    lanes.lanes["av_0"] = ["a"]  # b drove off
    assert changes.read(known) == (("a", "c"), [1, 1]) and lanes.reads == ["ids"]


def test_the_line_up_is_read_again_when_a_vehicle_drives_on_as_another_drives_off():
    lanes = FakeLanes({"av_0": ["b", "a"], "av_1": ["c"]})
    changes, known = settled(lanes)
    lanes.lanes["av_1"] = ["d"]  # the same count on the entry (and exit) lane, another vehicle
    assert changes.read(known)[0] == ("b", "a", "d") and lanes.reads == ["ids"]
    lanes.reads.clear()
    changes.read(("b", "a", "d"))
    assert lanes.reads == []  # seen: nothing new


@pytest.mark.parametrize("busy", [{"merging": True}, {"leaving": {"a": 30.0}}, {"always": True}])
def test_the_line_up_is_read_at_every_step_while_a_merge_or_a_leave_is_under_way(busy):
    lanes = FakeLanes({"av_0": ["b", "a"], "av_1": ["c"]}, {"b": 10.0, "a": 50.0, "c": 5.0})
    changes, known = settled(lanes, **busy)
    changes.read(known)
    assert lanes.reads == ["ids"]


def test_a_line_up_with_a_vehicle_that_joined_by_lane_change_is_read_by_position():
    lanes = FakeLanes({"av_0": ["b", "j", "a"], "av_1": ["c"]}, {"b": 10.0, "a": 50.0, "j": 80.0, "c": 5.0})
    changes = watch(lanes, may_join=True)
    assert changes.read(("b", "a", "c")) == (("b", "a", "j", "c"), [3, 1])
    assert lanes.reads == ["ids", "in order"]


# --- ramp demand ------------------------------------------------------------------------
class FakeDemandSession:
    def __init__(self):
        self.pending_now: tuple[str, ...] = ()
        self.started: tuple[str, ...] = ()
        self.lanes: dict[str, str] = {}
        self.where: dict[str, tuple[float, float]] = {}
        self.route_reads: list[str] = []

    def route(self, vid):
        self.route_reads.append(vid)
        return ("in", "ramp", "main") if vid.startswith("r.") else ("in", "main")

    def vehicle_type(self, vid):
        return "car"

    def lane_of(self, vid):
        return self.lanes[vid]

    def stops_started(self):
        return self.started

    def pending(self):
        return self.pending_now

    def position_speed(self, vid):
        return self.where[vid]


class FakeDemandQueue:
    managed = False

    def __init__(self):
        self.waiting: list[str] = []
        self.at_stop: set[str] | None = None

    def watch_stops(self, at_stop):
        self.at_stop = at_stop

    def last_waiting(self):
        return self.waiting[-1] if self.waiting else None

    def waiting_ids(self):
        return list(self.waiting)

    def register(self, vid, t):
        self.waiting.append(vid)
        return [KeepLane(vid), StopAt(vid, "ramp_1", 30.0)]


def demand_site(index: int = 1):
    queue = FakeDemandQueue()
    return SimpleNamespace(
        site=SimpleNamespace(hold_lane="ramp_1", ramp_types=("car",)),
        queue=queue,
        stats=SiteStats(),
        index=index,
        first_ramp_lane="ramp_0",
        register_ramp_vehicle=queue.register,
        forget=lambda vid: queue.waiting.remove(vid) if vid in queue.waiting else None,
    )


def ramp_demand() -> tuple[RampDemand, FakeDemandSession, SimpleNamespace, list]:
    session, site, applied = FakeDemandSession(), demand_site(), []
    return RampDemand(session, [managed_site(), site], P, applied.extend), session, site, applied


def test_a_ramp_vehicle_of_the_users_demand_goes_to_the_site_whose_hold_point_is_on_its_route():
    demand, _, site, applied = ramp_demand()
    assert demand.sites == [site] and demand.ramp_types == {"car"}
    assert demand.register("r.0", "car", 1.0) is True
    assert applied == [KeepLane("r.0"), StopAt("r.0", "ramp_1", 30.0)] and site.queue.waiting == ["r.0"]
    assert demand.register("m.0", "car", 1.0) is False  # its route has no hold point


def test_only_stops_on_a_hold_lane_count_as_standing_at_the_hold_point():
    demand, session, site, _ = ramp_demand()
    session.started, session.lanes = ("r.0", "bus.1"), {"r.0": "ramp_1", "bus.1": "main_0"}
    demand.watch_stops()
    assert demand.at_stop == {"r.0"} and site.queue.at_stop is demand.at_stop
    demand.forget("r.0")
    assert demand.at_stop == set()


def test_vehicles_sumo_could_not_insert_are_counted_for_the_site_on_their_route():
    demand, session, site, _ = ramp_demand()
    session.pending_now = ("r.1", "r.2", "m.1")
    demand.sample()
    assert (site.stats.pending, site.stats.pending_max) == (2, 2) and site.stats.spill_samples == 1
    session.pending_now = ("r.2",)
    demand.sample()
    assert (site.stats.pending, site.stats.pending_max) == (1, 2) and site.stats.spill_samples == 2
    assert session.route_reads == ["r.1", "r.2", "m.1"]  # each vehicle's site found once


def test_a_queue_reaching_back_to_the_ramps_start_counts_as_spilled_back():
    demand, session, site, _ = ramp_demand()
    site.queue.waiting = ["r.0", "r.1"]
    session.lanes["r.1"] = "ramp_0"
    session.where["r.1"] = (2.0 * P.D - 0.1, 0.5)  # within two vehicles of the ramp's start, standing
    demand.sample()
    session.where["r.1"] = (2.0 * P.D + 0.1, 0.5)
    demand.sample()
    session.lanes["r.1"] = "ramp_1"
    demand.sample()
    assert site.stats.spill_samples == 1 and site.stats.pending == 0


# --- results ----------------------------------------------------------------------------
def test_the_lane_summary_is_eqs_6_and_7_normalised_by_the_merges_and_t_max():
    summary = lane_summary(40.0, 90.0, 2, 5.0)
    assert list(summary) == ["a_tot", "d_tot"] and summary == {"a_tot": 2.0, "d_tot": 3.0}
    assert all(math.isnan(value) for value in lane_summary(40.0, 90.0, 0, 5.0).values())


def test_the_lane_metrics_start_with_the_summary_then_the_safety_figures():
    stats = LaneStats(acc_sq=40.0, dec_sq=90.0, min_gap=12.5, max_decel=1.5, speed_violations=1, negative_gaps=0)
    metrics = lane_metrics(stats, 2, 5.0)
    assert list(metrics) == ["a_tot", "d_tot", "t_max_s", "merges", "min_gap_m", "max_decel_mps2", "negative_gaps",
                             "speed_violations", "emergency_steps", "emergency_max_decel_mps2"]  # fmt: skip
    assert metrics["a_tot"] == 2.0 and metrics["t_max_s"] == 5.0 and metrics["min_gap_m"] == 12.5


def test_a_sites_metrics_end_with_the_summary_of_the_accelerations_it_caused():
    stats = SiteStats(merges=4, releases=5, waits=[1.0, 3.0], queue_samples=10, queue_sum=20.0, queue_max=3)
    logic = SimpleNamespace(site=SimpleNamespace(name="r0"), stats=stats, index=0, queue=SimpleNamespace(managed=True))
    metrics = site_metrics([logic], {0: [16.0, 64.0]}, 4.0)["r0"]
    assert list(metrics)[-2:] == ["a_tot", "d_tot"] and (metrics["a_tot"], metrics["d_tot"]) == (1.0, 2.0)
    assert metrics["merge_rate_per_s"] == 1.0 and metrics["mean_wait_s"] == 2.0 and metrics["mean_queue_length"] == 2.0
    assert math.isnan(metrics["not_inserted"])  # a managed queue: SUMO inserts nothing of it
    assert site_metrics([logic], {}, 4.0)["r0"]["a_tot"] == 0.0  # it caused no accelerations: 0, not NaN


def test_the_observe_only_accounting_reports_the_same_summary():
    acc = LaneAccounting(0.1, 5.0, 2.0, frozenset())
    acc.seen.acc_sq, acc.seen.dec_sq, acc.seen.merges = 40.0, 90.0, 2
    metrics = acc.metrics(5.0)
    assert list(metrics)[:4] == ["a_tot", "d_tot", "merges", "merge_rate_per_s"]
    assert (metrics["a_tot"], metrics["d_tot"], metrics["merge_rate_per_s"]) == (2.0, 3.0, 0.4)
