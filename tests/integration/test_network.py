"""The generated network (runs netconvert, not a simulation)."""

import filecmp
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sumo_hov.scenario.config import Geometry
from sumo_hov.scenario.ids import AV_CLASS
from sumo_hov.scenario.network import (
    NET_FILE,
    PLAIN_FILES,
    SHIPPED,
    NetworkSpec,
    build_network,
    merge_site,
    regenerate,
)

ROOT = Path(__file__).resolve().parents[2]


def _lanes(net: Path) -> dict[str, dict]:
    return {lane.get("id"): lane.attrib for lane in ET.parse(net).getroot().iter("lane")}


def test_regenerating_the_shipped_networks_gives_identical_files(tmp_path):
    regenerate(tmp_path)
    for name in SHIPPED:
        for file in (*PLAIN_FILES, NET_FILE):
            assert filecmp.cmp(tmp_path / name / file, ROOT / "networks" / name / file, shallow=False), file


@pytest.mark.parametrize("side", ["left", "right"])
def test_av_lane_admits_only_avs_and_general_lanes_never_admit_avs(tmp_path, side):
    spec = NetworkSpec(Geometry(general_lanes=3, ramp_side=side))
    lanes = _lanes(build_network(spec, tmp_path))
    for edge in ("up", "merge", "down"):
        av = spec.lane_index(edge)
        assert lanes[f"{edge}_{av}"]["allow"] == AV_CLASS
        general = [i for i in range(len([k for k in lanes if k.startswith(f"{edge}_")])) if i != av]
        general = [i for i in general if not (edge == "merge" and i == spec.accel_lane)]
        assert len(general) == 3
        for i in general:
            assert AV_CLASS not in lanes[f"{edge}_{i}"]["allow"].split()
    assert lanes[f"merge_{spec.accel_lane}"]["allow"] == AV_CLASS
    assert lanes["ramp_0"]["allow"] == AV_CLASS


def _y(lane: dict) -> float:
    return float(lane["shape"].split()[0].split(",")[1])


@pytest.mark.parametrize("side", ["left", "right"])
def test_the_acceleration_lane_lies_on_the_chosen_side_of_the_av_lane_and_the_general_lanes_on_the_other(
    tmp_path, side
):  # fmt: skip
    spec = NetworkSpec(Geometry(general_lanes=2, ramp_side=side))
    lanes = _lanes(build_network(spec, tmp_path))
    accel, av = _y(lanes[f"merge_{spec.accel_lane}"]), _y(lanes[f"merge_{spec.merge_av_lane}"])
    mine = (f"merge_{spec.accel_lane}", f"merge_{spec.merge_av_lane}")
    general = [_y(lane) for key, lane in lanes.items() if key.startswith("merge_") and key not in mine]
    left = accel > av  # the mainline runs towards +x: left is +y
    assert left == (side == "left")
    assert all((g < av) == left for g in general)
    site = merge_site(spec)
    assert set(site.av_lanes) == {f"up_{spec.av_lane}", f"merge_{spec.merge_av_lane}", f"down_{spec.av_lane}"}
    assert site.accel_lanes == {f"merge_{spec.accel_lane}": spec.merge_av_lane}


@pytest.mark.parametrize("general_lanes", [0, 2])
def test_edge_lengths_match_the_geometry_exactly(tmp_path, general_lanes):
    g = Geometry(
        merge_length=400.0, upstream_length=900.0, downstream_length=1500.0, hold_x=-120.0, general_lanes=general_lanes
    )
    spec = NetworkSpec(g)
    lanes = _lanes(build_network(spec, tmp_path))
    assert float(lanes["up_0"]["length"]) == 900.0
    assert float(lanes["merge_0"]["length"]) == 400.0
    assert float(lanes["down_0"]["length"]) == 1500.0
    assert float(lanes["ramp_0"]["length"]) == 120.0 + g.ramp_extra
    assert spec.edge_offsets()["ramp"] + spec.hold_pos == g.hold_x


def test_network_has_no_internal_lanes_so_x_is_lane_position_plus_offset(tmp_path):
    lanes = _lanes(build_network(NetworkSpec(Geometry()), tmp_path))
    assert not [lane for lane in lanes if lane.startswith(":")]


@pytest.mark.parametrize("side", ["left", "right"])
def test_acceleration_lane_connects_to_nothing_downstream(tmp_path, side):
    spec = NetworkSpec(Geometry(ramp_side=side))
    root = ET.parse(build_network(spec, tmp_path)).getroot()
    links = {(c.get("from"), c.get("fromLane"), c.get("to"), c.get("toLane")) for c in root.iter("connection")}
    froms = {(f, lane) for f, lane, _, _ in links}
    assert ("merge", str(spec.accel_lane)) not in froms
    assert ("up", str(spec.av_lane), "merge", str(spec.merge_av_lane)) in links
    assert ("merge", str(spec.merge_av_lane), "down", str(spec.av_lane)) in links
    assert ("ramp", "0", "merge", str(spec.accel_lane)) in links
