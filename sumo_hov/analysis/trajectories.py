"""A run's trajectories read back: SUMO's FCD and the controller's trace in each site's x.

:func:`load` reads the files :mod:`sumo_hov.analysis.trajectory_files` wrote into a run
folder (``fcd.parquet``, ``trace.parquet``, ``queue.parquet``, ``sites.json``, ``events.csv``)
as :class:`Trajectories`; :func:`states` rebuilds one vehicle at every step from the two
tables. A run without the controller (``sumo-hov compare``'s SUMO cases) has the FCD alone and
its events found there (:func:`sumo_hov.analysis.fcd_events.fcd_events`).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sumo_hov.analysis.events import read_events
from sumo_hov.analysis.fcd_events import fcd_events
from sumo_hov.analysis.trajectory_files import TRACE_KINDS
from sumo_hov.control.trace import COLUMNS
from sumo_hov.files import RunFolder
from sumo_hov.model.params import ModelParams


class NoTrajectoriesError(ValueError):
    """A folder is not a run folder, or it holds no trajectories (run it with ``--fcd``)."""


@dataclass(frozen=True)
class Trajectories:
    """The tables of one run folder, read in each site's x.

    ``fcd``: time, vehicle, speed, site, x, where (``av`` on the AV lane, ``ramp`` on the
    site's ramp or acceleration lane), lane; one row per (FCD sample, vehicle, site) inside
    that site's window. ``trace``: :data:`sumo_hov.control.trace.COLUMNS`. ``queue``:
    time, site, length. ``events``: events.csv. ``sites``: sites.json's list; ``params``: the
    run's ModelParams.
    """

    fcd: Any
    trace: Any
    queue: Any
    events: Any
    sites: list[dict[str, Any]]
    params: Any
    step_length: float
    fcd_period: float
    controller: bool = True
    """False: a run of SUMO's own merging (no trace; the events are :func:`fcd_events`)."""

    def site(self, name: str) -> dict[str, Any]:
        for site in self.sites:
            if site["name"] == name:
                return site
        raise KeyError(name)


def check_folder(folder: Path) -> RunFolder:
    """The run folder, if it holds what ``show`` draws from; else NoTrajectoriesError."""
    run = RunFolder(Path(folder))
    if not run.path.is_dir():
        raise NoTrajectoriesError(f"{run.path}: no such folder")
    if (run / run.INCOMPLETE).exists():
        raise NoTrajectoriesError(f"{run.path}: incomplete run (see its {run.INCOMPLETE} file)")
    if _without_controller(run):
        if not (run / run.FCD).exists():
            raise NoTrajectoriesError(f"{run.path}: no {run.FCD}: run it with sumo-hov compare --keep-runs --fcd")
        return run
    if _sumo_case(run):
        raise NoTrajectoriesError(f"{run.path}: a SUMO case without trajectories: compare --keep-runs --fcd")
    if not (run / run.EVENTS).exists():
        raise NoTrajectoriesError(f"{run.path}: not a run folder (no {run.EVENTS})")
    for name in (run.FCD, run.TRACE, run.SITES):
        if not (run / name).exists():
            raise NoTrajectoriesError(f"{run.path}: no {name}: run it with sumo-hov run --fcd")
    return run


def _sumo_case(run: RunFolder) -> bool:
    """A run folder of SUMO's own merging (``sumo-hov compare``: its result row has kind sumo)."""
    try:
        return json.loads((run / run.RESULT).read_text(encoding="utf-8")).get("kind") == "sumo"
    except (OSError, ValueError, AttributeError):
        return False


def _without_controller(run: RunFolder) -> bool:
    if not (run / run.SITES).exists():
        return False
    return _sumo_only(json.loads((run / run.SITES).read_text(encoding="utf-8")))


def _sumo_only(record: dict[str, Any]) -> bool:
    """Whether sites.json is that of a run without the controller (``write_sumo_sites``)."""
    return record.get("controller", True) is False


def _fcd_in_sites(raw, sites: list[dict[str, Any]], step_length: float):
    """SUMO's FCD rows placed in each site's x (rows on lanes no site knows are dropped), on
    the controller's clock: SUMO labels the state at the end of a step with the step's start,
    the controller (and events.csv) with its end, so one step is added."""
    import pandas as pd

    raw = raw.rename(columns=lambda c: c.removeprefix("timestep_").removeprefix("vehicle_")).rename(
        columns={"id": "vehicle"}
    )
    raw["time"] = (raw["time"] + step_length).round(6)
    frames = []
    for site in sites:
        s_hi = math.inf if site["s_hi"] is None else site["s_hi"]
        av = raw["lane"].map(site["av_lanes"])
        s = raw["pos"] + av
        on_av = av.notna() & (s >= site["s_lo"]) & (s <= s_hi)
        ramp = raw["lane"].map(site["ramp_lanes"])
        on_ramp = ramp.notna() & ~on_av
        x = np.where(on_av, s - site["s0"], raw["pos"] + ramp)
        frame = raw.assign(site=site["name"], x=x, where=np.where(on_av, "av", "ramp"))[on_av | on_ramp]
        frames.append(frame)
    cols = ["time", "vehicle", "speed", "site", "x", "where", "lane"]
    out = pd.concat(frames, ignore_index=True) if frames else raw.iloc[:0]
    return out[cols].sort_values(["site", "vehicle", "time"], kind="stable").reset_index(drop=True)


def load(folder: Path) -> Trajectories:
    """Read a run folder's trajectories (:func:`check_folder` first); a file that cannot be read
    back (cut short, damaged) is a :class:`NoTrajectoriesError` naming it."""
    import pyarrow

    try:
        return _load(folder)
    except NoTrajectoriesError:
        raise
    except (pyarrow.ArrowException, OSError, ValueError, KeyError) as err:
        reason = f"{type(err).__name__}: {str(err).splitlines()[0][:120] if str(err) else 'damaged'}"
        raise NoTrajectoriesError(f"{folder}: its trajectory files cannot be read ({reason})") from None


def _load(folder: Path) -> Trajectories:
    import pandas as pd

    run = check_folder(folder)
    record = json.loads((run / run.SITES).read_text(encoding="utf-8"))
    sites, step_length, fcd_period = record["sites"], record["step_length"], record["fcd_period"]
    fcd = _fcd_in_sites(pd.read_parquet(run / run.FCD), sites, step_length)
    params = ModelParams(**record["model"])
    if _sumo_only(record):
        trace = pd.DataFrame({name: pd.Series(dtype="float64" if TRACE_KINDS[name] == "float" else "object")
                              for name in COLUMNS})  # fmt: skip
        events = fcd_events(fcd, params, step_length)
        return Trajectories(fcd, trace, None, events, sites, params, step_length, fcd_period, controller=False)
    trace = pd.read_parquet(run / run.TRACE)
    trace["time"] = trace["time"].round(6)
    queue = pd.read_parquet(run / run.QUEUE) if (run / run.QUEUE).exists() else None
    events = read_events(run / run.EVENTS)
    if events.empty and "site" not in events:
        events = pd.DataFrame(columns=["time", "site", "event", "vehicle", "x"])
    return Trajectories(fcd, trace, queue, events, sites, params, step_length, fcd_period)


STATE_COLUMNS = ("time", "x", "speed", "acceleration", "a", "a_des", "rule", "traced")


def states(traj: Trajectories, site: str, vid: str, t0: float = -math.inf, t1: float = math.inf):
    """One vehicle at every step it was inside a site's window, in [t0, t1]: time, x [m],
    speed [m/s], acceleration [m/s^2] (SUMO's: the speed change over the step before, over
    the step length), a, a_des, rule, traced.

    Where the controller computed the vehicle (``traced``), x and speed are its trace rows;
    in between they are interpolated linearly between the trace rows and the FCD samples.
    That is exact for an AV on the AV lane, which is not computed only while it cruises at
    v_max (a = 0, rule ``acc``); it is an interpolation of the 1 s samples for a ramp vehicle
    SUMO drives to x_g (the user's demand; rule ``sumo``).
    """
    import pandas as pd

    dt = traj.step_length
    f = traj.fcd[(traj.fcd["site"] == site) & (traj.fcd["vehicle"] == vid)]
    if not traj.controller:
        return _within(_sumo_states(f, dt), t0, t1)
    tr = traj.trace[(traj.trace["site"] == site) & (traj.trace["vehicle"] == vid)]
    samples = pd.concat([tr[["time", "x", "v"]].rename(columns={"v": "speed"}), f[["time", "x", "speed"]]])
    samples = samples.drop_duplicates("time").sort_values("time")  # a trace row first
    if samples.empty:
        return pd.DataFrame(columns=list(STATE_COLUMNS))
    first, last = float(samples["time"].iloc[0]), float(samples["time"].iloc[-1])
    grid = np.round(first + dt * np.arange(round((last - first) / dt) + 1), 6)
    out = pd.DataFrame({"time": grid})
    out["x"] = np.interp(grid, samples["time"], samples["x"])
    out["speed"] = np.interp(grid, samples["time"], samples["speed"])
    out["acceleration"] = np.r_[np.nan, np.diff(out["speed"].to_numpy()) / dt]
    out = out.merge(tr[["time", "a", "a_des", "rule"]], on="time", how="left")
    out["traced"] = out["rule"].notna()
    where = pd.merge_asof(out[["time"]], f[["time", "where"]].sort_values("time"), on="time", direction="nearest")
    settled = ~out["traced"] & (where["where"].to_numpy() == "av")
    out.loc[settled, "a"] = 0.0
    out["rule"] = out["rule"].where(~settled, "acc").fillna("sumo")
    return _within(out, t0, t1)


def _sumo_states(f, dt: float):
    """:func:`states` of a run of SUMO's own merging: the FCD alone, no controller state, no rule."""
    out = f[["time", "x", "speed"]].reset_index(drop=True)
    step, dv = np.diff(out["time"].to_numpy()), np.diff(out["speed"].to_numpy())
    out["acceleration"] = np.r_[np.nan, np.where(np.isclose(step, dt), dv / dt, np.nan)]
    out["a"], out["a_des"], out["rule"], out["traced"] = np.nan, np.nan, "sumo", False
    return out


def _within(rows, t0: float, t1: float):
    """The rows with time in [t0, t1] (to 1e-9 s), numbered from 0."""
    return rows[(rows["time"] >= t0 - 1e-9) & (rows["time"] <= t1 + 1e-9)].reset_index(drop=True)
