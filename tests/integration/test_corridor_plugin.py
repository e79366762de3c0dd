"""The plugin on purpose-built corridors (sumo_hov.scenario.corridors): what a corridor study meets in
its first week — an empty or sparse AV lane, a saturated ramp, a slow junction lane on the
ramp, AVs that leave the AV lane for an exit and join it from a direct-access ramp or a
general lane, teleports, and vTypes missing from the lists (issue #12)."""

import contextlib

import pytest

from sumo_hov.model.ramp_limits import predict_arrival
from sumo_hov.plugin import ControlError, SiteError, SiteWarning, attach
from sumo_hov.scenario import corridors
from sumo_hov.scenario.corridors import CorridorSpec

pytestmark = pytest.mark.sumo


@pytest.fixture
def sim(tmp_path):
    """Build a corridor with its demand, start libsumo on it; closed after the test."""
    import libsumo

    def start(spec, duration, extra_args=(), **demand):
        corridors.build(tmp_path, spec)
        corridors.write_routes(tmp_path, spec, duration, **demand)
        args = corridors.sumo_args(tmp_path, duration)
        for name, value in zip(extra_args[::2], extra_args[1::2], strict=True):  # override an option
            if name in args:
                del args[args.index(name) : args.index(name) + 2]
            args += [name, value]
        libsumo.start(["sumo", *args])
        return libsumo

    yield start
    with contextlib.suppress(Exception):  # already closed
        libsumo.close()


def _attach(api, spec, **kw):
    return attach(api, corridors.lane_ids(spec)["av_lanes"], corridors.site_specs(spec), av_types=("cav",), **kw)


def _run(api, ctrl, duration, each_step=None):
    """Step to ``duration``; SUMO's collisions and emergency brakings summed."""
    collisions = 0
    while api.simulation.getTime() < duration - 1e-9:
        api.simulationStep()
        ctrl.step()
        collisions += api.simulation.getCollidingVehiclesNumber()
        if each_step is not None:
            each_step(api)
    return collisions


def _ramp_events(ctrl, kind):
    return [e for e in ctrl.events if e["event"] == kind]


@pytest.mark.parametrize("av_demand", [0.0, 60.0], ids=["no AV", "one AV a minute"])
def test_an_empty_or_sparse_av_lane_takes_the_ramp_at_the_rate_the_approach_allows(sim, av_demand):
    """Decision 21: nothing to wait for, so each ramp vehicle goes at the first tick it is the
    head of the queue; all released vehicles merge, none fails, no collision."""
    spec = CorridorSpec()
    api = sim(spec, 400.0, av_demand=av_demand, ramp_veh_h=600.0)
    ctrl = _attach(api, spec)
    assert _run(api, ctrl, 400.0) == 0
    site = ctrl.site_metrics()["r0"]
    assert site["merges"] >= 25 and site["failed_merges"] == 0
    t_free, _ = predict_arrival(-150.0, ctrl.p, None)
    # no wait longer than the approach needs: on an empty lane none at all (released at the
    # tick it stands at x_g); a passing AV may hold it for less than one approach
    assert site["max_wait_s"] <= (0.1 + 1e-9 if av_demand == 0 else t_free)
    releases = [e["time"] for e in _ramp_events(ctrl, "release")]
    merges = [e["time"] for e in _ramp_events(ctrl, "merge")]
    # while the ramp has a queue, one vehicle per approach-and-merge: release to merge takes the
    # approach (10.5 s) and the first tick in the region; the next goes at the following tick
    assert all(m - r == pytest.approx(t_free, abs=0.25) for r, m in zip(releases, merges, strict=False))
    assert ctrl.stats.negative_gaps == 0


def test_a_saturated_ramp_spills_back_and_reports_it_without_teleports_or_lost_vehicles(sim):
    spec = CorridorSpec()
    api = sim(spec, 600.0, ramp_veh_h=1200.0)
    ctrl = _attach(api, spec)
    assert _run(api, ctrl, 600.0) == 0
    site = ctrl.site_metrics()["r0"]
    assert site["spillback_share"] > 0.3 and site["max_not_inserted"] > 10 and site["not_inserted"] > 0
    assert site["max_queue_time_s"] > site["max_wait_s"] and site["max_queue_length"] >= 15
    assert api.simulation.getStartingTeleportNumber() == 0 and site["failed_merges"] == 0
    # no vehicle lost: every ramp vehicle that departed merged, or is still on the ramp (queued,
    # approaching, or changing lanes); the others wait for SUMO to insert them
    ramp_lanes = ctrl.sites[0].site.ramp_lanes
    unmerged = [
        v
        for v in api.vehicle.getIDList()
        if api.vehicle.getTypeID(v) == "cav_ramp" and api.vehicle.getLaneID(v) in ramp_lanes
    ]
    assert ctrl.departed_by_type["cav_ramp"] == site["merges"] + len(unmerged)


