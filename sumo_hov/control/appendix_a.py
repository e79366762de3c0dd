"""Appendix A: the watch on the follower b of each freshly merged vehicle m (decision 6)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from sumo_hov.model.appendix_a import appendix_a_release, appendix_a_trigger, appendix_a_watched
from sumo_hov.model.params import ModelParams


@dataclass
class Episode:
    """An Appendix A watch on the follower b of a freshly merged vehicle m."""

    m: str
    b: str
    braking: bool = False


class AppendixAWatch:
    """The open episodes of one site. ``emit(t, kind, vid, x, v, **extra)`` records events."""

    def __init__(self, s0: float, p: ModelParams, emit: Callable[..., None]):
        self.s0, self.p, self._emit = s0, p, emit
        self.episodes: list[Episode] = []

    def arm(self, m: str, b: str, dv: float) -> None:
        """m has merged in front of b, which is faster by ``dv``: watch b if the reading says so."""
        if appendix_a_watched(dv, self.p):
            self.episodes.append(Episode(m=m, b=b))

    def update(self, t: float, view) -> None:
        """Start and end braking episodes on the current AV-lane view (every decision tick)."""
        if not self.episodes:
            return
        kept = []
        for ep in self.episodes:
            i, j = view.index.get(ep.m), view.index.get(ep.b)
            if i is None or j is None or j != i - 1:
                if ep.braking:
                    self._emit(t, "appendix_a_end", ep.b, m=ep.m, reason="pair broken")
                continue
            x_m, v_m, x_b, v_b = view.x(i), view.v(i), view.x(j), view.v(j)
            if appendix_a_release(x_m, v_m, x_b, v_b, self.p):
                if ep.braking:
                    self._emit(t, "appendix_a_end", ep.b, float(x_b - self.s0), float(v_b), m=ep.m)
                continue
            if not ep.braking and appendix_a_trigger(x_m, v_m, x_b, v_b, self.p):
                ep.braking = True
                self._emit(t, "appendix_a_start", ep.b, float(x_b - self.s0), float(v_b), m=ep.m)
            kept.append(ep)
        self.episodes = kept

    def braking(self) -> Iterator[str]:
        """Vehicles b under Appendix A braking now."""
        return (ep.b for ep in self.episodes if ep.braking)
