"""The merges of one run as data, for the pictures: which merge to draw and what happened in it.

A site's events (:func:`site_events`), the speed drop each merge caused behind it
(:func:`disturbances`), the window of the merge drawn (:func:`merge_window`), S_a and S_b of
Eq. (4) along it (:func:`gap_functions`) and the rule that set each vehicle's a^d
(:func:`rule_spans`). Plain pandas: no figure is drawn here.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from sumo_hov.analysis.trajectories import Trajectories, states
from sumo_hov.model.gate import s_a, s_b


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
    by_vehicle = _speeds_by_vehicle(traj, site)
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


def _speeds_by_vehicle(traj: Trajectories, site: str) -> dict[str, pd.DataFrame]:
    """Every speed seen of each vehicle at the site (time, v): the trace's rows and the FCD's."""
    tr, f = traj.trace[traj.trace["site"] == site], traj.fcd[traj.fcd["site"] == site]
    if not traj.controller:  # b's speeds on the AV lane only: under SUMO, b can be a ramp vehicle merged just before
        f = f[f["where"] == "av"]
    speeds = pd.concat([tr[["vehicle", "time", "v"]], f[["vehicle", "time", "speed"]].rename(columns={"speed": "v"})])
    return dict(tuple(speeds.groupby("vehicle")[["time", "v"]]))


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
    release = _start_time(traj, site, row)

    def vid(value):
        return value if isinstance(value, str) and value else None

    return {
        "site": site, "index": merge, "time": float(row["time"]), "x": float(row["x"]), "a": vid(row["a"]),
        "b": vid(row["b"]), "m": row["vehicle"], "release": release, "t0": release - before,
        "t1": float(row["time"]) + after, "s_a": float(row["s_a"]), "s_b": float(row["s_b"]), "rule": row["rule"],
        "disturbance": float(disturbance.iloc[merge]),
    }  # fmt: skip


def _start_time(traj: Trajectories, site: str, merge_row) -> float:
    """m's last release (insertion at x_g without the controller) before its merge; 15 s
    before the merge where none was recorded."""
    released = site_events(traj, site, start_kind(traj))
    released = released[(released["vehicle"] == merge_row["vehicle"]) & (released["time"] <= merge_row["time"])]
    return float(released["time"].iloc[-1]) if len(released) else float(merge_row["time"]) - 15.0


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