def test_a_slow_junction_lane_on_the_ramp_is_never_crossed_too_fast_and_m_arrives_when_predicted(sim):
    """A 15 m/s junction lane where the ramp joins (decision 20): no ramp vehicle is ever above
    the limit of the lane it is on, the gate held at every merge, no collision, and m reaches
    x = 0 when the release rule's limited profile says."""
    spec = CorridorSpec(junction_speed=15.0)
    api = sim(spec, 500.0)
    with pytest.warns(SiteWarning, match="speed limits"):
        ctrl = _attach(api, spec)
    logic = ctrl.sites[0]
    assert logic.limits is not None
    over, crossed = [], {}
    limits = {}

    def check(api):
        for vid in api.vehicle.getIDList():
            if api.vehicle.getTypeID(vid) != "cav_ramp":
                continue
            lane = api.vehicle.getLaneID(vid)
            limit = limits.setdefault(lane, api.lane.getMaxSpeed(lane))
            if api.vehicle.getSpeed(vid) > limit + 1e-6:
                over.append((vid, lane))
            offset = logic.site.ramp_lanes.get(lane)
            if offset is not None and vid not in crossed and api.vehicle.getLanePosition(vid) + offset >= 0.0:
                crossed[vid] = api.simulation.getTime()

    assert _run(api, ctrl, 500.0, check) == 0
    assert over == []
    merges = _ramp_events(ctrl, "merge")
    assert len(merges) >= 15 and all(e["s_a"] >= 0 and e["s_b"] >= 0 for e in merges)
    t_pred, v_pred = predict_arrival(logic.site.hold_x, ctrl.p, logic.limits)
    assert t_pred > predict_arrival(logic.site.hold_x, ctrl.p, None)[0] + 0.5
    for e in _ramp_events(ctrl, "release"):
        if e["vehicle"] in crossed:  # the first step with x >= 0: within a step after the prediction
            # (predicted at 0.01 s steps; the limited profile at 0.1 s differs by less than 0.02 s)
            assert -0.02 <= crossed[e["vehicle"]] - e["time"] - t_pred <= 0.1 + 0.02
    assert ctrl.site_metrics()["r0"]["entry_speed_mps"] == pytest.approx(v_pred, abs=0.6)


def test_avs_leave_the_av_lane_for_an_exit_and_join_it_from_a_direct_access_ramp_and_general_lanes(sim):
    """An exit after the first site, a direct-access entry before the second, AVs also on the
    general lanes: AVs leave (SUMO changes their lane, the controller keeps their speed) and
    join (taken over), with zero collisions and none left standing."""
    spec = CorridorSpec(ramps=2, exit_after_site=0, av_entry_before_site=1, avs_on_general=True, general_lanes=2)
    demand = dict(exit_av_share=0.2, entry_av_veh_h=60.0, general_av_veh_h=120.0, general_veh_h=800.0)
    api = sim(spec, 600.0, **demand)
    ctrl = _attach(api, spec)
    ids = corridors.lane_ids(spec)
    exited, entered = set(), set()

    def check(api):
        exited.update(api.lane.getLastStepVehicleIDs(ids["exit"]["lane"]))
        entered.update(
            v for lane in ids["av_lanes"] for v in api.lane.getLastStepVehicleIDs(lane) if v.startswith("in")
        )

    assert _run(api, ctrl, 600.0, check) == 0
    assert ctrl.leavers >= 30 and len([v for v in exited if v.startswith("cav")]) >= ctrl.leavers - 3
    # the entry yields to the AV lane's platoons (SUMO's right of way): 2 of 10 get in, as without the controller
    assert ctrl.joined >= 10 and len(entered) >= 2 and ctrl.merges >= 30 and ctrl.stats.negative_gaps == 0
    # none left standing on the freeway (on the entry ramp SUMO makes AVs yield to the AV lane)
    entry_ramp = ids["entry"]["lane"]
    vehicle = api.vehicle
    standing = [
        v for v in vehicle.getIDList()
        if vehicle.getTypeID(v) == "cav" and vehicle.getSpeed(v) < 1.0 and vehicle.getLaneID(v) != entry_ramp
    ]  # fmt: skip
    assert standing == []
    # per-site a_tot/d_tot: the accelerations each site's merges caused, a part of the lane's
    sites = ctrl.site_metrics()
    lane_sq = ctrl.stats.acc_sq
    site_sq = [ctrl.acc.site_sq.get(k, [0.0, 0.0])[0] for k in range(len(ctrl.sites))]
    assert all(s > 0 for s in site_sq) and sum(site_sq) <= lane_sq * (1 + 1e-9)
    assert all(sites[name]["a_tot"] > 0 for name in ("r0", "r1"))
    frame = ctrl.metrics_frame()
    assert list(frame.columns) == ["site", "metric", "value"] and set(frame["site"]) == {"r0", "r1"}
    assert len(frame) == 2 * len(sites["r0"])
    # an AV that left is SUMO's again: its own speed and lane-change modes
    gone = next(v for v in exited if v in api.vehicle.getIDList() and v.startswith("cav"))
    assert api.vehicle.getSpeedMode(gone) == 31


