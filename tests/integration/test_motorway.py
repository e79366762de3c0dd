"""The plugin on a motorway built the way an OSM import is (issue: real motorways): exits fed by a
lane split, an AV lane whose lane index changes, an ordinary and a 40 km/h loop on-ramp, general
traffic. No collision, no vehicle removed, no teleport, every exiting AV leaves by its exit."""

import sys
import warnings
from pathlib import Path

import pytest

from sumo_hov.scenario import motorway as mw

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def motorway_run(tmp_path_factory):
    sys.path.insert(0, str(ROOT / "examples"))
    import run_motorway

    spec = mw.MotorwaySpec(on_speeds=(mw.RAMP_SPEED, mw.LOOP_SPEED))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the slow ramps' speed-limit warnings
        return run_motorway.run(tmp_path_factory.mktemp("motorway"), spec, 400.0)


def test_a_motorway_import_has_the_av_lane_and_sites_its_lane_index_changing():
    spec = mw.MotorwaySpec()
    lanes = mw.av_lanes(spec)
    assert lanes[:3] == ["-4711#0_0", "-4711#1-AddedOnRampEdge_1", "-4711#1_0"]
    assert "-4711#1-AddedOffRampEdge_1" in lanes


def test_nothing_collides_and_no_gap_is_negative_on_a_motorway_import(motorway_run):
    assert motorway_run["collisions"] == 0
    assert motorway_run["av_lane"]["negative_gaps"] == 0
    assert motorway_run["av_lane"]["min_gap_m"] > 0.0


def test_no_vehicle_is_removed_or_teleported_and_unmerged_ramp_vehicles_merge_late(motorway_run):
    balance = motorway_run["balance"]
    assert balance["removed"] == 0 and balance["teleports"] == 0
    assert balance["inserted"] == balance["arrived"] + balance["running"]
    sites = motorway_run["sites"].values()
    assert all(site["failed_merges"] == 0 and site["merges"] > 0 for site in sites)


def test_every_exiting_av_leaves_by_its_exit_without_a_lane_change(motorway_run):
    assert motorway_run["exiting_avs_arrived"] > 0
    assert motorway_run["left_by_their_exit"] == motorway_run["exiting_avs_arrived"]
