"""The controller's own per-vehicle states inside the trajectory window (``run --fcd``).

SUMO's floating-car data (FCD) give every vehicle's lane, position and speed, once a second;
what only the controller knows is kept here, one row per (time, vehicle) it computed inside a
site's window, every step: x and the speed SUMO reported, the acceleration state a of Eq. (2)
at the start of the step, the desired acceleration a^d held over the step (after Eq. 3a and
every override) and the rule that set a^d (:data:`RULES`). An AV whose update was an exact
no-op (settled: at v_max with a = 0, docs/PERFORMANCE.md) has no row; its a is 0, its rule
``acc``, and it moves at v_max, so the FCD's samples give its x at every step exactly.

The recorder is pure (no SUMO, no files); :mod:`sumo_hov.analysis.trajectories` writes it as Parquet.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

RULES = {
    "acc": "Eq. (1) with Eq. (3a): the ACC law behind the leader (or free road)",
    "leave": "a leaving AV's cap towards a gap in the lane it changes to (docs/PLUGIN.md)",
    "eq13": "Eq. (13) on b: b brakes at d_max for m in a verified gap",
    "eq16": "Eq. (16) on b past L/2: b brakes at d_max",
    "appendix_a": "Appendix A: b brakes at d'_max behind the merged m",
    "hold": "m held at rest at x_g (a managed queue; waiting for the release rule, Eqs. 8-11)",
    "sumo": "m stands at its SUMO stop at x_g (the user's demand; waiting for the release rule)",
    "approach": "Eq. (12): m's approach from x_g to x = 0",
    "eq5": "Eq. (5): m follows a in a verified gap",
    "eq5+eq13": "Eq. (5) for m, with Eq. (13) on b",
    "eq14b": "Eq. (14b): m aims at the middle of the gap between a and b",
    "eq14c": "Eq. (14c): m aims at b's gap when only S_b < 0",
    "eq15": "Eq. (15) past L/2 with S_a < 0: m slows at d_max / 2",
    "merge": "the gate opened (S_a >= 0, S_b >= 0): m follows a (Eq. 5) and changes lanes",
}
"""Every value of the ``rule`` column, and what it means."""

COLUMNS = ("time", "vehicle", "site", "x", "v", "a", "a_des", "rule")
"""The trace table's columns: time [s], vehicle, site (name of the window), x [m] in that
site's x, v [m/s] (SUMO's speed as the controller read it), a [m/s^2] (Eq. 2's state at the
start of the step), a_des [m/s^2] (nan where no demand is computed: m held, or a ramp whose
speed limits bind), rule (:data:`RULES`)."""


@dataclass(frozen=True)
class Window:
    """The stretch of one site that is recorded: the AV lane for ``s_lo <= s <= s_hi`` and all
    of the site's ramp lanes."""

    site: str
    s0: float
    """s of the site's x = 0 [m]."""
    s_lo: float
    s_hi: float


def window_lanes(av_lanes: Mapping[str, float], s0: float, hold_x: float, merge_length: float) -> list[str]:
    """The AV-lane lanes (``av_lanes``: lane -> s of its start, in order) that overlap the
    stretch from x_g to x = L of a site at ``s0``: the edges FCD records for it."""
    ordered = sorted(av_lanes.items(), key=lambda kv: kv[1])
    lo, hi = s0 + hold_x, s0 + merge_length
    out = []
    for k, (lane, start) in enumerate(ordered):
        end = ordered[k + 1][1] if k + 1 < len(ordered) else math.inf
        if start < hi and end > lo:
            out.append(lane)
    return out


def window_of(site, av_lanes: Mapping[str, float]) -> Window:
    """The :class:`Window` of a :class:`sumo_hov.control.geometry.MergeSite`: from the start of the first
    AV-lane lane it needs to the end of the last one (:func:`window_lanes`)."""
    ordered = sorted(av_lanes.items(), key=lambda kv: kv[1])
    lanes = window_lanes(av_lanes, site.s0, site.hold_x, site.merge_length)
    starts = [s for _, s in ordered]
    last = starts.index(av_lanes[lanes[-1]])
    s_hi = starts[last + 1] if last + 1 < len(starts) else math.inf
    return Window(site.name, site.s0, av_lanes[lanes[0]], s_hi)


class Trace:
    """Rows of the controller's states inside the windows; the controller calls
    :meth:`av` from the ACC loop and :meth:`ramp` for each site's m."""

    def __init__(self, windows: Iterable[Window]):
        self.windows = tuple(windows)
        self.t = 0.0
        """Time of the step being recorded [s] (set by the controller)."""
        self.rows: list[tuple] = []
        self.override_rules: dict[str, str] = {}
        """b -> the rule of the override imposed on it at the last decision (eq13 or eq16)."""
        self.queue_rows: list[tuple[float, str, int]] = []
        """(time, site, vehicles queued at the ramp, the head included) at every decision tick
        of a site whose queue has a length (not an unlimited managed queue)."""

    def av(self, vid: str, s: float, v: float, a: float, a_des: float, a_eq1: float, a_capped: float,
           braking: bool) -> None:  # fmt: skip
        """An AV-lane vehicle at ``s`` (corridor coordinate) computed this step: its rule is
        :meth:`av_rule` of the demands ``a_eq1`` (Eqs. 1, 3a), ``a_capped`` (after a leave
        cap) and ``a_des`` (after overrides and Appendix A)."""
        for w in self.windows:
            if w.s_lo <= s <= w.s_hi:
                rule = self.av_rule(vid, a_eq1, a_capped, a_des, braking)
                self.rows.append((self.t, vid, w.site, s - w.s0, v, a, a_des, rule))
                return

    def ramp(self, site: str, vid: str, x: float, v: float, a: float, a_des: float, rule: str) -> None:
        """A site's ramp vehicle m at ``x`` (the site's x) commanded this step."""
        self.rows.append((self.t, vid, site, x, v, a, a_des, rule))

    def queue(self, site: str, t: float, length: int) -> None:
        """One sample of a site's queue length (the one SiteStats adds up)."""
        self.queue_rows.append((t, site, length))

    def av_rule(self, vid: str, a_eq1: float, a_capped: float, a_des: float, braking: bool) -> str:
        """Which rule set an AV's a^d: Appendix A braking, else an override (Eq. 13/16) if it
        lowered the demand, else a leave cap if it did, else the ACC law."""
        if braking:
            return "appendix_a"
        if a_des < a_capped:
            return self.override_rules.get(vid, "eq13")
        if a_capped < a_eq1:
            return "leave"
        return "acc"

    def columns(self) -> dict[str, list]:
        """The rows as columns (:data:`COLUMNS`)."""
        cols = list(zip(*self.rows, strict=True)) if self.rows else [()] * len(COLUMNS)
        return {name: list(col) for name, col in zip(COLUMNS, cols, strict=True)}
