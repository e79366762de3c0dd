"""The controller attached to a corridor it did not generate: two curved ramps, own IDs."""

import contextlib
import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
import corridor_net  # noqa: E402

from sumo_hov.model.gate import min_merge_spacing  # noqa: E402
from sumo_hov.model.params import ModelParams  # noqa: E402
from sumo_hov.plugin import SiteError, SiteSpec, attach  # noqa: E402

pytestmark = pytest.mark.sumo
DURATION = 400.0


@pytest.fixture
def libsumo_corridor(tmp_path):
    """A started libsumo simulation of the corridor; closed after the test."""
    import libsumo

    def start(side="left", duration=DURATION):
        corridor_net.build(tmp_path, side)
        corridor_net.routes(tmp_path, duration, side=side)
        libsumo.start(["sumo", *corridor_net.sumo_args(tmp_path, duration)])
        return libsumo

    yield start
    with contextlib.suppress(Exception):  # already closed
        libsumo.close()


def _run(api, ctrl, duration, check_lanes):
    av_lanes = [lane for lane in ctrl.sites[0].site.av_lanes]
    foreign_on_av_lane = 0
    collisions = 0
    step = 0
    while api.simulation.getTime() < duration:
        api.simulationStep()
        ctrl.step()
        collisions += api.simulation.getCollidingVehiclesNumber()
        step += 1
        if check_lanes and step % 10 == 0:
            for lane in av_lanes:
                for vid in api.lane.getLastStepVehicleIDs(lane):
                    foreign_on_av_lane += api.vehicle.getTypeID(vid) not in ("cav", "cav_ramp")
    return collisions, foreign_on_av_lane


@pytest.mark.parametrize("side", ["left", "right"])
def test_two_ramps_merge_without_collisions_and_general_traffic_stays_off_the_av_lane(libsumo_corridor, side):
    api = libsumo_corridor(side)
    ctrl = attach(api, corridor_net.lane_ids(side)["av_lanes"], corridor_net.sites(side), av_types=("cav",))
    collisions, foreign = _run(api, ctrl, DURATION, check_lanes=True)
    metrics = ctrl.site_metrics()
    assert metrics["west"]["merges"] >= 5 and metrics["east"]["merges"] >= 5
    assert collisions == 0 and foreign == 0
    lane = ctrl.lane_metrics()
    assert lane["negative_gaps"] == 0 and lane["speed_violations"] == 0
    events = ctrl.events_frame()
    assert set(events["site"]) == {"west", "east"}
    merges = events[events["event"] == "merge"]
    assert ((merges["x"] > 0) & (merges["x"] < 450.0)).all()
    assert (merges["spacing"] >= min_merge_spacing(ModelParams())).all()


def test_the_hold_point_is_measured_along_the_curved_ramp_and_its_junction(libsumo_corridor):
    api = libsumo_corridor()
    ctrl = attach(api, corridor_net.lane_ids("left")["av_lanes"], corridor_net.sites("left"), av_types=("cav",))
    west = ctrl.sites[0].site
    assert west.hold_x == pytest.approx(-150.0)
    junction_b = [lane for lane in west.ramp_lanes if lane.startswith(":B")]
    assert junction_b, "the ramp joins through an internal lane of junction B"
    ramp_length = api.lane.getLength("onramp_west_0")
    junction = api.lane.getLength(junction_b[0])
    # x of the ramp's start: the merge region starts 10 m into the merge edge
    assert west.ramp_lanes["onramp_west_0"] == pytest.approx(-10.0 - junction - ramp_length)
    assert any(lane.startswith(":C1") for lane in west.av_lanes), "the merge region spans the junction C1"


def test_the_controller_runs_as_a_step_listener(libsumo_corridor):
    api = libsumo_corridor(duration=120.0)
    ctrl = attach(api, corridor_net.lane_ids("left")["av_lanes"], corridor_net.sites("left"), av_types=("cav",))
    listener = api.addStepListener(ctrl.step_listener())
    try:
        while api.simulation.getTime() < 120.0:
            api.simulationStep()
    finally:
        api.removeStepListener(listener)  # libsumo keeps listeners across simulations
    assert sum(m["merges"] for m in ctrl.site_metrics().values()) >= 2


