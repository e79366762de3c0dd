"""The time-space diagram of a site: x against t on the AV lane, each vehicle a line coloured
by speed, the ramp vehicles' paths from x_g, and the site's events marked."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from sumo_hov.analysis.drawing import speed_lines, vehicle_lines
from sumo_hov.analysis.merges import site_events
from sumo_hov.analysis.trajectories import Trajectories, states

MARKS = {
    "release": {"marker": "^", "color": "tab:green", "label": "release"},
    "merge": {"marker": "o", "color": "black", "label": "merge"},
    "failed": {"marker": "X", "color": "tab:red", "label": "failed merge"},
    "appendix_a_start": {"marker": "v", "color": "tab:orange", "label": "Appendix A start (b)"},
    "appendix_a_end": {"marker": "s", "color": "tab:orange", "label": "Appendix A end (b)"},
    "inserted": {"marker": "^", "color": "0.45", "label": "inserted at x_g (SUMO)"},
}
"""How each kind of event is marked on the time-space diagram."""
M_RULES = ("hold", "sumo", "approach", "eq5", "eq5+eq13", "eq14b", "eq14c", "eq15", "merge")
"""The rules of a ramp vehicle m (trace rows from x_g until its merge)."""
OVERVIEW_SAMPLES = 4800
"""Most samples per vehicle line drawn over the whole time axis (about two per pixel)."""


def fcd_span(f: pd.DataFrame) -> tuple[float, float]:
    """The first and last time of FCD rows ((0, 1) without any)."""
    return (float(f["time"].min()), float(f["time"].max())) if len(f) else (0.0, 1.0)


def time_space(
    traj: Trajectories, site: str, ax, t_range: tuple[float, float] | None = None,
    x_range: tuple[float, float] | None = None, stride: int | None = None, colorbar_axes=None,
    linewidth: float = 0.7,
) -> dict[str, Any]:  # fmt: skip
    """Draw the time-space diagram of one site into ``ax``.

    The AV lane's vehicles (each a line coloured by speed; the FCD's samples), the ramp
    vehicles' paths from x_g to the merge (thin black; the trace's every step), and the
    site's events in ``t_range`` (default: the whole run) marked as in :data:`MARKS`.
    ``stride`` thins the FCD samples drawn (default: at most :data:`OVERVIEW_SAMPLES` per
    line over the time axis); the speed colour bar takes its room from ``colorbar_axes``
    (default ``ax``).

    Returns:
        ``lines`` (AV lane: vehicle -> (t, x, speed) as drawn), ``ramp_paths`` (vehicle ->
        (t, x, speed)), ``marks`` (event kind -> array of (t, x)), ``t_range``, ``x_range``,
        ``stride``.
    """
    rec = traj.site(site)
    f = traj.fcd[traj.fcd["site"] == site]
    if t_range is None:
        t_range = fcd_span(f)
    if x_range is None:
        x_range = _site_x_range(rec)
    if stride is None:
        stride = max(1, int((t_range[1] - t_range[0]) / OVERVIEW_SAMPLES / traj.fcd_period))
    f = f[(f["time"] >= t_range[0]) & (f["time"] <= t_range[1])]
    av = f[(f["where"] == "av") & (f["x"] >= x_range[0] - 50.0) & (f["x"] <= x_range[1] + 50.0)]
    lines = vehicle_lines(av, stride)
    ramp_paths = _ramp_paths(traj, site, f, t_range, x_range, stride)
    lc = speed_lines(ax, lines, traj.params.v_max, linewidths=linewidth)
    for t, x, _ in ramp_paths.values():
        ax.plot(t, x, color="black", linewidth=0.6, rasterized=True)
    _site_lines(ax, rec)
    marks = _event_marks(traj, site, t_range, ax)
    _frame(ax, site, t_range, x_range)
    if lc is not None:
        room = {} if colorbar_axes is None else {"shrink": 0.3, "anchor": (0.0, 1.0)}
        ax.figure.colorbar(lc, ax=ax if colorbar_axes is None else colorbar_axes, label="speed [m/s]", pad=0.02, **room)
    if any(len(v) for v in marks.values()):
        ax.legend(loc="lower left", fontsize=7, ncol=5, framealpha=0.8)
    return {"lines": lines, "ramp_paths": ramp_paths, "marks": marks, "t_range": t_range, "x_range": x_range,
            "stride": stride}  # fmt: skip


def _site_x_range(rec: dict[str, Any]) -> tuple[float, float]:
    """From 350 m before x_g (or the window's start) to L (or the window's end)."""
    lo = max(rec["s_lo"] - rec["s0"], rec["hold_x"] - 350.0)
    return (
        lo,
        rec["merge_length"] if rec["s_hi"] is None else min(rec["s_hi"] - rec["s0"], rec["merge_length"]),
    )


def _ramp_paths(traj: Trajectories, site: str, f: pd.DataFrame, t_range, x_range, stride: int) -> dict:
    """The ramp vehicles' paths from x_g to the merge: the trace's every step under the
    controller; SUMO's own merging has the FCD on the ramp and the acceleration lane."""
    if traj.controller:
        tr = traj.trace
        ramp = tr[(tr["site"] == site) & tr["rule"].isin(M_RULES) & (tr["time"] >= t_range[0])
                  & (tr["time"] <= t_range[1])].rename(columns={"v": "speed"})  # fmt: skip
        return vehicle_lines(ramp, 1)
    ramp = f[(f["where"] == "ramp") & (f["x"] >= x_range[0] - 50.0)]
    return vehicle_lines(ramp, stride)


