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
    sites = motorway_run["per_site"].values()
    assert all(site["failed_merges"] == 0 and site["merges"] > 0 for site in sites)


def test_every_exiting_av_leaves_by_its_exit_without_a_lane_change(motorway_run):
    assert motorway_run["exiting_avs_arrived"] > 0
    assert motorway_run["left_by_their_exit"] == motorway_run["exiting_avs_arrived"]


@pytest.fixture(scope="module")
def motorway_net(tmp_path_factory):
    spec = mw.MotorwaySpec()
    return spec, mw.build(tmp_path_factory.mktemp("motorway_net"), spec)


@pytest.mark.parametrize("how", [["--av-lane-from", "-4711#0_0"], ["--av-class", "custom1"], ["--av-lanes", "@LIST"],
                                 ["--av-lanes", "LANES"], ["--av-lanes", "COMMAS"]])  # fmt: skip
def test_sites_finds_the_av_lane_from_one_lane_its_class_or_the_list_with_ids_as_typed(motorway_net, how, capsys):
    import json

    from sumo_hov.cli import main

    spec, net = motorway_net
    lanes = mw.av_lanes(spec)
    listed = net.parent / "av_lanes.txt"
    listed.write_text("\n".join(lanes))
    args = {"@LIST": [f"@{listed}"], "LANES": lanes, "COMMAS": [",".join(lanes)]}.get(how[1], [how[1]])
    assert main(["sites", str(net), how[0], *args, "--ramp-types", mw.RAMP_TYPE, "--json"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["av_lanes"] == lanes and [site["name"] for site in found["sites"]] == ["on0#0", "on1#0"]


@pytest.mark.parametrize("args, message", [(["--av-lane-from", "-4711#9_0"], "no lane '-4711#9_0'"),
                                           (["--av-lane-from", "-4711#0_1"], "not only 'custom1'"),
                                           (["--av-class", "custom2"], "admits only 'custom2'"),
                                           ([], "give the AV lane")])  # fmt: skip
def test_sites_refuses_an_av_lane_it_cannot_find_with_one_line_and_exit_2(motorway_net, args, message, capsys):
    from sumo_hov.cli import main

    assert main(["sites", str(motorway_net[1]), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def motorway_cfg(tmp_path_factory):
    from sumo_hov.model.params import ModelParams

    spec, folder = mw.MotorwaySpec(), tmp_path_factory.mktemp("motorway_cfg")
    mw.build(folder, spec)
    return mw.write_config(folder, spec, mw.MotorwayDemand(), ModelParams(v_max=mw.MOTORWAY_SPEED), 300.0)


CORRIDOR = ["--av-lane-from", "-4711#0_0", "--av-types", mw.AV_TYPE, "--ramp-types", mw.RAMP_TYPE,
            "--set", f"v_max={mw.MOTORWAY_SPEED}"]  # fmt: skip


def test_corridor_runs_a_sumocfg_it_did_not_write_end_to_end(motorway_cfg, tmp_path, capsys):
    import json

    from sumo_hov.cli import main

    out = tmp_path / "run"
    assert main(["corridor", str(motorway_cfg), *CORRIDOR, "--duration", "200", "--out", str(out), "--json",
                 "--fcd"]) == 0  # fmt: skip
    said = capsys.readouterr()
    result = json.loads(said.out)
    warned = [line for line in said.err.splitlines() if "speed limits bind" in line]  # the slow ramps
    assert warned and all(line.startswith("sumo-hov: warning: site ") for line in warned), said.err
    assert "SiteWarning" not in said.err and "warnings.warn" not in said.err  # one line each, no source
    assert json.loads((out / "result.json").read_text()) == result and (out / "events.csv").is_file()
    assert result["collisions"] == 0 and result["av_lane"]["negative_gaps"] == 0
    balance = result["balance"]
    assert balance["inserted"] == balance["arrived"] + balance["running"] and balance["removed"] == 0
    assert set(result["per_site"]) == {"on0#0", "on1#0"} and result["av_lane"]["merges"] > 0
    assert result["options_changed"]["step-method.ballistic"] == [None, "true"]
    assert {"cav", "car"} <= set(result["delays_by_type"])  # trips that ended: no ramp vehicle yet in 200 s
    by_class, by_type = result["delays_by_class"], result["delays_by_type"]
    assert set(by_class) == {"custom1", "passenger"}  # the AVs' class and the general traffic's
    assert by_class["passenger"]["trips"] == by_type["car"]["trips"]
    assert sum(row["trips"] for row in by_class.values()) == sum(row["trips"] for row in by_type.values())
    assert all(row["co2_kg"] > 0 and row["fuel_kg"] > 0 for row in by_class.values())  # SUMO's emissions device
    assert result["options_changed"]["device.emissions.probability"] == [None, "1"]
    assert main(["show", str(out), "--out", str(tmp_path / "pictures")]) == 0  # --fcd: the run folder shows
    assert list((tmp_path / "pictures").glob("*.png"))


def test_corridor_reads_its_outputs_where_the_configuration_sets_an_output_prefix(motorway_cfg, tmp_path):
    from sumo_hov.experiments.corridor import CorridorRun, read_sumocfg, run_corridor
    from sumo_hov.model.params import ModelParams

    prefix = '<output><output-prefix value="x_"/></output></configuration>'
    text = motorway_cfg.read_text().replace("</configuration>", prefix)
    cfg = motorway_cfg.parent / "prefixed.sumocfg"
    cfg.write_text(text)
    lanes = mw.av_lanes(mw.MotorwaySpec())
    run = CorridorRun(read_sumocfg(cfg), lambda net: lanes, (mw.AV_TYPE,), (mw.RAMP_TYPE,), duration=150.0,
                      params=ModelParams(v_max=mw.MOTORWAY_SPEED), emissions=False)  # fmt: skip
    result = run_corridor(run, tmp_path / "run")
    assert result["options_changed"]["output-prefix"] == ["x_", ""] and result["delays_by_type"]
    assert "co2_kg" not in result["delays_by_type"]["car"]  # without the emissions device


def test_a_ramp_vehicle_too_fast_to_stop_at_x_g_at_its_decel_is_held_harder_and_given_its_decel_back(motorway_cfg):
    """SUMO refuses a stop a vehicle cannot reach at its vType's decel (a failed run before):
    the hold gives it what it needs, up to its emergencyDecel, and a ControlError beyond."""
    from sumo_hov.control.policing import ControlError
    from sumo_hov.sumo.session import Session

    with Session(["-c", str(motorway_cfg), "--no-step-log", "true"]) as session:
        vehicle = session.api.vehicle
        vid = None
        while vid is None:
            session.step()
            fast = [v for v in vehicle.getIDList() if vehicle.getTypeID(v) == mw.RAMP_TYPE and vehicle.getSpeed(v) > 15]
            vid = fast[0] if fast else None
        lane, pos, speed = vehicle.getLaneID(vid), vehicle.getLanePosition(vid), vehicle.getSpeed(vid)
        decel = vehicle.getDecel(vid)
        with pytest.raises(ControlError, match="cannot stop at x_g"):
            session.stop_at(vid, lane, pos + 1.0)  # not even at emergencyDecel
        target = pos + 0.6 * speed**2 / (2 * decel)  # too close at decel, not at emergencyDecel
        session.stop_at(vid, lane, target)
        assert session.holds.count == 1 and vehicle.getDecel(vid) > decel
        for _ in range(200):
            session.step()
        assert vehicle.getSpeed(vid) == 0.0 and abs(vehicle.getLanePosition(vid) - target) < 1.0
        session.resume(vid)
        assert vehicle.getDecel(vid) == decel


@pytest.mark.parametrize("case, message", [("missing", "cannot read"), ("malformed", "not a SUMO configuration"),
                                           ("no-net", "names no net-file"), ("no-sites", "no merge sites"),
                                           ("vtype", "'nope'"), ("set", "model keys only")])  # fmt: skip
def test_corridor_refuses_bad_input_with_one_line_exit_2_and_nothing_written(motorway_cfg, tmp_path, case, message,
                                                                            capsys):  # fmt: skip
    from sumo_hov.cli import main

    cfg, args = motorway_cfg, list(CORRIDOR)
    if case in ("missing", "malformed", "no-net"):
        cfg = tmp_path / "bad.sumocfg"
        if case != "missing":
            cfg.write_text("<configuration><input>" if case == "malformed" else "<configuration/>")
    elif case == "no-sites":
        args[:2] = ["--av-lanes", "-4711#0_0"]
    elif case == "vtype":
        args[3] = "nope"
    else:
        args += ["--set", "demand.n_plat=3"]
    out = tmp_path / "out"
    assert main(["corridor", str(cfg), *args, "--duration", "50", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
