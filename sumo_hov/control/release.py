"""The release rule's scan of the AV lane (Eqs. 8-11, with the open lane of decision 21),
with the skip-ahead of :func:`sumo_hov.merge.release_lookahead` (docs/PERFORMANCE.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from sumo_hov.config import ModelParams
from sumo_hov.merge import Arrival, pair_releases, release_lookahead, release_pair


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
    """Finds the pair (b, a) of the AV lane that lets a site's waiting vehicle go.

    ``edge`` is the x of the AV lane's upstream end (-s0), where the open lane's virtual b
    stands; None for the paper's pairs only.
    """

    def __init__(
        self, s0: float, hold_x: float, p: ModelParams, tick_advance: float, edge: float | None = None,
        arrival: Arrival | None = None,
    ):  # fmt: skip
        self.s0, self.hold_x, self.p, self.edge = s0, hold_x, p, edge
        self.arrival = arrival if arrival is not None else Arrival.paper(hold_x, p)
        self._tick_advance = tick_advance * (1.0 + 1e-9)
        """Largest advance of a vehicle at v_max between two decision ticks [m]."""
        self._skip: _Skip | None = None

    def find(self, view, vid: str) -> tuple[str | None, str | None] | None:
        """(b, a) of the releasing pair nearest the merge region, or None; a virtual
        vehicle of the open lane is None.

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
                return self._named(view, self._among(view, skip.watched, skip.n))
            self._skip = None
        xs, vs = view.upstream_of(self.s0)
        p, edge, arrival = self.p, self.edge, self.arrival
        pair = release_pair(xs, vs, self.hold_x, p, edge, arrival)
        if pair is None and view.active_ids is not None:
            n = len(xs)
            watched = view.active_below(n)
            pairs = {j for i in watched for j in (i - 1, i)}
            ahead = release_lookahead(xs, p.v_max, self.hold_x, p, leave_out=pairs, edge=edge, arrival=arrival)
            ticks = int(min(ahead / self._tick_advance, 1e9))
            if ticks > 0:
                self._skip = _Skip(ticks, vid, view.ids, n, watched)
        return self._named(view, pair)

    @staticmethod
    def _named(view, pair: int | None) -> tuple[str | None, str | None] | None:
        if pair is None:
            return None
        ids = view.ids
        return (ids[pair] if pair >= 0 else None, ids[pair + 1] if pair + 1 < len(ids) else None)

    def _among(self, view, watched: frozenset[int], n: int) -> int | None:
        """The pair nearest the merge region, among those with a watched vehicle, that
        releases, in :func:`release_pair`'s order (real pairs, then the open lane's)."""
        s0, arr, p, edge = self.s0, self.arrival, self.p, self.edge
        t_m, v_m0 = arr.t_m, arr.v_m0
        candidates = {j for k in watched for j in (k - 1, k)}
        for i in sorted((j for j in candidates if 0 <= j < n - 1), reverse=True):
            x_b = view.x(i) - s0
            if x_b < 0.0 and pair_releases(x_b, view.v(i), view.x(i + 1) - s0, view.v(i + 1), t_m, p, v_m0):
                return i
        if edge is None:
            return None
        last = n - 1
        if last in candidates and n == len(view.ids) and n > 0:  # virtual a ahead of the last
            x_b = view.x(last) - s0
            if x_b < 0.0 and pair_releases(x_b, view.v(last), math.inf, p.v_max, t_m, p, v_m0):
                return last
        if -1 in candidates and n > 0 and pair_releases(edge, p.v_max, view.x(0) - s0, view.v(0), t_m, p, v_m0):
            return -1
        return None