def _event_marks(traj: Trajectories, site: str, t_range, ax) -> dict[str, np.ndarray]:
    marks = {}
    hold_x = traj.site(site)["hold_x"]
    for kind, style in MARKS.items():
        ev = site_events(traj, site, kind)
        ev = ev[(ev["time"] >= t_range[0]) & (ev["time"] <= t_range[1])]
        x = ev["x"].to_numpy(dtype=float)
        if kind == "release":
            x = np.where(np.isnan(x), hold_x, x)
        if kind == "appendix_a_end" and len(ev):  # a broken pair has no x: b's last position before
            x = np.array([_x_at(traj, site, vid, t) if np.isnan(xi) else xi
                          for vid, t, xi in zip(ev["vehicle"], ev["time"], x, strict=True)])  # fmt: skip
        pts = np.column_stack([ev["time"].to_numpy(dtype=float), x]) if len(ev) else np.empty((0, 2))
        marks[kind] = pts
        if len(pts):
            face = "white" if kind == "merge" else style["color"]
            ax.scatter(pts[:, 0], pts[:, 1], s=18, zorder=4, marker=style["marker"], label=style["label"],
                       facecolors=face, edgecolors=style["color"], linewidths=0.8)  # fmt: skip
    return marks


def _x_at(traj: Trajectories, site: str, vid: str, t: float) -> float:
    """A vehicle's last x at or before ``t`` (nan if it was never in the site's window)."""
    rows = states(traj, site, vid, t1=t)
    return float(rows["x"].iloc[-1]) if len(rows) else np.nan


def _site_lines(ax, site_rec: dict) -> None:
    for x, text in ((site_rec["hold_x"], "x_g"), (0.0, "x = 0"), (site_rec["merge_length"], "x = L")):
        ax.axhline(x, color="0.4", linewidth=0.6, linestyle=":")
        ax.annotate(text, (1.0, x), xycoords=("axes fraction", "data"), xytext=(3, 0), textcoords="offset points",
                    va="center", fontsize=7, color="0.3")  # fmt: skip


def _frame(ax, site: str, t_range, x_range) -> None:
    ax.set_xlim(*t_range)
    ax.set_ylim(*x_range)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"x [m] (site {site})")
