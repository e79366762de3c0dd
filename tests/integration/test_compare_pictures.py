"""Pictures of the kept runs of `sumo-hov compare --keep-runs --fcd`: a sumo-hov case gets the
files of `run --fcd`; a SUMO case (no controller) gets SUMO's FCD of the window at every step,
from which `show` finds the lane changes, a and b, and computes S_a, S_b of Eq. (4)."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sumo_hov.analysis import pictures, trajectories
from sumo_hov.analysis.merges import disturbances, site_events
from sumo_hov.analysis.trajectory_files import FCD_ATTRIBUTES
from sumo_hov.experiments import compare
from sumo_hov.experiments.runner import run_scenario
from sumo_hov.files import RunFolder
from sumo_hov.scenario.config import Scenario
from sumo_hov.scenario.network import NetworkSpec, merge_site

BASE = Scenario().with_values({"duration": 150.0})


@pytest.fixture(scope="module")
def kept(tmp_path_factory):
    """The kept runs of sumo_krauss and hov_tv2.5 of a 150 s, 1-seed comparison: case -> (spec, row)."""
    out = tmp_path_factory.mktemp("compare_pictures")
    comparison = compare.Comparison(BASE, 1, grid=(2.5,), sumo=("sumo_krauss",), keep_runs=True, fcd=True)
    specs = {s["row"]["case"]: s for s in comparison.specs(out)}
    return {case: (specs[case], compare.run_case(specs[case])) for case in ("sumo_krauss", "hov_tv2.5")}


@pytest.fixture(scope="module")
def sumo_drawn(kept, tmp_path_factory):
    folder = kept["sumo_krauss"][0]["out"]
    out = tmp_path_factory.mktemp("sumo_pictures")
    return trajectories.load(folder), pictures.draw_run(folder, out), folder


def _raw(folder) -> pd.DataFrame:
    return pd.read_parquet(Path(folder) / RunFolder.FCD)


def _id(value):
    return value if isinstance(value, str) else None


def test_a_sumo_case_has_the_fcd_of_the_window_at_every_step_and_no_controller(kept):
    spec, _ = kept["sumo_krauss"]
    run = RunFolder(Path(spec["out"]))
    raw = _raw(spec["out"])
    assert set(raw.columns) == {"timestep_time", "vehicle_id"} | {f"vehicle_{a}" for a in FCD_ATTRIBUTES}
    assert np.allclose(np.diff(np.unique(raw["timestep_time"])), BASE.run.step_length)
    assert set(raw["vehicle_lane"].str.rpartition("_")[0]) == {"up", "merge", "ramp"}
    assert (run / run.FCD_EDGES).read_text().split() == ["edge:up", "edge:merge", "edge:ramp"]
    record = json.loads((run / run.SITES).read_text())
    assert record["controller"] is False and record["fcd_period"] == BASE.run.step_length
    assert not (run / run.TRACE).exists() and not (run / "fcd.xml").exists()


def test_a_sumo_hov_case_has_the_files_of_run_fcd_and_the_same_trace(kept, tmp_path):
    spec, row = kept["hov_tv2.5"]
    run = RunFolder(Path(spec["out"]))
    for name in (run.FCD, run.TRACE, run.QUEUE, run.SITES, run.EVENTS, run.FCD_EDGES):
        assert (run / name).exists(), name
    alone = run_scenario(compare.scenario_from_mapping(spec["scenario"]), tmp_path / "run", fcd=True)
    assert alone["merges"] == row["hov_merges"] == row["merges"] > 0
    pd.testing.assert_frame_equal(pd.read_parquet(run / run.TRACE), pd.read_parquet(tmp_path / "run" / run.TRACE))
    pd.testing.assert_frame_equal(_raw(run.path), _raw(tmp_path / "run"))
    drawn = pictures.draw_run(run.path, tmp_path / "pictures")
    assert {p.stem for p in drawn["files"]["ramp"]} == {"time_space-ramp", "merge-ramp", "queue-ramp"}


def test_the_merges_found_in_the_fcd_are_the_lane_changes_the_accounting_counted(kept, sumo_drawn):
    """Every merge event: m on a ramp lane one step, on the AV lane the next; a and b its
    nearest AV-lane neighbours then; as many as the observe-only accounting counted."""
    traj, _, folder = sumo_drawn
    _, row = kept["sumo_krauss"]
    raw = _raw(folder)
    raw["time"] = (raw["timestep_time"] + BASE.run.step_length).round(6)
    lane = raw.set_index(["vehicle_id", "time"])["vehicle_lane"]
    site = merge_site(NetworkSpec(BASE.geometry))
    (accel,) = site.accel_lanes
    av_lane = raw[raw["vehicle_lane"].isin(site.av_lanes)]
    merges = traj.events[traj.events["event"] == "merge"]
    assert len(merges) == row["merges"] > 10
    dt = BASE.run.step_length
    for _, ev in merges.iterrows():
        assert lane[(ev["vehicle"], ev["time"])] == f"merge_{site.accel_lanes[accel]}" in site.av_lanes
        assert lane[(ev["vehicle"], round(ev["time"] - dt, 6))] == accel
        now = av_lane[av_lane["time"] == ev["time"]]
        x = now["vehicle_pos"] + now["vehicle_lane"].map(site.av_lanes)
        ahead, behind = now[x > ev["x"]], now[(x < ev["x"]) & (now["vehicle_id"] != ev["vehicle"])]
        assert _id(ev["a"]) == (ahead.loc[x[ahead.index].idxmin(), "vehicle_id"] if len(ahead) else None)
        assert _id(ev["b"]) == (behind.loc[x[behind.index].idxmax(), "vehicle_id"] if len(behind) else None)


def test_the_sumo_merge_picture_is_the_largest_drop_of_b_with_eq4_on_the_fcd(sumo_drawn):
    traj, drawn, _ = sumo_drawn
    mp = drawn["sites"]["ramp"]["merge"]
    w = mp["window"]
    merges = site_events(traj, "ramp", "merge")
    assert w["m"] == merges.loc[w["index"], "vehicle"]
    # m is the vehicle that changed lanes at that time in the FCD
    m = traj.fcd[(traj.fcd["vehicle"] == w["m"])].set_index("time")["where"]
    assert m.loc[w["time"]] == "av" and m.loc[round(w["time"] - traj.step_length, 6)] == "ramp"
    # the largest drop of b's speed on the AV lane, from m's insertion at x_g to 20 s after
    f = traj.fcd
    ev = traj.events
    inserted = float(ev[(ev["event"] == "inserted") & (ev["vehicle"] == w["m"])]["time"].iloc[0])
    b = f[(f["vehicle"] == w["b"]) & (f["where"] == "av") & f["time"].between(inserted, w["time"] + 20.0)]
    assert w["release"] == inserted and w["disturbance"] == pytest.approx(traj.params.v_max - b["speed"].min())
    assert w["disturbance"] == pytest.approx(disturbances(traj, "ramp").max())
    # S_a, S_b of Eq. (4) on the FCD values at the lane change
    p = traj.params
    at = f[f["time"] == w["time"]].set_index("vehicle")
    xa, va, xm, vm, xb, vb = (at.loc[w[r], c] for r in ("a", "m", "b") for c in ("x", "speed"))
    d = p.vehicle_length + p.min_gap
    assert w["s_a"] == pytest.approx(xa - xm - d - p.h * vm + p.t_v * (va - vm), abs=1e-9)
    assert w["s_b"] == pytest.approx(xm - xb - d - p.h * vb + p.t_v * (vm - vb), abs=1e-9)
    gaps = mp["gaps"].set_index("time")
    assert gaps.loc[w["time"], "s_a"] == pytest.approx(w["s_a"])
    assert gaps.loc[w["time"], "s_b"] == pytest.approx(w["s_b"])
    # SUMO's acceleration is the speed change over the step; no controller state, no rule
    st = mp["states"]["b"]
    assert np.allclose(st["acceleration"].iloc[1:], np.diff(st["speed"]) / traj.step_length, equal_nan=True)
    assert st["a"].isna().all() and st["a_des"].isna().all() and mp["rules"] == {}


def test_the_sumo_time_space_diagram_runs_forward_and_marks_every_merge(sumo_drawn):
    traj, drawn, _ = sumo_drawn
    ts = drawn["sites"]["ramp"]["time_space"]
    assert len(ts["lines"]) > 20 and len(ts["ramp_paths"]) > 10
    for t, x, v in [*ts["lines"].values(), *ts["ramp_paths"].values()]:
        assert np.all(np.diff(t) > 0) and np.all(np.diff(x) >= -1e-9) and np.all(v >= 0)
    merges = traj.events[traj.events["event"] == "merge"]
    assert np.allclose(ts["marks"]["merge"], merges[["time", "x"]].to_numpy())
    # every ramp path starts at x_g, where SUMO inserted the vehicle
    assert all(x[0] == pytest.approx(BASE.geometry.hold_x, abs=1e-6) for _, x, _ in ts["ramp_paths"].values())
    assert {p.stem for p in drawn["files"]["ramp"]} == {"time_space-ramp", "merge-ramp"}  # no controller queue


def test_show_refuses_a_sumo_case_without_its_fcd_with_exit_2_and_one_line(kept, tmp_path, capsys):
    import shutil

    from sumo_hov.cli.app import main

    spec, _ = kept["sumo_krauss"]
    bare = tmp_path / "bare"
    shutil.copytree(spec["out"], bare, ignore=shutil.ignore_patterns("fcd.parquet", "sites.json"))
    assert main(["show", str(bare), "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "SUMO case" in err and "--keep-runs --fcd" in err
    (bare / "sites.json").write_text((Path(spec["out"]) / "sites.json").read_text())
    assert main(["show", str(bare), "--out", str(tmp_path / "p")]) == 2
    assert "no fcd.parquet" in capsys.readouterr().err
    assert not (tmp_path / "p").exists()
