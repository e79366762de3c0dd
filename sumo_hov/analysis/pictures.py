"""Pictures of one run from its trajectories (``sumo-hov show``; docs/PICTURES.md).

Three pictures per merge site, each as PNG and SVG, drawn from the run folder's
``fcd.parquet``, ``trace.parquet``, ``queue.parquet`` and ``events.csv``
(:mod:`sumo_hov.analysis.trajectories`):

- :func:`time_space`: x against t on the AV lane, each vehicle a line coloured by speed, the
  ramp vehicles' paths from x_g, and the releases, merges, failed merges and Appendix A
  episodes of events.csv;
- :func:`merge_picture`: one merge (:func:`merge_window`): speed and acceleration of a, b and
  m against time, with S_a, S_b (Eq. 4) and the rule that set each one's a^d;
- :func:`queue_picture`: the queue length and the head-of-queue wait against time.

Every figure-building function returns the data it drew, so its content can be checked
without reading the image; :func:`draw_run` draws a whole run folder.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

from sumo_hov.analysis.trajectories import Trajectories, load, states  # noqa: E402
from sumo_hov.model.gate import s_a, s_b  # noqa: E402

SPEED_CMAP = "turbo_r"
"""Speed colours: red slow, blue at v_max."""
ROLE_COLOURS = {"a": "tab:blue", "b": "tab:red", "m": "tab:green"}
RULE_COLOURS = {
    "acc": "0.85", "leave": "tab:brown", "eq13": "tab:orange", "eq16": "tab:pink", "appendix_a": "tab:red",
    "hold": "0.55", "sumo": "0.55", "approach": "tab:cyan", "eq5": "tab:blue", "eq5+eq13": "tab:purple",
    "eq14b": "tab:olive", "eq14c": "gold", "eq15": "tab:gray", "merge": "tab:green",
}  # fmt: skip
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
DETAIL_SPAN = 300.0
"""[s] The time span of the time-space diagram's detail panel (around the merge drawn)."""
OVERVIEW_SAMPLES = 4800
"""Most samples per vehicle line drawn over the whole time axis (about two per pixel)."""


# --- data --------------------------------------------------------------------------------
def site_events(traj: Trajectories, site: str, kind: str | None = None) -> pd.DataFrame:
    """The events of one site (of one kind), in events.csv's order."""
    ev = traj.events[traj.events["site"] == site]
    return (ev if kind is None else ev[ev["event"] == kind]).reset_index(drop=True)


def start_kind(traj: Trajectories) -> str:
    """The event a merge's window starts from: m's ``release`` under the controller, its
    insertion at x_g (``inserted``) under SUMO's own merging."""
    return "release" if traj.controller else "inserted"


def disturbances(traj: Trajectories, site: str) -> pd.Series:
    """Per merge of the site: v_max minus the lowest speed of its b from m's release (its
    insertion at x_g without the controller) to 20 s after the merge (the trace's every step
    and the FCD's samples; 0 where there is no b)."""
    merges = site_events(traj, site, "merge")
    releases = site_events(traj, site, start_kind(traj)).drop_duplicates("vehicle", keep="last")
    releases = releases.set_index("vehicle")["time"]
    tr, f = traj.trace[traj.trace["site"] == site], traj.fcd[traj.fcd["site"] == site]
    if not traj.controller:  # b's speeds on the AV lane only: under SUMO, b can be a ramp vehicle merged just before
        f = f[f["where"] == "av"]
    speeds = pd.concat([tr[["vehicle", "time", "v"]], f[["vehicle", "time", "speed"]].rename(columns={"speed": "v"})])
    by_vehicle = dict(tuple(speeds.groupby("vehicle")[["time", "v"]]))
    out = []
    for _, row in merges.iterrows():
        b = row["b"]
        rows = by_vehicle.get(b) if isinstance(b, str) else None
        if rows is None:
            out.append(0.0)
            continue
        t0 = releases.get(row["vehicle"], row["time"] - 20.0)
        seen = rows["v"][(rows["time"] >= t0) & (rows["time"] <= row["time"] + 20.0)]
        out.append(float(traj.params.v_max - seen.min()) if len(seen) else 0.0)
    return pd.Series(out, dtype=float)


