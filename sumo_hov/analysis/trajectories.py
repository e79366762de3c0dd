"""Trajectories of one run: SUMO's floating-car data and the controller's states, as Parquet.

With ``sumo-hov run --fcd`` (or :func:`fcd_options` and
:meth:`sumo_hov.control.controller.HovController.record_trajectories` on a corridor of your own) a
run folder gets three more files (:class:`sumo_hov.files.RunFolder`):

- ``fcd.parquet``: SUMO's FCD (``--fcd-output`` ending in ``.parquet``, zstd-compressed),
  once a second (``--device.fcd.period``, :data:`FCD_PERIOD`), restricted by SUMO's
  ``--fcd-output.filter-edges.input-file`` to the edges of each site's window
  (``fcd_edges.txt``) and by ``--fcd-output.attributes`` to time, id, speed, lane and lane
  position;
- ``trace.parquet``: the controller's rows (:mod:`sumo_hov.control.trace`) in the same
  windows, every step, for every vehicle it computed (x, v, a, a^d, rule);
- ``sites.json``: each site's x_g, L, s0, lane offsets and window, so both tables can be read
  in the site's x.

A site's window is the AV-lane lanes that overlap its stretch from x_g to x = L, whole
(SUMO filters by edge), and all of its ramp lanes (the acceleration lane included). On the
generated network that is the edges ``up`` (x from -upstream_length to 0), ``merge`` (0 to
L) and ``ramp``; the downstream edge is left out.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sumo_hov.control.trace import COLUMNS, Trace, Window, window_lanes, window_of
from sumo_hov.files import RunFolder, atomic_write
from sumo_hov.model.params import ModelParams
from sumo_hov.scenario.ids import RAMP_PREFIX

FCD_ATTRIBUTES = ("speed", "lane", "pos")
"""What SUMO writes of each vehicle (besides time and id, which it always writes)."""
FCD_PERIOD = 1.0
"""[s] SUMO's FCD sampling: every step made a run much dearer (docs/PERFORMANCE.md); the trace
has every step of each vehicle the controller computed, and the others cruise at v_max, so
:func:`states` rebuilds every AV's x and v at every step from the two."""


def _edge(lane: str) -> str:
    return lane.rpartition("_")[0]


def window_edges(sites) -> list[str]:
    """The edges FCD records: each site's window (:func:`sumo_hov.control.trace.window_lanes`)
    and its ramp lanes' edges, junction internal edges included, in first-seen order."""
    edges: dict[str, None] = {}
    for site in sites:
        lanes = window_lanes(site.av_lanes, site.s0, site.hold_x, site.merge_length)
        for lane in [*lanes, *site.ramp_lanes]:
            edges.setdefault(_edge(lane))
    return list(edges)


def fcd_options(folder: Path, sites, period: float = FCD_PERIOD) -> list[str]:
    """SUMO options that write the FCD of the sites' windows to ``folder/fcd.parquet``
    (writes the edge selection ``folder/fcd_edges.txt``), every ``period`` seconds. ``sites``: resolved
    :class:`sumo_hov.control.geometry.MergeSite` objects (:func:`sumo_hov.sumo.sites.resolve_sites` resolves a
    user's SiteSpecs before SUMO starts with ``discovery.SumolibQueries``)."""
    folder = Path(folder)
    run = RunFolder(folder)
    (run / run.FCD_EDGES).write_text("".join(f"edge:{e}\n" for e in window_edges(sites)), encoding="utf-8")
    return [
        "--fcd-output", str(run / run.FCD),
        "--fcd-output.attributes", ",".join(FCD_ATTRIBUTES),
        "--fcd-output.filter-edges.input-file", str(run / run.FCD_EDGES),
        "--device.fcd.period", f"{period:g}",
        "--output.compression", "zstd",
    ]  # fmt: skip


def plugin_fcd_options(folder: Path, net, av_lanes, site_specs) -> list[str]:
    """:func:`fcd_options` for a corridor of your own, before SUMO starts: the SiteSpecs are
    resolved on the network file (``net``: a ``.net.xml`` path or a sumolib net read with its
    internal lanes) as :func:`sumo_hov.plugin.attach` will resolve them in the simulation.

        args = plugin_fcd_options(out, "my.net.xml", av_lanes, specs)
        libsumo.start(["sumo", ..., *args]); ctrl = attach(libsumo, av_lanes, specs, ...)
        ctrl.record_trajectories(); ...run...; write_trajectories(out, ctrl)
    """
    from sumo_hov.sumo.discovery import SumolibQueries
    from sumo_hov.sumo.sites import resolve_sites

    return fcd_options(folder, resolve_sites(SumolibQueries(net), av_lanes, site_specs))


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def sites_record(sites, windows: tuple[Window, ...]) -> list[dict[str, Any]]:
    """Each site's geometry and window as plain data (``sites.json``)."""
    by_name = {w.site: w for w in windows}
    return [
        {
            "name": site.name,
            "s0": site.s0,
            "hold_x": site.hold_x,
            "merge_length": site.merge_length,
            "s_lo": by_name[site.name].s_lo,
            "s_hi": _finite(by_name[site.name].s_hi),
            "av_lanes": dict(site.av_lanes),
            "ramp_lanes": dict(site.ramp_lanes),
        }
        for site in sites
    ]