def test_a_leave_that_sumo_cannot_carry_out_stops_the_run_before_any_collision(sim):
    """Dense traffic beside the AV lane: rather than stop a leaving AV on the AV lane (the
    AVs behind it could not stop from v_max by Eq. 1), the controller stops with an error."""
    spec = CorridorSpec(ramps=2, exit_after_site=0, avs_on_general=True, general_lanes=1)
    api = sim(spec, 600.0, exit_av_share=0.2, general_veh_h=1500.0)
    ctrl = _attach(api, spec)
    collisions = []
    with pytest.raises(ControlError, match="must leave the AV lane"):
        _run(api, ctrl, 600.0, lambda api: collisions.append(api.simulation.getCollidingVehiclesNumber()))
    assert sum(collisions) == 0


def test_a_teleport_of_a_queued_ramp_vehicle_stops_the_run_and_attach_warns_of_teleports(sim):
    spec = CorridorSpec()
    api = sim(spec, 600.0, ("--time-to-teleport", "20"), ramp_veh_h=1200.0)
    with pytest.warns(SiteWarning, match="teleport"):
        ctrl = _attach(api, spec)
    with pytest.raises(ControlError, match="teleported vehicle 'r0"):
        _run(api, ctrl, 600.0)


def test_vtypes_missing_from_the_simulation_or_the_lists_give_errors_that_say_which_list(sim, tmp_path):
    spec = CorridorSpec()
    api = sim(spec, 60.0)
    av_lanes, sites = corridors.lane_ids(spec)["av_lanes"], corridors.site_specs(spec)
    with pytest.raises(SiteError, match="av_types: vType 'av' is not loaded .*cav, cav_ramp, hdv"):
        attach(api, av_lanes, sites)  # the default av_types
    with pytest.raises(SiteError, match="site 'r0' ramp_types: vType 'ramp_av' is not loaded"):
        attach(api, av_lanes, corridors.site_specs(spec, ramp_types=("ramp_av",)), av_types=("cav",))
    # a loaded AV-class type that is in neither list, on the AV lane: the error names it and the lists
    ctrl = attach(api, av_lanes, sites, av_types=("cav",))
    api.vehicletype.copy("cav", "cav_other")
    edges = [lane.rpartition("_")[0] for lane in av_lanes]
    api.route.add("r_other", edges)
    api.vehicle.add("other", "r_other", typeID="cav_other", departLane=av_lanes[0].rpartition("_")[2], departSpeed="38")
    with pytest.raises(ControlError, match="'other' of vType 'cav_other' is on the AV lane.*av_types.*ramp_types"):
        _run(api, ctrl, 10.0)


def test_the_line_up_stays_exact_when_avs_join_by_lane_change_and_drive_off_the_av_lanes_end(sim):
    """The AV lane given ends mid-corridor (AVs drive off it, handed back) and AVs change onto it
    from the general lanes: at every step the controller's line-up is SUMO's (a join and a
    drive-off in one step once hid each other; found in review)."""
    spec = CorridorSpec(ramps=1, general_lanes=2, avs_on_general=True, downstream=1500.0)
    api = sim(spec, 600.0, general_av_veh_h=900.0, general_veh_h=600.0)
    av_lanes = corridors.lane_ids(spec)["av_lanes"][:-1]
    ctrl = attach(api, av_lanes, corridors.site_specs(spec), av_types=("cav",))
    stale = []

    def check(api):
        actual = {v for lane in ctrl._av_lanes for v in api.lane.getLastStepVehicleIDs(lane)}
        if actual != set(ctrl.lineup.ids):
            stale.append(api.simulation.getTime())

    assert _run(api, ctrl, 600.0, check) == 0
    assert stale == [] and ctrl.joined > 10 and ctrl.handed_back > 50