def merge_window(
    traj: Trajectories, site: str, merge: int | None = None, before: float = 5.0, after: float = 20.0
) -> dict[str, Any]:
    """The merge to draw and its time window.

    Args:
        traj: the run's trajectories (:func:`sumo_hov.analysis.trajectories.load`).
        site: the site's name.
        merge: its number among the site's merges in events.csv, from 0; None: the merge with
            the largest disturbance (v_max minus b's lowest speed from m's release to 20 s
            after the merge).
        before, after: seconds drawn before m's release and after the merge.

    Returns:
        ``index``, ``time``, ``x``, ``a``, ``b``, ``m`` (ids; None where the lane had none),
        ``release`` (m's release time), ``t0``, ``t1``, ``s_a``, ``s_b`` (at the merge, from
        events.csv), ``rule`` and ``disturbance`` [m/s].

    Raises:
        ValueError: the site has no merge; IndexError: ``merge`` is not one of its merges.
    """
    merges = site_events(traj, site, "merge")
    if merges.empty:
        raise ValueError(f"site {site!r}: no merges in this run")
    disturbance = disturbances(traj, site)
    if merge is None:
        merge = int(disturbance.to_numpy().argmax())
    elif not 0 <= merge < len(merges):
        raise IndexError(f"--merge {merge}: site {site!r} has {len(merges)} merges (0 to {len(merges) - 1})")
    row = merges.iloc[merge]
    released = site_events(traj, site, start_kind(traj))
    released = released[(released["vehicle"] == row["vehicle"]) & (released["time"] <= row["time"])]
    release = float(released["time"].iloc[-1]) if len(released) else float(row["time"]) - 15.0

    def vid(value):
        return value if isinstance(value, str) and value else None

    return {
        "site": site, "index": merge, "time": float(row["time"]), "x": float(row["x"]), "a": vid(row["a"]),
        "b": vid(row["b"]), "m": row["vehicle"], "release": release, "t0": release - before,
        "t1": float(row["time"]) + after, "s_a": float(row["s_a"]), "s_b": float(row["s_b"]), "rule": row["rule"],
        "disturbance": float(disturbance.iloc[merge]),
    }  # fmt: skip


def gap_functions(traj: Trajectories, site: str, window: dict[str, Any]) -> pd.DataFrame:
    """S_a and S_b (Eq. 4) of the merge's a, b and m at every step from m's release to the
    merge, from their rebuilt positions and speeds (:func:`sumo_hov.analysis.trajectories.states`;
    nan where a or b is missing: the open lane's S is not drawn)."""
    t0, t1 = window["release"], window["time"]
    m = states(traj, site, window["m"], t0, t1)[["time", "x", "speed"]]
    out = m.rename(columns={"x": "x_m", "speed": "v_m"})
    for role in ("a", "b"):
        vid = window[role]
        if vid is None:
            out[f"x_{role}"], out[f"v_{role}"] = np.nan, np.nan
            continue
        rows = states(traj, site, vid, t0, t1)[["time", "x", "speed"]]
        out = out.merge(rows.rename(columns={"x": f"x_{role}", "speed": f"v_{role}"}), on="time", how="left")
    p = traj.params
    out["s_a"] = s_a(out["x_a"], out["v_a"], out["x_m"], out["v_m"], p)
    out["s_b"] = s_b(out["x_m"], out["v_m"], out["x_b"], out["v_b"], p)
    return out[["time", "s_a", "s_b"]]


def rule_spans(rows: pd.DataFrame) -> list[tuple[float, float, str]]:
    """Runs of one rule in a vehicle's rows (:func:`sumo_hov.analysis.trajectories.states`): (first
    time, last time, rule)."""
    if rows.empty:
        return []
    rules = rows["rule"].to_numpy()
    times = rows["time"].to_numpy()
    starts = np.flatnonzero(np.r_[True, rules[1:] != rules[:-1]])
    ends = np.r_[starts[1:] - 1, len(rules) - 1]
    return [(float(times[i]), float(times[j]), str(rules[i])) for i, j in zip(starts, ends, strict=True)]


def head_waits(traj: Trajectories, site: str) -> pd.DataFrame:
    """The head-of-queue wait against time: for every step a head stood at x_g (rule hold or
    sumo in the trace), t minus the time it first stood there."""
    tr = traj.trace
    held = tr[(tr["site"] == site) & tr["rule"].isin(("hold", "sumo"))][["time", "vehicle"]]
    first = held.groupby("vehicle")["time"].transform("min")
    return held.assign(wait=held["time"] - first).reset_index(drop=True)


