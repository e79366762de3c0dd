"""Merge sites found from the network (sumo_hov.sumo.discovery) against the hand-written ones.

The corridor of examples/corridor_net.py is built with netconvert; the discovered specs and
the hand-written ones of corridor_net.sites() are resolved by sumo_hov.sumo.sites.resolve_sites on
a running libsumo (the network alone, no demand) and compared.
"""

import contextlib
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
import corridor_net  # noqa: E402

from sumo_hov.cli.app import main  # noqa: E402
from sumo_hov.control.geometry import SiteError  # noqa: E402
from sumo_hov.model.params import ModelParams
from sumo_hov.sumo.discovery import SumolibQueries, describe, find_sites, spec_to_dict  # noqa: E402
from sumo_hov.sumo.sites import SiteSpec, resolve_sites  # noqa: E402

pytestmark = pytest.mark.sumo
NAMES = {"west": "onramp_west", "east": "onramp_east"}
"""Hand-written site name -> discovered name (the ramp's edge ID)."""


@pytest.fixture(scope="module")
def corridor(tmp_path_factory) -> dict[str, Path]:
    """corridor.net.xml for both sides (netconvert, once per module)."""
    return {side: corridor_net.build(tmp_path_factory.mktemp(f"corridor_{side}"), side) for side in ("left", "right")}


@pytest.fixture
def running(corridor):
    """Start libsumo on a corridor network (no routes needed); closed after the test."""
    import libsumo

    def start(side):
        libsumo.start(["sumo", "-n", str(corridor[side]), "--no-step-log", "true", "--no-warnings", "true"])
        return libsumo

    yield start
    with contextlib.suppress(Exception):  # already closed
        libsumo.close()


def _real_length(api, accel):
    """Length of the acceleration lane(s) in the running network, with the junction lanes
    between them (the via lanes of their connections)."""
    total = sum(api.lane.getLength(lane) for lane in accel)
    for a, b in zip(accel, accel[1:], strict=False):
        (via,) = [link[4] for link in api.lane.getLinks(a) if link[0] == b]
        total += api.lane.getLength(via)
    return total


def _same_geometry(got, want, shift=0.0):
    """got and want resolve to the same site, want's x = 0 ``shift`` m further downstream."""
    assert got.s0 + shift == pytest.approx(want.s0, abs=1e-9)
    assert got.ramp_lanes.keys() == want.ramp_lanes.keys()
    for lane, x in got.ramp_lanes.items():
        assert x - shift == pytest.approx(want.ramp_lanes[lane], abs=1e-9), lane
    assert dict(got.accel_lanes) == dict(want.accel_lanes)
    assert got.hold_x == want.hold_x == -150.0
    assert got.hold_lane == want.hold_lane
    assert got.hold_pos + shift == pytest.approx(want.hold_pos, abs=1e-9)
    assert got.av_lanes == want.av_lanes and got.ramp_types == want.ramp_types


@pytest.mark.parametrize("side", ["left", "right"])
def test_the_discovered_sites_are_the_hand_written_ones_of_the_corridor(corridor, running, side):
    ids = corridor_net.lane_ids(side)
    av = ids["av_lanes"]
    found = find_sites(corridor[side], av, ramp_types=("cav_ramp",))
    hand = corridor_net.sites(side)
    assert [spec.name for spec in found] == [NAMES[spec.name] for spec in hand]  # sorted along the AV lane
    for spec, by_hand in zip(found, hand, strict=True):
        assert list(spec.ramp_lanes) == list(by_hand.ramp_lanes)  # the west ramp: two acceleration lanes
        assert list(spec.accel_lanes) == list(by_hand.accel_lanes)
        assert spec.merge_start == (by_hand.merge_start[0], 0.0)
        assert spec.hold_x == by_hand.hold_x and tuple(spec.ramp_types) == tuple(by_hand.ramp_types)

    api = running(side)
    got = resolve_sites(api, av, found)
    # The hand-written specs put x = 0 10 m into the first acceleration lane and use a round
    # L (450 m, 360 m) that fits; x = 0 at the lane start with L the real length of the
    # acceleration lane(s) (junction lane between included) is the discovered site exactly.
    at_start = [
        dataclasses.replace(spec, name=NAMES[spec.name], merge_start=(spec.merge_start[0], 0.0),
                            merge_length=_real_length(api, spec.accel_lanes))
        for spec in hand
    ]  # fmt: skip
    for g, w in zip(got, resolve_sites(api, av, at_start), strict=True):
        _same_geometry(g, w)
        assert g.merge_length == pytest.approx(w.merge_length, abs=1e-6)
    # the hand-written specs as they are: the same lanes, x = 0 and x_g 10 m further on
    for g, h, spec in zip(got, resolve_sites(api, av, hand), hand, strict=True):
        _same_geometry(g, dataclasses.replace(h, name=g.name), shift=10.0)
        assert h.merge_length == spec.merge_length and h.merge_length + 10.0 < g.merge_length
    # resolved on the file alone (describe, find_sites), the sites are those of the simulation
    assert resolve_sites(SumolibQueries(corridor[side]), av, found) == got


