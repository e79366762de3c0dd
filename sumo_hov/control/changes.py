"""When the AV lane's line-up must be read from SUMO again, and reading it.

The line-up changes only by departures, arrivals, merges, and vehicles driving on from lanes
outside the AV lane: when none of these happened, the per-lane counts tell all (vehicles keep
their order along the lanes). A vehicle that drives off the AV lane (its end, a direct exit)
leaves the lane it was on: those lanes are watched too, so that a join by lane change in the
same step cannot hide it. A vehicle that changed onto a lane in the last step is listed out of
order by SUMO: then the lanes are read sorted by position.
"""

from __future__ import annotations

from collections.abc import Callable, Sized
from typing import Protocol


class LineUpPort(Protocol):
    """What reading the line-up needs of the session."""

    def lane_counts(self, lanes: tuple[str, ...]) -> list[int]:
        """How many vehicles are on each lane."""

    def lane_ids(self, lane: str) -> tuple[str, ...]:
        """The vehicles on one lane."""

    def lane_vehicles(self, lanes: tuple[str, ...]) -> tuple[tuple[str, ...], list[int]]:
        """Every vehicle on ``lanes`` lane by lane, and how many are on each."""

    def lane_vehicles_in_order(self, lanes: tuple[str, ...]) -> tuple[tuple[str, ...], list[int]]:
        """The same, each lane's vehicles sorted by lane position."""


class LineUpChanges:
    """Reads the line-up only when it may have changed.

    Args:
        port: the session's lane reads.
        lanes: the AV lane's lanes from upstream.
        entry_lanes: those of ``lanes`` a vehicle can drive onto from outside the AV lane.
        exit_lanes: those from which a vehicle can drive off the AV lane.
        always: read the line-up at every step (when settled AVs are not skipped).
        merging: whether a ramp vehicle was told to change into the AV lane at the last step.
        leaving: the AVs that are leaving the AV lane (they may change off at any step).
        may_join: whether a new line-up holds a vehicle that came neither by departure nor
            by a merge (so it may be listed out of order).
    """

    def __init__(
        self, port: LineUpPort, lanes: tuple[str, ...], entry_lanes: tuple[str, ...], exit_lanes: tuple[str, ...],
        always: bool, merging: Callable[[], bool], leaving: Sized, may_join: Callable[[tuple[str, ...]], bool],
    ):  # fmt: skip
        self._port, self._lanes, self._always = port, lanes, always
        self._entry_lanes, self._exit_lanes = entry_lanes, exit_lanes
        self._merging, self._leaving, self._may_join = merging, leaving, may_join
        self._entered: tuple = ()  # the vehicles on each entry lane at the last step
        self._exited: tuple = ()  # the same for the exit lanes
        self.may_change = True
        """Whether vehicles departed or arrived in the last step (set by the controller)."""

    def read(self, known: tuple[str, ...]) -> tuple[tuple[str, ...], list[int]]:
        """The line-up after the last step and the vehicles on each lane; ``known`` (the
        line-up of the step before) as it is when nothing can have changed."""
        port, lanes = self._port, self._lanes
        counts = port.lane_counts(lanes)
        entered = tuple(map(port.lane_ids, self._entry_lanes)) if self._entry_lanes else ()
        exited = tuple(map(port.lane_ids, self._exit_lanes)) if self._exit_lanes else ()
        if (
            self.may_change
            or sum(counts) != len(known)
            or self._leaving
            or self._always
            or entered != self._entered
            or exited != self._exited
            or self._merging()
        ):
            ids, counts = port.lane_vehicles(lanes)
            if ids != known and (self._leaving or self._may_join(ids)):
                ids, counts = port.lane_vehicles_in_order(lanes)
        else:
            ids = known
        self._entered, self._exited = entered, exited
        return ids, counts
