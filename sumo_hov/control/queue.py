"""A site's ramp queue: which vehicle stands at x_g next, and how many wait behind it.

*Managed* (the generated scenarios): the queue is virtual and only its head exists in
SUMO; the head is added at x_g when it is needed, from an unlimited supply or from Poisson
arrivals. *Demand* (a user's corridor): the user's ramp vehicles drive to a SUMO stop at
x_g; the head is the first of them standing there.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sumo_hov.control.commands import AddVehicle, Command, KeepLane, StopAt
from sumo_hov.control.geometry import MergeSite
from sumo_hov.control.records import Attempt, Phase, SiteStats

_TOL = 1e-9


class RampQueue:
    """The queue of one site. ``stopped_at(vid, lane)`` tells whether a vehicle of the user's
    demand stands at its stop on ``lane`` (demand mode only)."""

    def __init__(self, site: MergeSite, arrivals: np.ndarray | None, stopped_at: Callable[[str, str], bool]):
        self.site = site
        self._stopped_at = stopped_at
        self._at_stop: set[str] | None = None
        self._arrivals = None if arrivals is None else list(np.sort(arrivals))
        self._next_arrival = 0
        self.placed = 0
        """Vehicles a managed queue has placed at x_g so far."""
        self._waiting: list[tuple[str, float]] = []  # demand mode: (ramp vehicle, departure), in order
        self.managed = site.queue != "demand"
        """Whether the controller places the heads (else: the user's demand, held by SUMO stops)."""
        self.sampled = not (self._arrivals is None and self.managed)
        """Whether the queue has a length to sample (an unlimited managed queue has none)."""

    def register(self, vid: str, t: float) -> list[Command]:
        """Demand mode: a ramp vehicle of the user's demand departed; it will stop at x_g."""
        self._waiting.append((vid, t))
        return [KeepLane(vid), StopAt(vid, self.site.hold_lane, self.site.hold_pos)]  # SUMO must not merge it

    def forget(self, vid: str) -> None:
        """A vehicle left the network: it no longer queues here."""
        self._waiting = [(v, t) for v, t in self._waiting if v != vid]

    def watch_stops(self, at_stop: set[str]) -> None:
        """Tell stopped vehicles by ``at_stop`` (the vehicles standing at their hold point,
        kept by the controller from SUMO's stop events) instead of asking SUMO every tick."""
        self._stopped_at = lambda vid, lane: vid in at_stop
        self._at_stop = at_stop

    def left_stop(self, vid: str) -> None:
        """A released vehicle no longer stands at its stop."""
        if self._at_stop is not None:
            self._at_stop.discard(vid)

    def last_waiting(self) -> str | None:
        """Demand mode: the last vehicle on its way to x_g or queued there (None: none)."""
        return self._waiting[-1][0] if self._waiting else None

    def waiting_ids(self) -> list[str]:
        """Demand mode: the vehicles on their way to x_g or queued there, in order."""
        return [vid for vid, _ in self._waiting]

    def length(self, t: float) -> int:
        """Vehicles that have arrived at the ramp and are not yet placed at x_g."""
        if not self.managed:
            return len(self._waiting)
        if self._arrivals is None:
            return 1
        while self._next_arrival < len(self._arrivals) and self._arrivals[self._next_arrival] <= t + _TOL:
            self._next_arrival += 1
        return self._next_arrival - self.placed

    def next_head(self, t: float) -> tuple[Attempt | None, list[Command]]:
        """The next vehicle at x_g: placed there (managed) or found stopped there (demand);
        None if the queue is empty or its head is not there yet."""
        if self.length(t) <= 0:
            return None, []
        site = self.site
        if not self.managed:
            head, departed = self._waiting[0]
            if not self._stopped_at(head, site.hold_lane):
                return None, []
            self._waiting.pop(0)
            return Attempt(vid=head, queued_at=departed, head_at=t, phase=Phase.WAITING), []
        vid = f"{site.name}.{self.placed}"
        queued = t if self._arrivals is None else float(self._arrivals[self.placed])
        self.placed += 1
        return Attempt(vid=vid, queued_at=queued), [
            AddVehicle(vid, site.ramp_route, site.ramp_type, 0, site.hold_pos, 0.0)
        ]

    def sample(self, t: float, heads: int, stats: SiteStats) -> None:
        """Add one sample of the queue length (``heads`` placed or waiting at x_g) to ``stats``."""
        if not self.sampled:
            return  # an unlimited queue has no length
        waiting = self.length(t) + heads
        stats.queue_samples += 1
        stats.queue_sum += waiting
        stats.queue_max = max(stats.queue_max, waiting)
