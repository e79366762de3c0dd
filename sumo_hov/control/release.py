"""The release rule's scan of the AV lane (Eqs. 8-11, with the open lane of decision 21),
bounded to the window of the AV lane that can matter, with the skip-ahead of
:func:`sumo_hov.model.release.release_lookahead` (docs/PERFORMANCE.md).

**The window.** A pair (b, a) can release only if a reaches x = 0 before m could, with Eq.
(11a)'s margin: at any speed up to v_max that needs x_a > x* (:func:`release_window`). So
only the vehicles with x >= x* - WINDOW_MARGIN, the one behind the first of them (its b), and
those up to the first at or past x = 0 are read; a pair further upstream needs to advance by
more than WINDOW_MARGIN before it could release, which caps the skip-ahead. The result is the
full scan's, pair for pair (tested against the all-pairs definition on random line-ups); the
work per evaluation no longer grows with the corridor's length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sumo_hov.model.params import ModelParams
from sumo_hov.model.release import Arrival, pair_releases, release_lookahead, release_pair, release_window

WINDOW_MARGIN = 200.0
"""[m] How far upstream of x* the window starts (a skip-ahead lasts at most this advance)."""


@dataclass(frozen=True)
class _Skip:
    """Decision ticks for which the pairs cruising at v_max cannot release, valid for one
    waiting vehicle and one window of the line-up (its vehicles, and whether it began with
    the lane's first vehicle), with the vehicles that were active in it."""

    ticks: int
    vid: str
    window: tuple[str, ...]
    first: bool
    last: bool
    """Whether the window ended with the lane's last vehicle (a vehicle appearing ahead of it
    would form pairs the skip did not see)."""
    watched: frozenset[int]


class ReleaseScan:
    """Finds the pair (b, a) of the AV lane that lets a site's waiting vehicle go.

    ``edge`` is the x of the AV lane's upstream end, where the open lane's virtual b stands;
    None for the paper's pairs only.
    """

    def __init__(
        self, s0: float, hold_x: float, p: ModelParams, tick_advance: float, edge: float | None = None,
        arrival: Arrival | None = None,
    ):  # fmt: skip
        self.s0, self.hold_x, self.p, self.edge = s0, hold_x, p, edge
        self.arrival = arrival if arrival is not None else Arrival.paper(hold_x, p)
        self.window_start = release_window(p.v_max, p, self.arrival) - WINDOW_MARGIN
        """x from which vehicles are read (only vehicles downstream of it, and the b of the
        first of them, can form a releasing pair now)."""
        self._tick_advance = tick_advance * (1.0 + 1e-9)
        """Largest advance of a vehicle at v_max between two decision ticks [m]."""
        self._skip: _Skip | None = None
        self.evaluations = 0
        """Full evaluations of the window so far (the others were skipped exactly)."""
        self.scanned = 0
        """Vehicles read by the full evaluations so far."""

    def find(self, view, vid: str) -> tuple[str | None, str | None] | None:
        """(b, a) of the releasing pair nearest the merge region, or None; a virtual
        vehicle of the open lane is None.

        At a full evaluation, :func:`release_lookahead` tells for how many decision ticks
        the pairs of vehicles cruising at v_max cannot release. Until then, and while the
        window keeps its vehicles and no other vehicle there becomes active, only the pairs
        with a vehicle that was active are evaluated (exactly); the others are known not to
        release.
        """
        skip = self._skip
        if skip is not None:
            i0 = self._still(view, skip, vid)
            if i0 is not None:
                self._skip = _Skip(skip.ticks - 1, vid, skip.window, skip.first, skip.last, skip.watched)
                return self._named(view, i0, self._among(view, i0, skip))
            self._skip = None
        i0, xs, vs = self._window(view)
        n = len(xs)
        p, arrival = self.p, self.arrival
        edge = self.edge if i0 == 0 else None  # the virtual b only behind the lane's first vehicle
        ahead_open = self.edge is not None  # the virtual a: release_pair checks that x = 0 is not reached
        self.evaluations += 1
        self.scanned += n
        pair = release_pair(xs, vs, self.hold_x, p, edge, arrival, open_ahead=ahead_open)
        if pair is None and view.active_ids is not None:
            watched = self._active(view, i0, n)
            pairs = {j for i in watched for j in (i - 1, i)}
            ahead = release_lookahead(
                xs, p.v_max, self.hold_x, p, leave_out=pairs, edge=edge, arrival=arrival, open_ahead=ahead_open
            )
            ahead = min(ahead, WINDOW_MARGIN - 0.01)  # vehicles upstream of the window
            ticks = int(min(ahead / self._tick_advance, 1e9))
            if ticks > 0:
                self._skip = _Skip(ticks, vid, view.ids[i0 : i0 + n], i0 == 0, i0 + n == len(view.ids), watched)
        return self._named(view, i0, pair)

    def _window(self, view) -> tuple[int, list[float], list[float]]:
        """(index of its first vehicle, x and speeds) of the window: the b of the first
        vehicle at or past the window's start, up to the first vehicle at or past x = 0."""
        s0, ids = self.s0, view.ids
        n = len(ids)
        if n == 0:
            return 0, [], []
        i0 = max(view.first_at_or_after(self.window_start, s0) - 1, 0)
        end = min(view.first_at_or_after(0.0, s0), n - 1)
        index = range(i0, end + 1)
        return i0, [view.x(i) - s0 for i in index], [view.v(i) for i in index]

    @staticmethod
    def _active(view, i0: int, n: int) -> frozenset[int]:
        """Window indices of the active vehicles in the window."""
        if view.active_ids is None:
            return frozenset(range(n))
        index = view.index
        return frozenset(i - i0 for i in map(index.__getitem__, view.active_ids) if i0 <= i < i0 + n)

    def _still(self, view, skip: _Skip, vid: str) -> int | None:
        """The window's first index if the skip still holds, else None."""
        if skip.ticks <= 0 or skip.vid != vid or not skip.window:
            return None
        i0 = view.index.get(skip.window[0])
        n = len(skip.window)
        if i0 is None or (skip.first and i0 != 0) or view.ids[i0 : i0 + n] != skip.window:
            return None
        if skip.last and i0 + n != len(view.ids):
            return None
        if not self._active(view, i0, len(skip.window)) <= skip.watched:
            return None
        return i0

    @staticmethod
    def _named(view, i0: int, pair: int | None) -> tuple[str | None, str | None] | None:
        if pair is None:
            return None
        ids, i = view.ids, i0 + pair
        return (ids[i] if pair >= 0 else None, ids[i + 1] if i + 1 < len(ids) else None)

    def _among(self, view, i0: int, skip: _Skip) -> int | None:
        """The pair nearest the merge region, among those with a watched vehicle, that
        releases, in :func:`release_pair`'s order (real pairs, then the open lane's); as a
        window index."""
        s0, arr, p, edge = self.s0, self.arrival, self.p, self.edge
        t_m, v_m0, n = arr.t_m, arr.v_m0, len(skip.window)
        candidates = {j for k in skip.watched for j in (k - 1, k)}
        for i in sorted((j for j in candidates if 0 <= j < n - 1), reverse=True):
            g = i0 + i
            x_b = view.x(g) - s0
            if x_b < 0.0 and pair_releases(x_b, view.v(g), view.x(g + 1) - s0, view.v(g + 1), t_m, p, v_m0):
                return i
        if edge is None:
            return None
        last = n - 1
        if last in candidates and i0 + n == len(view.ids):  # the virtual a ahead of the lane's last
            x_b = view.x(i0 + last) - s0
            if x_b < 0.0 and pair_releases(x_b, view.v(i0 + last), math.inf, p.v_max, t_m, p, v_m0):
                return last
        if skip.first and -1 in candidates and pair_releases(edge, p.v_max, view.x(0) - s0, view.v(0), t_m, p, v_m0):
            return -1
        return None