def release_waits(traj: Trajectories, site: str) -> pd.DataFrame:
    """Each release's head-of-queue wait: its time minus the time m first stood at x_g (0 for a
    head released at the tick it got there, which has no held row); the waits behind
    ``mean_wait_s``."""
    rel = site_events(traj, site, "release")[["time", "vehicle"]]
    first = head_waits(traj, site).groupby("vehicle")["time"].min()
    since = rel["vehicle"].map(first)
    return rel.assign(wait=(rel["time"] - since).fillna(0.0)).reset_index(drop=True)


# --- drawing -----------------------------------------------------------------------------
def _lines(frame: pd.DataFrame, stride: int) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Each vehicle's (t, x, speed), every ``stride``-th sample (the last one kept)."""
    out = {}
    for vid, rows in frame.groupby("vehicle", sort=False):
        t, x, v = rows["time"].to_numpy(), rows["x"].to_numpy(), rows["speed"].to_numpy()
        if stride > 1 and len(t) > 2:
            keep = np.r_[np.arange(0, len(t) - 1, stride), len(t) - 1]
            t, x, v = t[keep], x[keep], v[keep]
        out[vid] = (t, x, v)
    return out


def _speed_lines(ax, lines: dict, v_max: float, **style) -> LineCollection | None:
    segments, speeds = [], []
    for t, x, v in lines.values():
        if len(t) < 2:
            continue
        pts = np.column_stack([t, x])
        segments.append(np.stack([pts[:-1], pts[1:]], axis=1))
        speeds.append(v[:-1])
    if not segments:
        return None
    lc = LineCollection(np.concatenate(segments), cmap=SPEED_CMAP, norm=Normalize(0.0, v_max), rasterized=True, **style)
    lc.set_array(np.concatenate(speeds))
    ax.add_collection(lc)
    return lc


def _event_marks(traj, site, t_range, ax) -> dict[str, np.ndarray]:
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


def _x_at(traj, site: str, vid: str, t: float) -> float:
    """A vehicle's last x at or before ``t`` (nan if it was never in the site's window)."""
    rows = states(traj, site, vid, t1=t)
    return float(rows["x"].iloc[-1]) if len(rows) else np.nan


def _site_lines(ax, site_rec: dict) -> None:
    for x, text in ((site_rec["hold_x"], "x_g"), (0.0, "x = 0"), (site_rec["merge_length"], "x = L")):
        ax.axhline(x, color="0.4", linewidth=0.6, linestyle=":")
        ax.annotate(text, (1.0, x), xycoords=("axes fraction", "data"), xytext=(3, 0), textcoords="offset points",
                    va="center", fontsize=7, color="0.3")  # fmt: skip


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
        t_range = (float(f["time"].min()), float(f["time"].max())) if len(f) else (0.0, 1.0)
    if x_range is None:
        lo = max(rec["s_lo"] - rec["s0"], rec["hold_x"] - 350.0)
        x_range = (
            lo,
            rec["merge_length"] if rec["s_hi"] is None else min(rec["s_hi"] - rec["s0"], rec["merge_length"]),
        )
    if stride is None:
        stride = max(1, int((t_range[1] - t_range[0]) / OVERVIEW_SAMPLES / traj.fcd_period))
    f = f[(f["time"] >= t_range[0]) & (f["time"] <= t_range[1])]
    av = f[(f["where"] == "av") & (f["x"] >= x_range[0] - 50.0) & (f["x"] <= x_range[1] + 50.0)]
    tr = traj.trace
    if traj.controller:
        ramp = tr[(tr["site"] == site) & tr["rule"].isin(M_RULES) & (tr["time"] >= t_range[0])
                  & (tr["time"] <= t_range[1])].rename(columns={"v": "speed"})  # fmt: skip
    else:  # SUMO's own merging: the ramp vehicles' FCD on the ramp and the acceleration lane
        ramp = f[(f["where"] == "ramp") & (f["x"] >= x_range[0] - 50.0)]
    lines = _lines(av, stride)
    ramp_paths = _lines(ramp, 1 if traj.controller else stride)
    lc = _speed_lines(ax, lines, traj.params.v_max, linewidths=linewidth)
    for t, x, _ in ramp_paths.values():
        ax.plot(t, x, color="black", linewidth=0.6, rasterized=True)
    _site_lines(ax, rec)
    marks = _event_marks(traj, site, t_range, ax)
    ax.set_xlim(*t_range)
    ax.set_ylim(*x_range)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"x [m] (site {site})")
    if lc is not None:
        room = {} if colorbar_axes is None else {"shrink": 0.3, "anchor": (0.0, 1.0)}
        ax.figure.colorbar(lc, ax=ax if colorbar_axes is None else colorbar_axes, label="speed [m/s]", pad=0.02, **room)
    if any(len(v) for v in marks.values()):
        ax.legend(loc="lower left", fontsize=7, ncol=5, framealpha=0.8)
    return {"lines": lines, "ramp_paths": ramp_paths, "marks": marks, "t_range": t_range, "x_range": x_range,
            "stride": stride}  # fmt: skip


