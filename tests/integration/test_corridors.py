"""The generated test corridors (sumo_hov.scenario.corridors): IDs, permissions, junction speeds, sites."""

import contextlib

import pytest

from sumo_hov.scenario import corridors
from sumo_hov.scenario.corridors import CorridorSpec
from sumo_hov.sumo.sites import resolve_sites

pytestmark = pytest.mark.sumo

SPECS = {
    "default": CorridorSpec(),
    # two sites, an exit after the first, a direct-access entry before the second, a slow junction lane
    "exit_entry": CorridorSpec(
        ramps=2, exit_after_site=0, av_entry_before_site=1, junction_speed=15.0, general_lanes=2
    ),  # fmt: skip
    "right_curved": CorridorSpec(ramps=2, side="right", curved_ramps=True, avs_on_general=True, general_lanes=2),
}


@pytest.fixture
def corridor(tmp_path):
    """Build a corridor, write 60 s of demand and start libsumo on it; closed after the test."""
    import libsumo

    def start(spec, duration=60.0, **demand):
        corridors.build(tmp_path, spec)
        corridors.write_routes(tmp_path, spec, duration, **demand)
        libsumo.start(["sumo", *corridors.sumo_args(tmp_path, duration)])
        return libsumo

    yield start
    with contextlib.suppress(Exception):  # already closed
        libsumo.close()


def _all_lanes(ids: dict) -> list[str]:
    lanes = list(ids["av_lanes"]) + list(ids["general"])
    for value in ids.values():
        if isinstance(value, dict):
            lanes += [value[k] for k in ("lane", "from", "to") if k in value]
            lanes += list(value.get("ramp", [])) + list(value.get("weave", []))
    return lanes


@pytest.mark.parametrize("name", list(SPECS))
def test_the_corridor_has_the_lanes_permissions_lengths_and_junction_speeds_it_promises(corridor, name):
    spec = SPECS[name]
    api = corridor(spec)
    ids = corridors.lane_ids(spec)
    known = set(api.lane.getIDList())
    assert set(_all_lanes(ids)) <= known
    for lane in ids["av_lanes"] + [ids[site]["accel"][0] for site in spec.sites]:
        assert tuple(api.lane.getAllowed(lane)) == ("custom1",)
    weave = set(ids.get("exit", {}).get("weave", []))
    for lane in ids["general"]:
        allowed = set(api.lane.getAllowed(lane))
        assert "passenger" in allowed
        assert ("custom1" in allowed) == (spec.avs_on_general or lane in weave), lane
    for site in spec.sites:
        assert tuple(api.lane.getAllowed(ids[site]["ramp"][0])) == ("custom1",)
        assert api.lane.getLength(ids[site]["accel"][0]) == pytest.approx(spec.accel_length)
        assert api.lane.getLength(ids[site]["ramp"][0]) == pytest.approx(spec.ramp_length)
    # the AV lane runs on the same side of every edge
    side_index = {lane.rsplit("_", 1)[1] for lane in ids["av_lanes"] if not lane.startswith("acc")}
    assert side_index == ({str(spec.general_lanes)} if spec.side == "left" else {"0"})

    junction = corridors.junction_lanes(api, spec)
    for site in spec.sites:
        (lane,) = junction[site]
        assert lane.startswith(f":{ids[site]['node']}_")
        speed = api.lane.getMaxSpeed(lane)
        if spec.junction_speed is not None:
            assert speed == pytest.approx(spec.junction_speed)
        elif spec.curved_ramps:
            assert 5.0 < speed < 15.0  # netconvert's turn-speed limit (9.0 m/s)
        else:
            assert speed == pytest.approx(corridors.AV_SPEED)