def test_the_controller_runs_on_the_discovered_sites(tmp_path):
    import libsumo

    from sumo_hov.plugin import attach

    duration, av = 300.0, corridor_net.lane_ids("left")["av_lanes"]
    net = corridor_net.build(tmp_path, "left")
    corridor_net.routes(tmp_path, duration, side="left")
    specs = find_sites(net, av, ramp_types=("cav_ramp",))
    libsumo.start(["sumo", *corridor_net.sumo_args(tmp_path, duration)])
    try:
        ctrl = attach(libsumo, av, specs, av_types=("cav",))
        collisions = 0
        while libsumo.simulation.getTime() < duration:
            libsumo.simulationStep()
            ctrl.step()
            collisions += libsumo.simulation.getCollidingVehiclesNumber()
        sites, lane = ctrl.site_metrics(duration), ctrl.lane_metrics(duration)
    finally:
        libsumo.close()
    assert collisions == 0 and lane["negative_gaps"] == 0 and lane["speed_violations"] == 0
    assert all(sites[name]["merges"] >= 5 for name in ("onramp_west", "onramp_east"))


def test_describe_prints_the_resolved_geometry_and_warns_of_the_limit_that_binds(corridor):
    av = corridor_net.lane_ids("left")["av_lanes"]
    found = find_sites(corridor["left"], av)
    text = describe(found, corridor["left"], av)
    west = text.split("site onramp_east")[0]
    assert "site onramp_west" in west and "acceleration lanes   hw_m1a_3, hw_m1b_3" in west
    assert "x = 0                hw_m1a_2 at 0.00 m, s = 1512.68 m" in west  # hw_in 1502.54 + :B_0_2 10.14
    assert "L                    504.11 m" in west  # hw_m1a_3 248.01 + :C1_0_3 0.10 + hw_m1b_3 256.00
    assert "x_g                  -150.00 m: onramp_west_0 at 316.63 m" in west  # 452.08 - (150 - 14.55)
    assert "warning: the ramp's speed limits bind: the lowest on m's path is 17.74 m/s on :B_3_0" in west
    assert "on :D_3_0" in text.split("site onramp_east")[1]  # the same words as attach's SiteWarning
    assert "need" in west and "m of spacing to absorb its speed" in west
    assert "warning" not in describe(found, corridor["left"], av, params=ModelParams(v_max=15.0))
    # resolved sites (what attach holds) are described as they are
    resolved = resolve_sites(SumolibQueries(corridor["left"]), av, found)
    assert describe(resolved, corridor["left"]) == text


def test_the_sites_command_warns_for_the_model_values_given_with_set(corridor, capsys):
    from sumo_hov.cli.app import main

    av = corridor_net.lane_ids("left")["av_lanes"]
    argv = ["sites", str(corridor["left"]), "--av-lanes", ",".join(av)]
    assert main(argv) == 0
    assert "warning: the ramp's speed limits bind" in capsys.readouterr().out
    assert main([*argv, "--set", "v_max=15"]) == 0
    assert "warning" not in capsys.readouterr().out
    assert main([*argv, "--set", "run.seed=3"]) == 2
    assert "takes model keys only" in capsys.readouterr().err


def test_a_given_merge_length_must_fit(corridor):
    av = corridor_net.lane_ids("left")["av_lanes"]
    west, east = find_sites(corridor["left"], av, merge_length={"onramp_west": 450.0})
    assert west.merge_length == 450.0 and east.merge_length == pytest.approx(385.22)
    with pytest.raises(SiteError, match=r"site 'onramp_east': merge_length 400 m does not fit.*\(0, 385.22\]"):
        find_sites(corridor["left"], av, merge_length=400.0)
    with pytest.raises(SiteError, match="no site named 'west'"):
        find_sites(corridor["left"], av, merge_length={"west": 400.0})


@pytest.mark.parametrize(
    ("hold_x", "message"),
    [
        (-600.0, r"site 'onramp_west': the ramp is too short for x_g = -600 m: .* holds only 466.63 m of road"),
        (-5.0, r"x_g = -5 m falls on the junction lane ':B_3_0'"),
        (20.0, "hold_x must be < 0"),
    ],
)
def test_a_ramp_that_cannot_hold_x_g_is_a_clear_error(corridor, hold_x, message):
    with pytest.raises(SiteError, match=message):
        find_sites(corridor["left"], corridor_net.lane_ids("left")["av_lanes"], hold_x=hold_x)


def test_a_network_read_without_its_junction_lanes_is_refused(corridor):
    import sumolib

    net = sumolib.net.readNet(str(corridor["left"]))  # withInternal=False: the ramp would be 14.55 m short
    with pytest.raises(SiteError, match=r"junction lane ':B_0_2' .* withInternal=True"):
        find_sites(net, corridor_net.lane_ids("left")["av_lanes"])