def _rule_band(ax, spans, y0: float, height: float, dt: float) -> None:
    for t0, t1, rule in spans:  # a rule acts from its first step to the step after its last
        ax.broken_barh([(t0, t1 - t0 + dt)], (y0, height), color=RULE_COLOURS.get(rule, "0.5"),
                       transform=ax.get_xaxis_transform())  # fmt: skip


def merge_picture(traj: Trajectories, site: str, window: dict[str, Any], fig, title_prefix: str = "") -> dict[str, Any]:
    """Draw one merge (:func:`merge_window`) into ``fig``: the time-space diagram around it,
    speed and acceleration of a, b and m (SUMO's acceleration solid, the controller's a
    dotted, a^d dashed), S_a and S_b up to the merge, and a band per vehicle with the rule
    that set its a^d (:data:`sumo_hov.control.trace.RULES`).

    Returns:
        ``window``, ``states`` (role -> that vehicle's rows: time, x, speed, acceleration, a,
        a_des, rule), ``gaps`` (time, s_a, s_b), ``rules`` (role -> rule spans), ``time_space``.
    """
    t0, t1 = window["t0"], window["t1"]
    axes = fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1.2, 1.2, 1.2]})
    rec = traj.site(site)
    ts = time_space(traj, site, axes[0], (t0, t1), (rec["hold_x"] - 50.0, rec["merge_length"]), stride=1,
                    colorbar_axes=list(axes))  # fmt: skip
    series, rules = {}, {}
    for role in ("a", "b", "m"):
        vid = window[role]
        if vid is None:
            continue
        st = states(traj, site, vid, t0, t1)
        series[role], rules[role] = st, rule_spans(st)
        colour = ROLE_COLOURS[role]
        axes[0].plot(st["time"], st["x"], color=colour, linewidth=1.6, label=f"{role} = {vid}")
        axes[1].plot(st["time"], st["speed"], color=colour, label=f"{role} = {vid}")
        axes[2].plot(st["time"], st["acceleration"], color=colour, linewidth=1.0)
        if traj.controller:
            axes[2].plot(st["time"], st["a"], color=colour, linestyle=":", linewidth=1.2)
            axes[2].step(st["time"], st["a_des"], where="post", color=colour, linestyle="--", linewidth=0.8)
    gaps = gap_functions(traj, site, window)
    note = "" if traj.controller else ", computed, not used by SUMO"
    axes[3].plot(gaps["time"], gaps["s_a"], color=ROLE_COLOURS["a"], label=f"S_a (Eq. 4a){note}")
    axes[3].plot(gaps["time"], gaps["s_b"], color=ROLE_COLOURS["b"], label=f"S_b (Eq. 4b){note}")
    axes[3].axhline(0.0, color="black", linewidth=0.6)
    finite = gaps[["s_a", "s_b"]].to_numpy()
    finite = finite[np.isfinite(finite)]
    if finite.size:
        axes[3].set_ylim(max(finite.min() - 10.0, -200.0), min(finite.max() + 10.0, 300.0))
    for k, role in enumerate(("m", "b", "a")):
        if role in rules and traj.controller:
            _rule_band(axes[3], rules[role], 0.92 - 0.08 * k, 0.07, traj.step_length)
            axes[3].annotate(role, (0.0, 0.955 - 0.08 * k), xycoords="axes fraction", xytext=(-10, 0),
                             textcoords="offset points", fontsize=7, va="center", color=ROLE_COLOURS[role])  # fmt: skip
    if not traj.controller:
        rules = {}
        axes[3].text(0.5, 0.93, "rules: not available (no controller: SUMO's own car-following and lane changing)",
                     transform=axes[3].transAxes, ha="center", va="top", fontsize=7, color="0.3")  # fmt: skip
    used = sorted({rule for spans in rules.values() for _, _, rule in spans})
    handles = [plt.Rectangle((0, 0), 1, 1, color=RULE_COLOURS.get(r, "0.5")) for r in used]
    s_labels = ["S_a", "S_b"] if traj.controller else [f"S_{r} (computed, not used by SUMO)" for r in "ab"]
    axes[3].legend(handles + axes[3].get_lines()[:2], used + s_labels, fontsize=6, ncol=6, loc="lower right")
    for ax in axes[1:]:
        for t, style in ((window["release"], ":"), (window["time"], "--")):
            ax.axvline(t, color="0.3", linewidth=0.7, linestyle=style)
    axes[0].legend(loc="upper left", fontsize=7)
    axes[0].set_xlabel("")
    axes[1].set_ylabel("speed [m/s]")
    axes[2].set_ylabel("accel. [m/s²]")
    accel_note = (
        "solid: SUMO; dotted: a (Eq. 2); dashed: a^d" if traj.controller
        else "SUMO's acceleration (speed change over a step); a (Eq. 2) and a^d: not available, no controller"
    )  # fmt: skip
    axes[2].annotate(accel_note, (0.01, 0.04), xycoords="axes fraction", fontsize=7, color="0.3")
    axes[3].set_ylabel("S [m]")
    axes[3].set_xlabel("t [s]")
    gate = (
        f"rule {window['rule']}, S_a = {window['s_a']:.1f} m, S_b = {window['s_b']:.1f} m" if traj.controller
        else f"SUMO's lane change; S_a = {window['s_a']:.1f} m, S_b = {window['s_b']:.1f} m computed, not used by SUMO"
    )  # fmt: skip
    start = "release" if traj.controller else "insertion at x_g"
    axes[0].set_title(
        f"{title_prefix}site {site}, merge {window['index']}: m = {window['m']} at x = {window['x']:.0f} m, "
        f"t = {window['time']:.1f} s; b's speed drop {window['disturbance']:.1f} m/s\n"
        f"{gate} (dotted line: m's {start}; dashed: the merge)",
        fontsize=8,
    )
    return {"window": window, "states": series, "gaps": gaps, "rules": rules, "time_space": ts}