def _column(values, kind: str):
    """An Arrow array from a list, built from its buffers: ``pa.array`` on a list imports
    pandas at its first call (0.3 s, a tenth of a short run's cost)."""
    import numpy as np
    import pyarrow as pa

    if kind == "string":
        encoded = [v.encode() for v in values]
        offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
        np.cumsum([len(e) for e in encoded], out=offsets[1:])
        buffers = [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))]
        return pa.Array.from_buffers(pa.string(), len(encoded), buffers)
    arr = np.asarray(values, dtype=np.float64 if kind == "float" else np.int64)
    return pa.Array.from_buffers(pa.float64() if kind == "float" else pa.int64(), len(arr), [None, pa.py_buffer(arr)])


TRACE_KINDS = {"time": "float", "vehicle": "string", "site": "string", "x": "float", "v": "float", "a": "float",
               "a_des": "float", "rule": "string"}  # fmt: skip


def write_trace(folder: Path, trace: Trace, sites, step_length: float, params, queues: dict[str, str]) -> None:
    """Write ``trace.parquet``, ``queue.parquet`` and ``sites.json`` of a run (atomically,
    each). ``params``: the run's ModelParams; ``queues``: site -> ``unlimited``, ``managed``
    (Poisson arrivals) or ``demand`` (the user's own ramp demand)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    run = RunFolder(Path(folder))
    cols = trace.columns()
    table = pa.Table.from_arrays([_column(cols[name], TRACE_KINDS[name]) for name in COLUMNS], names=list(COLUMNS))
    atomic_write(run / run.TRACE, lambda tmp: pq.write_table(table, tmp, compression="zstd"))
    times, names, lengths = zip(*trace.queue_rows, strict=True) if trace.queue_rows else ((), (), ())
    queue = pa.Table.from_arrays([_column(times, "float"), _column(names, "string"), _column(lengths, "int")],
                                 names=["time", "site", "length"])  # fmt: skip
    atomic_write(run / run.QUEUE, lambda tmp: pq.write_table(queue, tmp, compression="zstd"))
    record = {
        "step_length": step_length,
        "fcd_period": FCD_PERIOD,
        "model": dataclasses.asdict(params),
        "sites": [{**site, "queue": queues[site["name"]]} for site in sites_record(sites, trace.windows)],
    }
    text = json.dumps(record, indent=2) + "\n"
    atomic_write(run / run.SITES, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_sumo_sites(folder: Path, sites, step_length: float, params, period: float) -> None:
    """``sites.json`` of a run without the controller (SUMO's own merging, ``sumo-hov compare``):
    ``"controller": false``, so ``show`` draws from ``fcd.parquet`` alone (:func:`load` finds
    the merges in the FCD, :func:`fcd_events`)."""
    run = RunFolder(Path(folder))
    windows = tuple(window_of(site, site.av_lanes) for site in sites)
    record = {
        "step_length": step_length,
        "fcd_period": period,
        "controller": False,
        "model": dataclasses.asdict(params),
        "sites": [{**site, "queue": "sumo"} for site in sites_record(sites, windows)],
    }
    text = json.dumps(record, indent=2) + "\n"
    atomic_write(run / run.SITES, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_trajectories(folder: Path, ctrl) -> None:
    """After a run of your own with :func:`fcd_options` and ``ctrl.record_trajectories()``:
    write the controller's trace, the sites and the events into ``folder`` (what
    ``sumo-hov show`` reads besides SUMO's ``fcd.parquet``)."""
    from sumo_hov.analysis.events import write_events

    run = RunFolder(Path(folder))
    if ctrl.trace is None:
        raise ValueError("the controller recorded no trajectories: call ctrl.record_trajectories() before the run")
    write_trace(run.path, ctrl.trace, [logic.site for logic in ctrl.sites], ctrl.dt, ctrl.p, queue_kinds(ctrl))
    write_events(run / run.EVENTS, ctrl.events)


def queue_kinds(ctrl) -> dict[str, str]:
    """Each site's queue: ``unlimited`` (managed, no length), ``managed`` or ``demand``."""
    return {
        logic.site.name: ("demand" if not logic.queue.managed else "managed" if logic.queue.sampled else "unlimited")
        for logic in ctrl.sites
    }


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
    return json.loads((run / run.SITES).read_text(encoding="utf-8")).get("controller", True) is False


EVENT_COLUMNS = ("time", "site", "event", "vehicle", "x", "speed", "a", "b", "m", "rule", "s_a", "s_b")


def fcd_events(fcd, params, step_length: float):
    """The events of a run without the controller, from its FCD (every step): ``inserted``
    (a ramp vehicle's first sample, on the ramp) and ``merge`` (its first sample on the AV
    lane after one on a ramp lane): x and speed of m then, its leader a and follower b on the
    AV lane at that sample (nearest x above and below), and S_a, S_b of Eq. (4) from those
    samples (computed for comparison: SUMO does not use them; inf where a or b is missing),
    rule ``sumo``. In the order of events.csv (time, then site)."""
    import pandas as pd

    from sumo_hov.model.gate import s_a, s_b

    rows = []
    for site, f in fcd.groupby("site", sort=False):
        av = f[f["where"] == "av"]
        by_time = dict(tuple(av.groupby("time")[["vehicle", "x", "speed"]]))
        for vid, v in f.groupby("vehicle", sort=False):
            on_ramp = v["where"].to_numpy() == "ramp"
            if not on_ramp.any() or not str(vid).startswith(RAMP_PREFIX):
                continue  # a mainline AV SUMO moved onto the acceleration lane does not merge
            first = v.iloc[0]
            if on_ramp[0]:
                rows.append({"time": first["time"], "site": site, "event": "inserted", "vehicle": vid,
                             "x": first["x"], "speed": first["speed"], "rule": "sumo"})  # fmt: skip
            changed = on_ramp[:-1] & ~on_ramp[1:]
            for k in changed.nonzero()[0] + 1:
                row = v.iloc[k]
                t, x, u = float(row["time"]), float(row["x"]), float(row["speed"])
                lane = by_time[t]
                ahead, behind = lane[lane["x"] > x], lane[(lane["x"] < x) & (lane["vehicle"] != vid)]
                lead = ahead.loc[ahead["x"].idxmin()] if len(ahead) else None
                follow = behind.loc[behind["x"].idxmax()] if len(behind) else None
                rows.append({
                    "time": t, "site": site, "event": "merge", "vehicle": vid, "x": x, "speed": u,
                    "a": None if lead is None else lead["vehicle"], "b": None if follow is None else follow["vehicle"],
                    "rule": "sumo",
                    "s_a": math.inf if lead is None else float(s_a(lead["x"], lead["speed"], x, u, params)),
                    "s_b": math.inf if follow is None else float(s_b(x, u, follow["x"], follow["speed"], params)),
                })  # fmt: skip
    out = pd.DataFrame(rows, columns=list(EVENT_COLUMNS))
    return out.sort_values(["time", "site"], kind="stable").reset_index(drop=True)


def _fcd_in_sites(raw, sites: list[dict[str, Any]], step_length: float):
    """SUMO's FCD rows placed in each site's x (rows on lanes no site knows are dropped), on
    the controller's clock: SUMO labels the state at the end of a step with the step's start,
    the controller (and events.csv) with its end, so one step is added."""
    import numpy as np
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
    """Read a run folder's trajectories (:func:`check_folder` first)."""
    import pandas as pd

    run = check_folder(folder)
    record = json.loads((run / run.SITES).read_text(encoding="utf-8"))
    sites = record["sites"]
    fcd = _fcd_in_sites(pd.read_parquet(run / run.FCD), sites, record["step_length"])
    params = ModelParams(**record["model"])
    if record.get("controller", True) is False:
        trace = pd.DataFrame({name: pd.Series(dtype="float64" if TRACE_KINDS[name] == "float" else "object")
                              for name in COLUMNS})  # fmt: skip
        return Trajectories(fcd, trace, None, fcd_events(fcd, params, record["step_length"]), sites, params,
                            record["step_length"], record["fcd_period"], controller=False)  # fmt: skip
    trace = pd.read_parquet(run / run.TRACE)
    trace["time"] = trace["time"].round(6)
    queue = pd.read_parquet(run / run.QUEUE) if (run / run.QUEUE).exists() else None
    events = pd.read_csv(run / run.EVENTS)
    if events.empty and "site" not in events:
        events = pd.DataFrame(columns=["time", "site", "event", "vehicle", "x"])
    return Trajectories(fcd, trace, queue, events, sites, ModelParams(**record["model"]), record["step_length"],
                        record["fcd_period"])  # fmt: skip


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
    import numpy as np
    import pandas as pd

    dt = traj.step_length
    f = traj.fcd[(traj.fcd["site"] == site) & (traj.fcd["vehicle"] == vid)]
    if not traj.controller:  # SUMO's own merging: the FCD alone, no controller state, no rule
        out = f[["time", "x", "speed"]].reset_index(drop=True)
        step, dv = np.diff(out["time"].to_numpy()), np.diff(out["speed"].to_numpy())
        out["acceleration"] = np.r_[np.nan, np.where(np.isclose(step, dt), dv / dt, np.nan)]
        out["a"], out["a_des"], out["rule"], out["traced"] = np.nan, np.nan, "sumo", False
        return out[(out["time"] >= t0 - 1e-9) & (out["time"] <= t1 + 1e-9)].reset_index(drop=True)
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
    return out[(out["time"] >= t0 - 1e-9) & (out["time"] <= t1 + 1e-9)].reset_index(drop=True)


__all__ = [
    "FCD_ATTRIBUTES", "NoTrajectoriesError", "Trajectories", "check_folder", "fcd_options", "load",
    "fcd_events", "plugin_fcd_options", "states", "window_edges", "window_of", "write_sumo_sites", "write_trace",
    "write_trajectories",
]  # fmt: skip