def _branching_net(folder: Path) -> Path:
    """m0 -> m1 -> m2 (lane 0 general, lane 1 the AV lane, every lane open to all classes);
    m1 carries an acceleration lane 2 fed by ramp r, which two branches r1, r2 feed."""
    import sumolib

    folder.mkdir(parents=True, exist_ok=True)
    nodes = {"A": (-600, 0), "B": (0, 0), "C": (300, 0), "D": (800, 0), "J": (-100, 40), "R1": (-300, 40),
             "R2": (-300, 140)}  # fmt: skip
    edges = [("m0", "A", "B", 2), ("m1", "B", "C", 3), ("m2", "C", "D", 2), ("r", "J", "B", 1), ("r1", "R1", "J", 1),
             ("r2", "R2", "J", 1)]  # fmt: skip
    cons = [("m0", "m1", 0, 0), ("m0", "m1", 1, 1), ("r", "m1", 0, 2), ("m1", "m2", 0, 0), ("m1", "m2", 1, 1),
            ("r1", "r", 0, 0), ("r2", "r", 0, 0)]  # fmt: skip
    rows = {
        "nod": ["<nodes>", *(f'<node id="{n}" x="{x}" y="{y}"/>' for n, (x, y) in nodes.items()), "</nodes>"],
        "edg": ["<edges>", *(f'<edge id="{e}" from="{a}" to="{b}" numLanes="{n}" speed="40"/>' for e, a, b, n in edges),
                "</edges>"],
        "con": ["<connections>", *(f'<connection from="{a}" to="{b}" fromLane="{i}" toLane="{j}"/>'
                                   for a, b, i, j in cons), "</connections>"],
    }  # fmt: skip
    for name, lines in rows.items():
        (folder / f"b.{name}.xml").write_text("\n".join(lines) + "\n")
    cmd = [sumolib.checkBinary("netconvert"), "-n", "b.nod.xml", "-e", "b.edg.xml", "-x", "b.con.xml"]
    cmd += ["-o", "b.net.xml", "--no-turnarounds", "true", "--no-warnings", "true"]
    subprocess.run(cmd, cwd=folder, check=True, capture_output=True)
    return folder / "b.net.xml"


def test_a_branching_ramp_is_refused_only_when_x_g_lies_beyond_the_branch(tmp_path):
    net = _branching_net(tmp_path)
    # m1_0 is beside the AV lane and admits its classes, but is fed from m0, the mainline
    # edge upstream of the AV lane: not a ramp
    for av in (["m1_1", "m2_1"], ["m0_1", "m1_1", "m2_1"]):
        (site,) = find_sites(net, av, hold_x=-50.0)
        assert site.name == "r" and list(site.ramp_lanes) == ["r_0", "m1_2"] and list(site.accel_lanes) == ["m1_2"]
    with pytest.raises(SiteError, match=r"site 'r': x_g = -150 m lies upstream of .*several lanes \(r1_0, r2_0\)"):
        find_sites(net, ["m1_1", "m2_1"])


def test_the_cli_prints_the_sites(corridor, capsys):
    av = corridor_net.lane_ids("right")["av_lanes"]
    net = str(corridor["right"])
    assert main(["sites", net, "--av-lanes", *av, "--ramp-types", "cav_ramp"]) == 0
    out = capsys.readouterr().out
    assert "site onramp_west" in out and "site onramp_east" in out and "acceleration lanes   hw_m1a_0, hw_m1b_0" in out
    assert main(["sites", net, "--av-lanes", *av, "--ramp-types", "cav_ramp", "--hold-x", "-100", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    found = find_sites(net, av, hold_x=-100.0, ramp_types=("cav_ramp",))
    assert printed["av_lanes"] == av and printed["sites"] == [spec_to_dict(spec) for spec in found]
    again = [SiteSpec(**d) for d in printed["sites"]]  # the JSON gives the specs back
    queries = SumolibQueries(net)
    assert resolve_sites(queries, av, again) == resolve_sites(queries, av, found)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["{net}", "--av-lanes", "hw_in_2", "hw_m1a_9"], "unknown AV lane 'hw_m1a_9'"),
        (["{missing}", "--av-lanes", "hw_in_2"], "missing.net.xml: no such file"),
        (["{net}", "--av-lanes", "hw_in_2"], "no merge sites on the AV lane hw_in_2"),
        (["{net}", "--av-lanes", "hw_in_2", "hw_m1b_2"], "'hw_in_2' has no connection to 'hw_m1b_2'"),
        (["{net}", "--av-lanes", *corridor_net.lane_ids("left")["av_lanes"], "--hold-x", "-600"], "too short"),
    ],
)
def test_bad_input_to_sites_is_one_line_and_exit_2(corridor, tmp_path, capsys, argv, message):
    argv = [arg.format(net=corridor["left"], missing=tmp_path / "missing.net.xml") for arg in argv]
    assert main(["sites", *argv]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.startswith("sumo-hov: error:") and "\n" not in err and message in err and not captured.out


def test_the_sites_command_exits_2_without_a_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "sumo_hov", "sites", str(tmp_path / "none.net.xml"), "--av-lanes",
                           "a_0"], capture_output=True, text=True)  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.strip() == f"sumo-hov: error: {tmp_path / 'none.net.xml'}: no such file"