def queue_picture(traj: Trajectories, site: str, fig) -> dict[str, Any]:
    """Draw the queue length and the head-of-queue wait against time into ``fig``.

    Returns:
        ``wait`` (time, vehicle, wait of the head standing at x_g), ``waits_at_release``
        (:func:`release_waits`), ``length`` (time, length; None for an unlimited
        queue, which has no length), ``queue`` (the site's queue kind).
    """
    ax_len, ax_wait = fig.subplots(2, 1, sharex=True)
    kind = traj.site(site).get("queue", "")
    length = None
    if traj.queue is not None and kind != "unlimited":
        length = traj.queue[traj.queue["site"] == site][["time", "length"]].reset_index(drop=True)
        ax_len.step(length["time"], length["length"], where="post", color="tab:blue", linewidth=0.8)
    else:
        ax_len.text(0.5, 0.5, "unlimited queue (ramp demand 0): a head always waits at x_g, no length",
                    transform=ax_len.transAxes, ha="center", va="center", fontsize=8)  # fmt: skip
    ax_len.set_ylabel("queue [veh]")
    waits = head_waits(traj, site)
    at_release = release_waits(traj, site)
    ends = at_release.set_index("vehicle")
    segments = []  # the wait grows with t: a straight line from 0 to the release (or the last step seen)
    for vid, rows in waits.groupby("vehicle", sort=False):
        t_end, w_end = (
            (ends.at[vid, "time"], ends.at[vid, "wait"]) if vid in ends.index else rows.iloc[-1][["time", "wait"]]
        )
        segments.append([(float(rows["time"].iloc[0]), 0.0), (float(t_end), float(w_end))])
    ax_wait.add_collection(LineCollection(segments, colors="tab:red", linewidths=0.8))
    ax_wait.autoscale_view()
    ax_wait.scatter(at_release["time"], at_release["wait"], s=8, color="tab:red", zorder=3, label="release")
    ax_wait.legend(loc="upper right", fontsize=7)
    ax_wait.set_ylabel("head-of-queue wait [s]")
    ax_wait.set_xlabel("t [s]")
    ax_len.set_title(f"site {site}: queue at the ramp ({kind}) and the wait of the vehicle at x_g", fontsize=9)
    return {"wait": waits, "waits_at_release": at_release, "length": length, "queue": kind}


PNG_DPI, SVG_RASTER_DPI = 100, 60
"""Resolution of the PNGs, and of the vehicle lines rasterized inside the SVGs (the rest of an
SVG is vector): a run of thousands of vehicles stays a file of a few hundred kB."""


