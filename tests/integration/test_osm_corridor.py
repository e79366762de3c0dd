"""The plugin on a network from netconvert's real OSM importer (docs/PLUGIN.md, *Your OSM corridor*):
examples/osm_corridor/motorway.osm imported with --ramps.guess, its rightmost through lane made the
AV lane by an edge patch, then ``sumo-hov sites`` and ``sumo-hov corridor`` on it, the AV lane
traced from a lane whose ID begins with ``-``."""

import importlib.util
import json
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sumo_hov.cli import main

pytestmark = pytest.mark.sumo

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "osm_corridor" / "build.py"
AV_LANE = ["-31001_0", "31002#0-AddedOnRampEdge_1", "31002#0_0", "31002#0-AddedOffRampEdge_1", "31002#1_0",
           "31002#2-AddedOnRampEdge_1", "31002#2_0"]  # fmt: skip
"""What the import gives: the reversed way's edge, the ramps' added edges, way 31002 split at the ramps."""
SITES = ["31101", "31103"]
TYPES = ["--av-types", "cav", "--ramp-types", "cav_ramp"]


def _example():
    spec = importlib.util.spec_from_file_location("osm_corridor_build", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def osm_cfg(tmp_path_factory):
    return _example().build(tmp_path_factory.mktemp("osm_corridor"), end=300.0)


def test_the_osm_import_gives_an_av_lane_from_a_minus_id_and_a_site_at_each_on_ramp(osm_cfg, capsys):
    net = osm_cfg.parent / "motorway.net.xml"
    for how in (["--av-lane-from", "-31001_0"], ["--av-class", "custom1"]):
        assert main(["sites", str(net), *how, "--ramp-types", "cav_ramp", "--json"]) == 0
        found = json.loads(capsys.readouterr().out)
        assert found["av_lanes"] == AV_LANE and [site["name"] for site in found["sites"]] == SITES
        assert [site["accel_lanes"] for site in found["sites"]] == [["31002#0-AddedOnRampEdge_0"],
                                                                    ["31002#2-AddedOnRampEdge_0"]]  # fmt: skip


def test_corridor_on_the_osm_import_merges_at_every_site_and_loses_no_vehicle(osm_cfg, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["corridor", str(osm_cfg), "--av-lane-from", "-31001_0", "--av-class", "custom1", *TYPES,
            "--set", "v_max=36.11", "--duration", "300", "--no-emissions", "--out", str(out), "--json"]  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the ramps' speed-limit warnings
        assert main(args) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["av_lanes"] == AV_LANE and result["collisions"] == 0
    assert result["av_lane"]["negative_gaps"] == 0
    balance = result["balance"]
    assert balance["inserted"] == balance["arrived"] + balance["running"]
    assert balance["removed"] == 0 and balance["teleports"] == 0
    assert sorted(result["per_site"]) == SITES
    assert all(site["merges"] > 0 and site["failed_merges"] == 0 for site in result["per_site"].values())
    exiting = [t for t in ET.parse(out / "tripinfo.xml").getroot() if t.get("id", "").startswith("av_31102")]
    assert exiting and all(t.get("arrivalLane") == "31102_0" for t in exiting)  # off by the lane split