def _bad(**change):
    good = corridor_net.sites("left")[0]
    values = {f: getattr(good, f) for f in good.__dataclass_fields__}
    values.update(change)
    return SiteSpec(**values)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (dict(ramp_lanes=["onramp_nowhere_0", "hw_m1a_3", "hw_m1b_3"]), "unknown lane 'onramp_nowhere_0'"),
        (dict(merge_start=("hw_m1a_7", 10.0)), "unknown lane 'hw_m1a_7'"),
        (dict(hold_x=-5000.0), "hold_x -5000.0 m is outside the ramp"),
        (dict(hold_x=None, hold=("onramp_west_0", 9999.0)), "outside the ramp"),
        (dict(hold_x=None, hold=("hw_m1a_3", 5.0)), "not a ramp lane upstream"),
        (dict(merge_length=900.0), "longer than the acceleration lane"),
        (dict(merge_start=("hw_in_2", 10.0)), "longer than the acceleration lane"),
        (dict(accel_lanes=["hw_m1a_1"]), "last lanes of ramp_lanes"),
        (dict(ramp_lanes=["onramp_west_0", "hw_m1b_3"], accel_lanes=["hw_m1b_3"]), "no connection"),
    ],
)
def test_a_mis_specified_site_gives_a_clear_error_when_attaching(libsumo_corridor, spec, message):
    api = libsumo_corridor(duration=10.0)
    with pytest.raises(SiteError, match=message):
        attach(api, corridor_net.lane_ids("left")["av_lanes"], [_bad(**spec)], av_types=("cav",))


def test_an_av_lane_with_a_gap_in_it_is_rejected(libsumo_corridor):
    api = libsumo_corridor(duration=10.0)
    lanes = corridor_net.lane_ids("left")["av_lanes"]
    with pytest.raises(SiteError, match="no connection"):
        attach(api, lanes[:2] + lanes[3:], corridor_net.sites("left"), av_types=("cav",))


def test_the_same_corridor_runs_over_traci_with_identical_merges(tmp_path):
    import libsumo
    import sumolib
    import traci

    corridor_net.build(tmp_path, "left")
    corridor_net.routes(tmp_path, 150.0, side="left")
    results = {}
    for name, api in (("libsumo", libsumo), ("traci", traci)):
        cmd = [sumolib.checkBinary("sumo"), *corridor_net.sumo_args(tmp_path, 150.0)]
        api.start(cmd)
        try:
            ctrl = attach(api, corridor_net.lane_ids("left")["av_lanes"], corridor_net.sites("left"), av_types=("cav",))
            _run(api, ctrl, 150.0, check_lanes=False)
        finally:
            api.close()
        results[name] = (ctrl.site_metrics(150.0), ctrl.lane_metrics(150.0), ctrl.events)
    assert results["libsumo"] == results["traci"]
    assert sum(m["merges"] for m in results["traci"][0].values()) >= 2


@pytest.mark.parametrize("first", [0, 1], ids=["whole AV lane", "AV lane entered from upstream"])
def test_skipping_settled_vehicles_is_exact_on_a_corridor_with_two_ramps_and_junctions(libsumo_corridor, first):
    """The corridor has internal junction lanes in its AV lane and two sites, with the ramp
    vehicles of the user's own demand: reading and computing every AV every step must give
    the same events and sums as skipping the settled ones (whose line-up is then followed by
    lane counts). Started one lane downstream, the AV lane is entered by vehicles from a
    lane outside it, which the controller must notice."""
    from sumo_hov.control.controller import HovController

    av_lanes = corridor_net.lane_ids("left")["av_lanes"][first:]
    results = []
    for skip in (True, False):
        api = libsumo_corridor(duration=300.0)
        ctrl = attach(api, av_lanes, corridor_net.sites("left"), av_types=("cav",))
        assert bool(ctrl._entry_lanes) == (first > 0)
        ctrl = HovController(
            ctrl.session, [s.site for s in ctrl.sites], ctrl.p, ctrl.dt, av_types=("cav", "cav_ramp"), skip_settled=skip
        )
        while api.simulation.getTime() < 300.0:
            api.simulationStep()
            ctrl.step()
            assert ctrl.lineup.ids == ctrl.session.lane_vehicles(ctrl._av_lanes)[0]  # the line-up SUMO has
        results.append((ctrl.events, ctrl.lane_metrics(), ctrl.site_metrics(), ctrl.updates))
        api.close()
    (events, lane, sites, fast_updates), (events_full, lane_full, sites_full, full_updates) = results
    assert events == events_full
    assert json.dumps([lane, sites], sort_keys=True) == json.dumps([lane_full, sites_full], sort_keys=True)  # nan-safe
    assert len(events) > 10
    assert fast_updates < 0.5 * full_updates
