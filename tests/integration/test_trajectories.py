"""Trajectories (run --fcd) and the pictures drawn from them (sumo-hov show): the results stay
identical with the option on, the tables hold what docs/PICTURES.md says, and each picture
shows what its data say (marks = events, lines monotone in x, S_a and S_b as at the merge)."""

import contextlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers import comparable

from sumo_hov.analysis import pictures, trajectories
from sumo_hov.analysis.drawing import plt
from sumo_hov.analysis.merges import disturbances, merge_window, site_events
from sumo_hov.analysis.queue_picture import queue_picture
from sumo_hov.analysis.time_space import time_space
from sumo_hov.analysis.trajectory_files import FCD_ATTRIBUTES, FCD_PERIOD, plugin_fcd_options, write_trajectories
from sumo_hov.cli.app import main
from sumo_hov.control.trace import RULES
from sumo_hov.experiments.runner import run_scenario
from sumo_hov.files import RunFolder
from sumo_hov.scenario import corridors
from sumo_hov.scenario.config import Scenario

SCENARIO = Scenario().with_values({"duration": 300.0, "seed": 4, "t_v": 0.0})
"""Short, with merges that disturb b (T_v = 0 merges into small gaps)."""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same scenario without and with --fcd: (result, folder) of each."""
    base = tmp_path_factory.mktemp("trajectories")
    plain = run_scenario(SCENARIO, base / "plain")
    fcd = run_scenario(SCENARIO, base / "fcd", fcd=True)
    return (plain, base / "plain"), (fcd, base / "fcd")


@pytest.fixture(scope="module")
def drawn(runs, tmp_path_factory):
    (_, folder) = runs[1]
    out = tmp_path_factory.mktemp("pictures")
    return trajectories.load(folder), pictures.draw_run(folder, out), out


def test_fcd_changes_no_result_and_no_event(runs):
    (plain, a), (fcd, b) = runs
    assert comparable(plain) == comparable(fcd)
    assert (a / RunFolder.EVENTS).read_bytes() == (b / RunFolder.EVENTS).read_bytes()
    assert not (a / RunFolder.FCD).exists() and not (a / RunFolder.TRACE).exists()


def test_the_fcd_holds_the_merge_area_and_the_ramp_only_with_the_chosen_attributes(runs):
    folder = runs[1][1]
    raw = pd.read_parquet(folder / RunFolder.FCD)
    assert set(raw.columns) == {"timestep_time", "vehicle_id"} | {f"vehicle_{a}" for a in FCD_ATTRIBUTES}
    assert np.allclose(np.diff(np.unique(raw["timestep_time"])), FCD_PERIOD)
    assert {lane.rpartition("_")[0] for lane in raw["vehicle_lane"]} <= {"up", "merge", "ramp"}
    assert raw["vehicle_lane"].str.startswith("down").sum() == 0 and (raw["vehicle_lane"] == "merge_3").any()
    assert (folder / RunFolder.FCD_EDGES).read_text().split() == ["edge:up", "edge:merge", "edge:ramp"]


def test_the_trace_is_on_the_fcds_clock_and_positions_inside_the_window(drawn):
    traj = drawn[0]
    tr = traj.trace
    assert set(tr["rule"]) <= set(RULES)
    assert tr["x"].between(-1000.0, 500.0).all()
    joined = tr.merge(traj.fcd, on=["time", "vehicle", "site"], suffixes=("", "_fcd"))
    periods = (tr["time"] - traj.step_length) / FCD_PERIOD
    sampled = np.isclose(periods, np.round(periods), atol=1e-6)
    assert len(joined) == sampled.sum() > 100  # every row at a sample of SUMO's FCD is there
    assert np.allclose(joined["x"], joined["x_fcd"], atol=1e-5)  # SUMO writes 6 decimals
    assert np.allclose(joined["v"], joined["speed"], atol=1e-5)
    p = traj.params
    assert (tr["a_des"].dropna() <= p.a_max).all() and (tr["a_des"].dropna() >= -p.brake_factor * p.d_max).all()


def test_every_step_of_an_av_is_rebuilt_from_the_trace_and_the_fcd_samples(drawn):
    """Between its trace rows an AV cruises at v_max: the rebuilt speed is v_max there, x runs
    on at v_max per step, and at the FCD's samples x is SUMO's."""
    traj = drawn[0]
    p, dt = traj.params, traj.step_length
    vehicles = traj.trace.loc[traj.trace["vehicle"].str.startswith("av"), "vehicle"].unique()[:15]
    for vid in vehicles:
        st = trajectories.states(traj, "ramp", vid)
        assert np.allclose(np.diff(st["time"]), dt)
        cruising = st[~st["traced"]]
        assert (cruising["speed"] == p.v_max).all() and (cruising["a"] == 0.0).all()
        assert set(cruising["rule"]) <= {"acc"}
        steps = np.diff(st["x"].to_numpy())[~st["traced"].to_numpy()[1:]]
        assert np.allclose(steps, p.v_max * dt, atol=1e-5)
        fcd = traj.fcd[(traj.fcd["vehicle"] == vid)].merge(st, on="time", suffixes=("", "_rebuilt"))
        assert len(fcd) > 10 and np.allclose(fcd["x"], fcd["x_rebuilt"], atol=1e-5)


def test_every_merge_is_the_gate_rule_in_the_trace_and_every_appendix_a_braking_is_there(drawn):
    traj = drawn[0]
    tr, ev = traj.trace.set_index(["time", "vehicle"]), traj.events
    merges = ev[ev["event"] == "merge"]
    assert len(merges) >= 10
    assert all(tr.loc[(t, m), "rule"] == "merge" for t, m in zip(merges["time"], merges["vehicle"], strict=True))
    starts = ev[ev["event"] == "appendix_a_start"]
    assert len(starts) >= 1
    braking = traj.trace[traj.trace["rule"] == "appendix_a"]
    assert set(starts["vehicle"]) <= set(braking["vehicle"])


def test_the_time_space_diagram_marks_every_event_and_each_line_runs_forward(drawn):
    traj, out, folder = drawn
    ts = out["sites"]["ramp"]["time_space"]
    ev = traj.events
    for kind in ("release", "merge", "failed", "appendix_a_start", "appendix_a_end"):
        assert len(ts["marks"][kind]) == (ev["event"] == kind).sum(), kind
    assert np.allclose(ts["marks"]["merge"], ev.loc[ev["event"] == "merge", ["time", "x"]].to_numpy())
    assert len(ts["lines"]) > 50
    for t, x, v in [*ts["lines"].values(), *ts["ramp_paths"].values()]:
        assert np.all(np.diff(t) > 0) and np.all(np.diff(x) >= -1e-9) and np.all(v >= 0)
    # every ramp vehicle released is drawn from x_g, every step it was on the ramp
    released = set(ev.loc[ev["event"] == "release", "vehicle"])
    assert released <= set(ts["ramp_paths"])
    assert all(ts["ramp_paths"][m][1][0] == pytest.approx(-150.0, abs=1e-6) for m in released)
    # a part of the run: the events in it, the lines cut to it
    part = time_space(traj, "ramp", plt.figure().add_subplot(), (100.0, 200.0))
    inside = ev[(ev["time"] >= 100.0) & (ev["time"] <= 200.0)]
    assert len(part["marks"]["merge"]) == (inside["event"] == "merge").sum() > 0
    assert all(t.min() >= 100.0 and t.max() <= 200.0 for t, _, _ in part["lines"].values())
    names = {p.name for p in out["files"]["ramp"]}
    assert names == {f"{kind}-ramp.{ext}" for kind in ("time_space", "merge", "queue") for ext in ("png", "svg")}
    assert all((folder / name).stat().st_size > 10_000 for name in names)


def test_the_merge_picture_is_the_largest_disturbance_and_its_gate_as_at_the_merge(drawn):
    traj, out, _ = drawn
    mp = out["sites"]["ramp"]["merge"]
    window = mp["window"]
    merges = site_events(traj, "ramp", "merge")
    assert window["m"] == merges.loc[window["index"], "vehicle"]
    drops = disturbances(traj, "ramp")
    assert window["disturbance"] == drops.max() > 0.5
    # S_a and S_b from the FCD at the merge step are what the controller decided on
    at_merge = mp["gaps"].set_index("time").loc[window["time"]]
    assert at_merge["s_a"] == pytest.approx(window["s_a"], abs=1e-3)
    assert at_merge["s_b"] == pytest.approx(window["s_b"], abs=1e-3)
    assert window["s_a"] >= 0 and window["s_b"] >= 0
    m_rules = [rule for _, _, rule in mp["rules"]["m"]]
    assert m_rules[:2] == ["hold", "approach"] or m_rules[0] == "approach"
    assert "merge" in m_rules
    b = mp["states"]["b"]
    assert b["speed"].min() == pytest.approx(traj.params.v_max - window["disturbance"])
    # --merge N draws that one
    other = merge_window(traj, "ramp", 0)
    assert other["index"] == 0 and other["m"] == merges.loc[0, "vehicle"]
    with pytest.raises(IndexError):
        merge_window(traj, "ramp", len(merges))


def test_the_queue_picture_gives_the_head_of_queue_waits_of_the_result(runs, drawn):
    result = runs[1][0]
    qp = drawn[1]["sites"]["ramp"]["queue"]
    waits = qp["waits_at_release"]
    assert len(waits) == (drawn[0].events["event"] == "release").sum() >= result["merges"]
    assert waits["wait"].mean() == pytest.approx(result["mean_wait_s"], abs=1e-9)
    assert qp["queue"] == "unlimited" and qp["length"] is None


def test_a_finite_ramp_demand_has_a_queue_length_whose_mean_is_the_results(tmp_path):
    scenario = SCENARIO.with_values({"ramp_veh_per_h": 500.0, "duration": 200.0})
    result = run_scenario(scenario, tmp_path / "run", fcd=True)
    qp = queue_picture(trajectories.load(tmp_path / "run"), "ramp", plt.figure())
    assert qp["queue"] == "managed"
    assert qp["length"]["length"].mean() == pytest.approx(result["mean_queue_length"], rel=1e-12)
    assert qp["length"]["length"].max() == result["max_queue_length"]


def test_show_refuses_a_folder_without_trajectories_with_exit_2_and_one_line(runs, tmp_path, capsys):
    plain = runs[0][1]
    assert main(["show", str(plain)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--fcd" in err
    assert main(["show", str(tmp_path)]) == 2
    assert "not a run folder" in capsys.readouterr().err
    assert main(["show", str(runs[1][1]), "--merge", "999", "--out", str(tmp_path / "p")]) == 2
    assert "merges" in capsys.readouterr().err
    assert not (tmp_path / "p").exists()  # nothing written
    assert main(["show", str(runs[1][1]), "--site", "nowhere", "--out", str(tmp_path / "p")]) == 2
    assert "ramp" in capsys.readouterr().err
    (runs[1][1] / RunFolder.INCOMPLETE).write_text("started\n")
    try:
        assert main(["show", str(runs[1][1])]) == 2
        assert "incomplete" in capsys.readouterr().err
    finally:
        (runs[1][1] / RunFolder.INCOMPLETE).unlink()


def test_show_draws_every_site_of_a_plugin_corridor_from_its_trajectories(tmp_path):
    import libsumo

    from sumo_hov.plugin import attach

    spec = corridors.CorridorSpec(ramps=2, ramp_spacing=1500.0, general_lanes=0)
    corridors.build(tmp_path, spec)
    corridors.write_routes(tmp_path, spec, 250.0, ramp_veh_h=400.0, general_veh_h=0.0)
    av_lanes, specs = corridors.lane_ids(spec)["av_lanes"], corridors.site_specs(spec)
    net = next(tmp_path.glob("*.net.xml"))
    fcd = plugin_fcd_options(tmp_path, net, av_lanes, specs)
    libsumo.start(["sumo", *corridors.sumo_args(tmp_path, 250.0), *fcd])
    try:
        ctrl = attach(libsumo, av_lanes, specs, av_types=("cav",))
        ctrl.record_trajectories()
        while libsumo.simulation.getTime() < 250.0 - 1e-9:
            libsumo.simulationStep()
            ctrl.step()
    finally:
        with contextlib.suppress(Exception):
            libsumo.close()
    write_trajectories(tmp_path, ctrl)
    sites = json.loads((tmp_path / RunFolder.SITES).read_text())["sites"]
    assert [s["name"] for s in sites] == ["r0", "r1"] and all(s["queue"] == "demand" for s in sites)
    out = pictures.draw_run(tmp_path, tmp_path / "pictures")
    assert set(out["sites"]) == {"r0", "r1"}
    metrics = ctrl.site_metrics(250.0)
    for name, data in out["sites"].items():
        marks = data["time_space"]["marks"]
        assert len(marks["merge"]) == metrics[name]["merges"] >= 3
        assert len(marks["release"]) == metrics[name]["releases"]
        assert data["merge"]["window"]["site"] == name
        assert data["queue"]["queue"] == "demand" and len(data["queue"]["length"]) > 0
        assert data["queue"]["waits_at_release"]["wait"].mean() == pytest.approx(metrics[name]["mean_wait_s"])
        assert len(out["files"][name]) == 6
    assert Path(tmp_path / "pictures" / "merge-r1.svg").exists()


def test_show_refuses_a_run_whose_trajectory_file_is_cut_short_with_exit_2_one_line_and_nothing_written(
    runs, tmp_path, capsys
):
    import shutil

    damaged = tmp_path / "run"
    shutil.copytree(runs[1][1], damaged)
    trace = damaged / RunFolder.TRACE
    trace.write_bytes(trace.read_bytes()[: trace.stat().st_size // 2])
    assert main(["show", str(damaged), "--out", str(tmp_path / "pics")]) == 2
    err = capsys.readouterr().err
    assert "cannot be read" in err and err.count("\n") == 1
    assert not (tmp_path / "pics").exists()
