"""Pictures of one run from its trajectories (``sumo-hov show``; docs/PICTURES.md).

Three pictures per merge site, each as PNG and SVG, drawn from the run folder's
``fcd.parquet``, ``trace.parquet``, ``queue.parquet`` and ``events.csv``
(:mod:`sumo_hov.analysis.trajectories`):

- :func:`sumo_hov.analysis.time_space.time_space`: x against t on the AV lane, each vehicle a
  line coloured by speed, the ramp vehicles' paths from x_g, and the releases, merges, failed
  merges and Appendix A episodes of events.csv;
- :func:`sumo_hov.analysis.merge_picture.merge_picture`: one merge
  (:func:`sumo_hov.analysis.merges.merge_window`): speed and acceleration of a, b and m against
  time, with S_a, S_b (Eq. 4) and the rule that set each one's a^d;
- :func:`sumo_hov.analysis.queue_picture.queue_picture`: the queue length and the
  head-of-queue wait against time.

Every figure-building function returns the data it drew, so its content can be checked
without reading the image; :func:`draw_run` draws a whole run folder.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from sumo_hov.analysis.drawing import plt, save_figure
from sumo_hov.analysis.merge_picture import merge_picture
from sumo_hov.analysis.merges import merge_window, site_events
from sumo_hov.analysis.queue_picture import queue_picture
from sumo_hov.analysis.time_space import fcd_span, time_space
from sumo_hov.analysis.trajectories import NoTrajectoriesError, Trajectories, load

DETAIL_SPAN = 300.0
"""[s] The time span of the time-space diagram's detail panel (around the merge drawn)."""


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
    fig = _time_space_figure(traj, site, window, data)
    files += save_figure(fig, out_dir / f"time_space-{site}")
    if has_merges:
        fig = plt.figure(figsize=(10, 10), layout="constrained")
        data["merge"] = merge_picture(traj, site, window, fig)
        files += save_figure(fig, out_dir / f"merge-{site}")
    elif merge is not None:
        raise IndexError(f"--merge {merge}: site {site!r} has no merges")
    if not traj.controller:  # SUMO's own merging: no controller queue (SUMO's insertion queue is not recorded)
        return data, files
    fig = plt.figure(figsize=(10, 5), layout="constrained")
    data["queue"] = queue_picture(traj, site, fig)
    files += save_figure(fig, out_dir / f"queue-{site}")
    return data, files


def _time_space_figure(traj: Trajectories, site: str, window: dict[str, Any] | None, data: dict):
    """The whole run's time-space diagram, and for a long run the detail panel around the
    merge drawn (its data into ``data``); the figure."""
    t_min, t_max = fcd_span(traj.fcd[traj.fcd["site"] == site])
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
    return fig


def draw_run(run_dir: Path, out_dir: Path, merge: int | None = None, site: str | None = None) -> dict[str, Any]:
    """Draw every site's pictures (or only ``site``'s) of a run folder written with
    ``--fcd`` (or :func:`sumo_hov.analysis.trajectory_files.write_trajectories`) into ``out_dir``.

    Returns ``{"sites": {site: {"time_space": ..., "merge": ..., "queue": ...}}, "files":
    {site: [paths]}}``, each entry the data a figure drew (:func:`time_space`,
    :func:`merge_picture`, :func:`queue_picture`).

    Raises:
        sumo_hov.analysis.trajectories.NoTrajectoriesError: not a finished run folder, or no trajectories.
    """
    traj = load(Path(run_dir))
    names = [s["name"] for s in traj.sites]
    if site is not None and site not in names:
        raise NoTrajectoriesError(f"--site {site}: the run's sites are {', '.join(names)}")
    out, fresh = {"sites": {}, "files": {}}, not Path(out_dir).exists()
    for name in names if site is None else [site]:
        try:
            out["sites"][name], out["files"][name] = draw_site(traj, name, out_dir, merge)
        except IndexError as err:  # e.g. --merge beyond the site's merges: nothing is left behind
            if fresh:
                shutil.rmtree(out_dir, ignore_errors=True)
            raise NoTrajectoriesError(str(err)) from None
    return out