def _palette(png: Path) -> None:
    """Store a PNG with a 256-colour palette (Pillow, matplotlib's own dependency): a third
    of the size for the same picture."""
    from PIL import Image

    with Image.open(png) as img:
        small = img.convert("RGB").quantize(colors=256)
    small.save(png, optimize=True)


def _save(fig, path: Path) -> list[Path]:
    out = []
    for ext, dpi in (("png", PNG_DPI), ("svg", SVG_RASTER_DPI)):
        target = path.with_suffix(f".{ext}")
        fig.savefig(target, dpi=dpi)
        out.append(target)
    _palette(out[0])
    plt.close(fig)
    return out


def draw_site(traj: Trajectories, site: str, out_dir: Path, merge: int | None = None) -> tuple[dict, list[Path]]:
    """The three pictures of one site into ``out_dir`` (``time_space-<site>``,
    ``merge-<site>``, ``queue-<site>``, .png and .svg); returns (their data, the files).

    The time-space diagram has the whole run and, for a run longer than 1.5
    :data:`DETAIL_SPAN`, a second panel of DETAIL_SPAN around the merge drawn
    (``time_space_detail``)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    data, files = {}, []
    has_merges = not site_events(traj, site, "merge").empty
    window = merge_window(traj, site, merge) if has_merges else None
    f = traj.fcd[traj.fcd["site"] == site]
    t_min, t_max = (float(f["time"].min()), float(f["time"].max())) if len(f) else (0.0, 1.0)
    detail = t_max - t_min > 1.5 * DETAIL_SPAN
    fig, axes = plt.subplots(2 if detail else 1, 1, figsize=(13, 9 if detail else 5), layout="constrained",
                             squeeze=False)  # fmt: skip
    ax = axes[0, 0]
    data["time_space"] = time_space(traj, site, ax, linewidth=0.25 if detail else 0.7)
    ax.set_title(f"site {site}: the AV lane around the merge region, the ramp vehicles from x_g", fontsize=9)
    if detail:
        centre = window["time"] if window is not None else 0.5 * (t_min + t_max)
        lo = min(max(t_min, centre - 0.5 * DETAIL_SPAN), t_max - DETAIL_SPAN)
        data["time_space_detail"] = time_space(traj, site, axes[1, 0], (lo, lo + DETAIL_SPAN))
        ax.axvspan(lo, lo + DETAIL_SPAN, color="tab:orange", alpha=0.12, zorder=0)
        axes[1, 0].set_title(
            f"{DETAIL_SPAN:g} s of it (shaded above), around the merge drawn in merge-{site}", fontsize=9
        )
    files += _save(fig, out_dir / f"time_space-{site}")
    if has_merges:
        fig = plt.figure(figsize=(10, 10), layout="constrained")
        data["merge"] = merge_picture(traj, site, window, fig)
        files += _save(fig, out_dir / f"merge-{site}")
    elif merge is not None:
        raise IndexError(f"--merge {merge}: site {site!r} has no merges")
    if not traj.controller:  # SUMO's own merging: no controller queue (SUMO's insertion queue is not recorded)
        return data, files
    fig = plt.figure(figsize=(10, 5), layout="constrained")
    data["queue"] = queue_picture(traj, site, fig)
    files += _save(fig, out_dir / f"queue-{site}")
    return data, files


def draw_run(run_dir: Path, out_dir: Path, merge: int | None = None, site: str | None = None) -> dict[str, Any]:
    """Draw every site's pictures (or only ``site``'s) of a run folder written with
    ``--fcd`` (or :func:`sumo_hov.analysis.trajectories.write_trajectories`) into ``out_dir``.

    Returns ``{"sites": {site: {"time_space": ..., "merge": ..., "queue": ...}}, "files":
    {site: [paths]}}``, each entry the data a figure drew (:func:`time_space`,
    :func:`merge_picture`, :func:`queue_picture`).

    Raises:
        sumo_hov.analysis.trajectories.NoTrajectoriesError: not a finished run folder, or no trajectories.
    """
    from sumo_hov.analysis.trajectories import NoTrajectoriesError

    traj = load(Path(run_dir))
    names = [s["name"] for s in traj.sites]
    if site is not None and site not in names:
        raise NoTrajectoriesError(f"--site {site}: the run's sites are {', '.join(names)}")
    out = {"sites": {}, "files": {}}
    for name in names if site is None else [site]:
        try:
            out["sites"][name], out["files"][name] = draw_site(traj, name, out_dir, merge)
        except IndexError as err:
            raise NoTrajectoriesError(str(err)) from None
    return out
