"""The AV lane after a step, read lazily through the getters a session hands out (no SUMO import)."""

from __future__ import annotations

from bisect import bisect_left


class LaneView:
    """The AV lane after a step: its line-up (vehicles in increasing s) and, read from SUMO
    on first use, each vehicle's s and speed. A vehicle that is not active cruises at
    exactly v_max, so its speed needs no read."""

    __slots__ = ("ids", "index", "active_ids", "_counts", "_offsets", "_x", "_v", "_position", "_speed", "_v_max")

    def __init__(self, ids, index, counts, offsets, getters, v_max: float, active_ids=None):
        """``getters`` are the session's position and speed getters (:meth:`Session.getters`)."""
        self.ids: tuple[str, ...] = ids
        self.index: dict[str, int] = index
        self.active_ids: set[str] | None = active_ids
        """The active vehicles at the start of the step (None: treat all as active, read every speed)."""
        self._counts = counts
        self._offsets = offsets
        self._x: dict[int, float] = {}
        self._v: dict[int, float] = {}
        self._position, self._speed = getters[0], getters[1]
        self._v_max = v_max

    def x(self, i: int) -> float:
        """s of the front bumper of vehicle ``i`` [m]: lane position plus its lane's offset."""
        x = self._x.get(i)
        if x is None:
            lane, first = 0, self._counts[0]
            while i >= first:
                lane += 1
                first += self._counts[lane]
            x = self._x[i] = self._position(self.ids[i]) + self._offsets[lane]
        return x

    def v(self, i: int) -> float:
        """Speed of vehicle ``i`` [m/s]."""
        v = self._v.get(i)
        if v is None:
            vid = self.ids[i]
            if self.active_ids is not None and vid not in self.active_ids:
                return self._v_max  # settled: it cruises at exactly v_max
            v = self._v[i] = self._speed(vid)
        return v

    def read(self, indices: list[int]) -> tuple[dict[int, float], dict[int, float]]:
        """s and speed of the vehicles ``indices`` (increasing), as {index: value}."""
        cache, vcache, ids, counts, offsets = self._x, self._v, self.ids, self._counts, self._offsets
        position, speed, settled = self._position, self._speed, self.active_ids
        lane, end = 0, counts[0]
        for i in indices:
            if i not in cache:
                while i >= end:
                    lane += 1
                    end += counts[lane]
                cache[i] = position(ids[i]) + offsets[lane]
            if i not in vcache:
                if settled is not None and ids[i] not in settled:
                    vcache[i] = self._v_max  # settled: it cruises at exactly v_max
                else:
                    vcache[i] = speed(ids[i])
        return cache, vcache

    def first_at_or_after(self, x: float, s0: float) -> int:
        """Index of the first vehicle with s - s0 >= x (len(ids) if none), by bisection."""
        return bisect_left(range(len(self.ids)), x, key=lambda i: self.x(i) - s0)