@pytest.mark.parametrize("name", list(SPECS))
def test_the_site_specs_resolve_with_x_g_150_m_along_the_ramp_and_the_whole_acceleration_lane(corridor, name):
    spec = SPECS[name]
    api = corridor(spec)
    ids = corridors.lane_ids(spec)
    sites = resolve_sites(api, ids["av_lanes"], corridors.site_specs(spec))
    assert [s.name for s in sites] == spec.sites
    for k, site in enumerate(sites):
        ramp, accel = ids[site.name]["ramp"][0], ids[site.name]["accel"][0]
        junction = corridors.junction_lanes(api, spec)[site.name][0]
        assert site.hold_x == pytest.approx(-150.0) and site.hold_lane == ramp
        # x is measured back along the ramp through the junction's internal lane
        assert site.ramp_lanes[ramp] == pytest.approx(-api.lane.getLength(junction) - spec.ramp_length)
        assert site.hold_pos == pytest.approx(spec.ramp_length + api.lane.getLength(junction) - 150.0)
        assert site.ramp_lanes[accel] == 0.0 and site.merge_length == pytest.approx(api.lane.getLength(accel))
        assert site.s0 == pytest.approx(site.av_lanes[f"acc{k}_{site.accel_lanes[accel]}"])
    if spec.ramps > 1:  # ramp_spacing along the normal lanes; the junctions' internal lanes add to it
        offsets = sites[0].av_lanes
        between = [lane for lane, s in offsets.items() if lane.startswith(":") and sites[0].s0 < s < sites[1].s0]
        internal = sum(api.lane.getLength(lane) for lane in between)
        assert sites[1].s0 - sites[0].s0 == pytest.approx(spec.ramp_spacing + internal)


def test_the_exit_leaves_the_general_lanes_and_the_entry_joins_the_av_lane(corridor):
    spec = SPECS["exit_entry"]
    api = corridor(spec)
    ids = corridors.lane_ids(spec)
    exit_, entry = ids["exit"], ids["entry"]
    assert exit_["lane"] in [link[0] for link in api.lane.getLinks(exit_["from"])]
    av_weave = next(lane for lane in ids["av_lanes"] if lane.startswith("exit_weave"))
    assert exit_["lane"] not in [link[0] for link in api.lane.getLinks(av_weave)]  # AVs must change lanes first
    assert [link[0] for link in api.lane.getLinks(entry["lane"])] == [entry["to"]]
    assert entry["to"] in ids["av_lanes"]
    assert ids["mainline"].index("entry_main") + 1 == ids["mainline"].index("acc1")
    assert ids["mainline"].index("exit_weave") == ids["mainline"].index("acc0") + 1


def test_every_kind_of_demand_loads_and_runs_in_plain_sumo(corridor):
    spec = CorridorSpec(ramps=2, exit_after_site=1, av_entry_before_site=0, avs_on_general=True)
    api = corridor(spec, 60.0, ramp_veh_h=[300.0, 150.0], exit_av_share=0.2, entry_av_veh_h=60.0,
                   general_av_veh_h=120.0)  # fmt: skip
    collisions = departed = 0
    while api.simulation.getTime() < 60.0:
        api.simulationStep()
        collisions += api.simulation.getCollidingVehiclesNumber()
        departed += api.simulation.getDepartedNumber()
    assert collisions == 0 and departed > 40


def test_builds_and_demand_are_deterministic(tmp_path):
    spec = CorridorSpec(ramps=2, exit_after_site=0, curved_ramps=True)
    nets = [corridors.build(tmp_path / name, spec).read_bytes() for name in ("a", "b")]
    assert nets[0] == nets[1]
    kw = dict(av_demand=60.0, exit_av_share=0.3, ramp_veh_h=[100.0, 400.0])
    one = corridors.write_routes(tmp_path / "a", spec, 300.0, seed=4, **kw).read_text()
    two = corridors.write_routes(tmp_path / "b", spec, 300.0, seed=4, **kw).read_text()
    other = corridors.write_routes(tmp_path / "b", spec, 300.0, seed=5, **kw).read_text()
    assert one == two and one != other
    platoons = corridors.write_routes(tmp_path / "a", spec, 300.0, seed=4).read_text()
    departs = [float(line.split('depart="')[1].split('"')[0]) for line in platoons.splitlines() if "<vehicle" in line]
    assert departs == sorted(departs) and 'route="main_exit"' not in platoons


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (dict(ramps=0), "ramps"),
        (dict(ramps=2, ramp_spacing=400.0), "ramp_spacing"),
        (dict(side="middle"), "side"),
        (dict(exit_after_site=1), "exit_after_site"),
        (dict(general_lanes=0, exit_after_site=0), "general_lanes"),
    ],
)
def test_an_impossible_corridor_is_refused(change, message):
    with pytest.raises(ValueError, match=message):
        CorridorSpec(**change)
