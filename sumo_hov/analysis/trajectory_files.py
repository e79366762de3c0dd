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
L) and ``ramp``; the downstream edge is left out. This module writes the files;
:mod:`sumo_hov.analysis.trajectories` reads them back.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from sumo_hov.analysis.events import write_events
from sumo_hov.control.trace import COLUMNS, Trace, Window, window_lanes, window_of
from sumo_hov.files import RunFolder, atomic_write
from sumo_hov.sumo.discovery import SumolibQueries
from sumo_hov.sumo.sites import resolve_sites

FCD_ATTRIBUTES = ("speed", "lane", "pos")
"""What SUMO writes of each vehicle (besides time and id, which it always writes)."""
FCD_PERIOD = 1.0
"""[s] SUMO's FCD sampling: every step made a run much dearer (docs/PERFORMANCE.md); the trace
has every step of each vehicle the controller computed, and the others cruise at v_max, so
:func:`sumo_hov.analysis.trajectories.states` rebuilds every AV's x and v at every step from the two."""
TRACE_KINDS = {"time": "float", "vehicle": "string", "site": "string", "x": "float", "v": "float", "a": "float",
               "a_des": "float", "rule": "string"}  # fmt: skip
"""The type of each column of ``trace.parquet``."""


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
    import pyarrow as pa

    if kind == "string":
        encoded = [v.encode() for v in values]
        offsets = np.zeros(len(encoded) + 1, dtype=np.int32)
        np.cumsum([len(e) for e in encoded], out=offsets[1:])
        buffers = [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))]
        return pa.Array.from_buffers(pa.string(), len(encoded), buffers)
    arr = np.asarray(values, dtype=np.float64 if kind == "float" else np.int64)
    return pa.Array.from_buffers(pa.float64() if kind == "float" else pa.int64(), len(arr), [None, pa.py_buffer(arr)])


def _write_parquet(path: Path, names: list[str], columns: list) -> None:
    """A zstd-compressed Parquet table of Arrow ``columns``, written atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_arrays(columns, names=names)
    atomic_write(path, lambda tmp: pq.write_table(table, tmp, compression="zstd"))


def _write_sites(run: RunFolder, record: dict[str, Any]) -> None:
    text = json.dumps(record, indent=2) + "\n"
    atomic_write(run / run.SITES, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_trace(folder: Path, trace: Trace, sites, step_length: float, params, queues: dict[str, str]) -> None:
    """Write ``trace.parquet``, ``queue.parquet`` and ``sites.json`` of a run (atomically,
    each). ``params``: the run's ModelParams; ``queues``: site -> ``unlimited``, ``managed``
    (Poisson arrivals) or ``demand`` (the user's own ramp demand)."""
    run = RunFolder(Path(folder))
    cols = trace.columns()
    _write_parquet(run / run.TRACE, list(COLUMNS), [_column(cols[name], TRACE_KINDS[name]) for name in COLUMNS])
    times, names, lengths = zip(*trace.queue_rows, strict=True) if trace.queue_rows else ((), (), ())
    _write_parquet(run / run.QUEUE, ["time", "site", "length"],
                   [_column(times, "float"), _column(names, "string"), _column(lengths, "int")])  # fmt: skip
    _write_sites(run, {
        "step_length": step_length,
        "fcd_period": FCD_PERIOD,
        "model": dataclasses.asdict(params),
        "sites": [{**site, "queue": queues[site["name"]]} for site in sites_record(sites, trace.windows)],
    })  # fmt: skip


def write_sumo_sites(folder: Path, sites, step_length: float, params, period: float) -> None:
    """``sites.json`` of a run without the controller (SUMO's own merging, ``sumo-hov compare``):
    ``"controller": false``, so ``show`` draws from ``fcd.parquet`` alone
    (:func:`sumo_hov.analysis.trajectories.load` finds the merges in the FCD,
    :func:`sumo_hov.analysis.fcd_events.fcd_events`)."""
    windows = tuple(window_of(site, site.av_lanes) for site in sites)
    _write_sites(RunFolder(Path(folder)), {
        "step_length": step_length,
        "fcd_period": period,
        "controller": False,
        "model": dataclasses.asdict(params),
        "sites": [{**site, "queue": "sumo"} for site in sites_record(sites, windows)],
    })  # fmt: skip


def write_trajectories(folder: Path, ctrl) -> None:
    """After a run of your own with :func:`fcd_options` and ``ctrl.record_trajectories()``:
    write the controller's trace, the sites and the events into ``folder`` (what
    ``sumo-hov show`` reads besides SUMO's ``fcd.parquet``)."""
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
