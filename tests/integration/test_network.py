"""The generated network (runs netconvert, not a simulation)."""

import filecmp
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sumo_hov.scenario.config import Geometry
from sumo_hov.scenario.ids import AV_CLASS
from sumo_hov.scenario.network import NET_FILE, PLAIN_FILES, SHIPPED, NetworkSpec, build_network, regenerate

ROOT = Path(__file__).resolve().parents[2]


def _lanes(net: Path) -> dict[str, dict]:
    return {lane.get("id"): lane.attrib for lane in ET.parse(net).getroot().iter("lane")}


def test_regenerating_the_shipped_networks_gives_identical_files(tmp_path):
    regenerate(tmp_path)
    for name in SHIPPED:
        for file in (*PLAIN_FILES, NET_FILE):
            assert filecmp.cmp(tmp_path / name / file, ROOT / "networks" / name / file, shallow=False), file


def test_av_lane_admits_only_avs_and_general_lanes_never_admit_avs(tmp_path):
    spec = NetworkSpec(Geometry(general_lanes=3))
    lanes = _lanes(build_network(spec, tmp_path))
    for edge in ("up", "merge", "down"):
        assert lanes[f"{edge}_{spec.av_lane}"]["allow"] == AV_CLASS
        for i in range(3):
            assert AV_CLASS not in lanes[f"{edge}_{i}"]["allow"].split()
    assert lanes[f"merge_{spec.accel_lane}"]["allow"] == AV_CLASS
    assert lanes["ramp_0"]["allow"] == AV_CLASS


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


def test_acceleration_lane_connects_to_nothing_downstream(tmp_path):
    spec = NetworkSpec(Geometry())
    root = ET.parse(build_network(spec, tmp_path)).getroot()
    froms = {(c.get("from"), c.get("fromLane")) for c in root.iter("connection")}
    assert ("merge", str(spec.accel_lane)) not in froms
    assert ("merge", str(spec.av_lane)) in froms and ("ramp", "0") in froms
