"""The release rule's scan of the AV lane (Eqs. 8-11), with the skip-ahead of
:func:`sumo_hov.merge.release_lookahead` (docs/PERFORMANCE.md)."""

from __future__ import annotations

from dataclasses import dataclass

from sumo_hov.config import ModelParams
from sumo_hov.merge import hold_time, pair_releases, release_lookahead, release_pair


@dataclass(frozen=True)
class _Skip:
    """Decision ticks for which the pairs cruising at v_max cannot release, valid for one
    waiting vehicle and one line-up, with the vehicles read and those that were active."""

    ticks: int
    vid: str
    ids: tuple[str, ...]
    n: int
    watched: frozenset[int]


class ReleaseScan:
    """Finds the pair (b, a) of the AV lane that lets a site's waiting vehicle go."""

    def __init__(self, s0: float, hold_x: float, p: ModelParams, tick_advance: float):
        self.s0, self.hold_x, self.p = s0, hold_x, p
        self._t_m = hold_time(hold_x, p)
        self._tick_advance = tick_advance * (1.0 + 1e-9)
        """Largest advance of a vehicle at v_max between two decision ticks [m]."""
        self._skip: _Skip | None = None

    def find(self, view, vid: str) -> int | None:
        """Index of b of the releasing pair nearest the merge region, or None.

        At a full evaluation, :func:`release_lookahead` tells for how many decision ticks
        the pairs of vehicles cruising at v_max cannot release. Until then, and while the
        line-up stays and no other vehicle there becomes active, only the pairs with a
        vehicle that was active are evaluated (exactly); the others are known not to release.
        """
        skip = self._skip
        if skip is not None:
            if (
                skip.ticks > 0
                and skip.vid == vid
                and skip.ids is view.ids
                and view.active_below(skip.n) <= skip.watched
            ):
                self._skip = _Skip(skip.ticks - 1, skip.vid, skip.ids, skip.n, skip.watched)
                return self._among(view, skip.watched, skip.n)
            self._skip = None
        xs, vs = view.upstream_of(self.s0)
        pair = release_pair(xs, vs, self.hold_x, self.p)
        if pair is None and view.active_ids is not None:
            n = len(xs)
            watched = view.active_below(n)
            pairs = {j for i in watched for j in (i - 1, i)}
            ahead = release_lookahead(xs, self.p.v_max, self.hold_x, self.p, leave_out=pairs)
            ticks = int(min(ahead / self._tick_advance, 1e9))
            if ticks > 0:
                self._skip = _Skip(ticks, vid, view.ids, n, watched)
        return pair

    def _among(self, view, watched: frozenset[int], n: int) -> int | None:
        """The pair nearest the merge region, among those with a watched vehicle, that releases."""
        s0, t_m, p = self.s0, self._t_m, self.p
        for i in sorted({j for k in watched for j in (k - 1, k) if 0 <= j < n - 1}, reverse=True):
            x_b = view.x(i) - s0
            if x_b < 0.0 and pair_releases(x_b, view.v(i), view.x(i + 1) - s0, view.v(i + 1), t_m, p):
                return i
        return None
