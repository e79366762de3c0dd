"""The queue picture of a site: the ramp queue's length and the head-of-queue wait against time."""

from __future__ import annotations

from typing import Any

import pandas as pd
from matplotlib.collections import LineCollection

from sumo_hov.analysis.merges import site_events
from sumo_hov.analysis.trajectories import Trajectories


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
    since = rel["vehicle"].map(first).astype(float)  # float also where the site released nobody
    return rel.assign(wait=(rel["time"] - since).fillna(0.0)).reset_index(drop=True)


def queue_picture(traj: Trajectories, site: str, fig) -> dict[str, Any]:
    """Draw the queue length and the head-of-queue wait against time into ``fig``.

    Returns:
        ``wait`` (time, vehicle, wait of the head standing at x_g), ``waits_at_release``
        (:func:`release_waits`), ``length`` (time, length; None for an unlimited
        queue, which has no length), ``queue`` (the site's queue kind).
    """
    ax_len, ax_wait = fig.subplots(2, 1, sharex=True)
    kind = traj.site(site).get("queue", "")
    length = _length_panel(ax_len, traj, site, kind)
    waits = head_waits(traj, site)
    at_release = release_waits(traj, site)
    _wait_panel(ax_wait, waits, at_release)
    ax_len.set_title(f"site {site}: queue at the ramp ({kind}) and the wait of the vehicle at x_g", fontsize=9)
    return {"wait": waits, "waits_at_release": at_release, "length": length, "queue": kind}


def _length_panel(ax, traj: Trajectories, site: str, kind: str) -> pd.DataFrame | None:
    """The queue's length against time (None, and a note, for an unlimited queue)."""
    length = None
    if traj.queue is not None and kind != "unlimited":
        length = traj.queue[traj.queue["site"] == site][["time", "length"]].reset_index(drop=True)
        ax.step(length["time"], length["length"], where="post", color="tab:blue", linewidth=0.8)
    else:
        ax.text(0.5, 0.5, "unlimited queue (ramp demand 0): a head always waits at x_g, no length",
                transform=ax.transAxes, ha="center", va="center", fontsize=8)  # fmt: skip
    ax.set_ylabel("queue [veh]")
    return length


def _wait_panel(ax, waits: pd.DataFrame, at_release: pd.DataFrame) -> None:
    """Each head's wait, a straight line from 0 to its release (or the last step seen), and
    the wait at each release."""
    ends = at_release.set_index("vehicle")
    segments = []
    for vid, rows in waits.groupby("vehicle", sort=False):
        t_end, w_end = (
            (ends.at[vid, "time"], ends.at[vid, "wait"]) if vid in ends.index else rows.iloc[-1][["time", "wait"]]
        )
        segments.append([(float(rows["time"].iloc[0]), 0.0), (float(t_end), float(w_end))])
    ax.add_collection(LineCollection(segments, colors="tab:red", linewidths=0.8))
    ax.autoscale_view()
    ax.scatter(at_release["time"], at_release["wait"], s=8, color="tab:red", zorder=3, label="release")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_ylabel("head-of-queue wait [s]")
    ax.set_xlabel("t [s]")
