"""AVs whose route leaves the AV lane (docs/PLUGIN.md, *AVs that join and leave*; docs/MODEL.md,
decision 22): where each must have left it, the start of its leave, the room it has left.

When an AV is taken over, :class:`AvPath` finds the end of the last AV-lane lane its route can
use. ``handback_distance`` before that point :class:`Leaving` starts its leave: SUMO's gap checks
get ``leave_decel``, the ACC loop keeps its speed above a floor, and at every decision tick SUMO
is asked for the lane change, which it carries out where the gaps are safe. Once off the AV lane
the AV is handed back (:mod:`sumo_hov.control.admission`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from sumo_hov.control.policing import ControlError
from sumo_hov.model.kinematics import absorbed_speed_difference, stopping_point
from sumo_hov.model.params import ModelParams

LEAVE_SHARE = 0.75
"""Share of the speed difference Eq. (1) absorbs (:func:`absorbed_speed_difference`) by which a
leaving AV may slow below v_max: its floor (v_max - 9.2 m/s for Table 1)."""


class LeavingPort(Protocol):
    """What leaving AVs need of the session."""

    def route_ahead(self, vid: str) -> tuple[str, ...]:
        """The edges of a vehicle's route from the one it is on."""

    def exit_side(self, vid: str, decel: float) -> tuple[int, float]:
        """Prepare a vehicle's leave: (its side, +1 left, -1 right, 0 none; its decel before)."""

    def request_lane_change(self, vid: str, side: int, duration: float) -> None:
        """Ask SUMO for a lane change to ``side`` where it is safe."""

    def side_lane(self, vid: str, side: int) -> tuple[float, list[tuple[float, float]]]:
        """(its lane position, [(lane position, speed)] of the vehicles on the lane at ``side``)."""


class AvPath:
    """The AV lane's normal lanes by edge, for finding where a route leaves it.

    Args:
        lanes, offsets: the AV lane's lanes from upstream and the s of each one's start.
        lane_length: lane -> its length [m] (read once per lane here).
        lane_links: lane -> its connections, each a sequence whose first item is the lane it
            leads to (read once per lane, when a route first asks).
    """

    def __init__(
        self, lanes: tuple[str, ...], offsets: tuple[float, ...], lane_length: Callable[[str], float],
        lane_links: Callable[[str], list],
    ):  # fmt: skip
        normal = [(lane, s) for lane, s in zip(lanes, offsets, strict=True) if not lane.startswith(":")]
        self.lane_of = {lane.rpartition("_")[0]: lane for lane, _ in normal}
        self.next_edge = {
            a.rpartition("_")[0]: b.rpartition("_")[0] for (a, _), (b, _) in zip(normal, normal[1:], strict=False)
        }
        self._end = {}
        for lane, s in normal:
            self._end[lane.rpartition("_")[0]] = s + lane_length(lane)
        self._lane_links = lane_links
        self._links: dict[str, frozenset[str]] = {}

    def leave_point(self, route: tuple[str, ...]) -> float | None:
        """s of the end of the last AV-lane lane an AV with the route ``route`` ahead can
        drive on before it must have left the AV lane; None if it can stay on the AV lane to
        its destination or to the AV lane's end."""
        for k, edge in enumerate(route):
            if edge not in self.lane_of:
                continue
            nxt = route[k + 1] if k + 1 < len(route) else None
            if nxt is None or nxt == self.next_edge.get(edge):
                continue
            if self._drives_off(route, k):
                return None  # drives off the AV lane by connections: no lane change to ask for
            return self._end[edge]
        return None

    def _drives_off(self, route: tuple[str, ...], k: int) -> bool:
        """Whether the route's edge after ``route[k]`` (the first it takes off the AV lane) is
        reached by connections alone from the AV lane's lane of ``route[k]`` or of an edge before
        it on the AV lane: directly (the AV lane's end, an exit from its own lane), or through a
        lane that splits off at a junction (netconvert's off-ramps: the AV lane's lane leads both
        to the through lane and to the exit's deceleration lane beside it)."""
        for j in range(k, -1, -1):
            if route[j] not in self.lane_of:
                break
            reach = {self.lane_of[route[j]]}
            for edge in route[j + 1 : k + 2]:
                reach = {lane for here in reach for lane in self._links_of(here) if lane.rpartition("_")[0] == edge}
            if reach:
                return True
        return False

    def _links_of(self, lane: str) -> frozenset[str]:
        """The lanes ``lane`` leads to by its connections."""
        links = self._links.get(lane)
        if links is None:
            links = frozenset(link[0] for link in self._lane_links(lane))
            self._links[lane] = links
        return links


class Leaving:
    """The AVs that must leave the AV lane, from their take-over until they are off it.

    Args:
        port: the session's calls for leaving AVs.
        path: the AV lane's lanes (:class:`AvPath`).
        p: the model's parameters (the floor speed, the stopping point).
        request_every: the decision interval [s], the time SUMO is given for each lane change.
        floors: the ACC loop's dict of leaving AVs -> the lowest speed they may slow to (shared).
        handback_distance: how far before its last point a leave starts [m].
        leave_decel: the deceleration SUMO assumes of a leaving AV in its gap checks [m/s^2].
    """

    def __init__(
        self, port: LeavingPort, path: AvPath, p: ModelParams, request_every: float, floors: dict[str, float],
        handback_distance: float, leave_decel: float,
    ):  # fmt: skip
        self._port, self._path, self._p, self._duration = port, path, p, request_every
        self.floors = floors
        self.handback_distance = handback_distance
        self.leave_decel = leave_decel
        """Deceleration [m/s^2] SUMO assumes of a leaving AV when it checks the gaps of its lane
        change (SUMO's passenger-car default; the vType's decel, often d_max, blocks most changes)."""
        self._floor = p.v_max - LEAVE_SHARE * absorbed_speed_difference(p)
        self.planned: dict[str, float] = {}  # AV -> s of the end of the last AV-lane lane it may use
        self._end: dict[str, float] = {}  # the same for AVs asked to change lanes
        self.side: dict[str, int] = {}  # those AVs -> the side they change to (+1 left, -1 right)
        self._decel: dict[str, float] = {}  # those AVs -> their decel before, to give back
        self.leavers = 0
        """AVs whose route leaves the AV lane, given SUMO's lane changing back to leave it."""

    def plan(self, vid: str) -> None:
        """An AV was taken over: note where it must have left the AV lane, if its route leaves it."""
        leave_at = self._path.leave_point(self._port.route_ahead(vid))
        if leave_at is not None:
            self.planned[vid] = leave_at

    def start(self, view, active: set[str], tick: bool) -> None:
        """Start the leave of every AV within ``handback_distance`` of the end of the last
        AV-lane lane its route can use (it becomes ``active``), and at a decision ``tick`` ask
        SUMO for every leaving AV's lane change: the controller keeps its speed until it has
        left the AV lane (then SUMO drives it)."""
        index = view.index
        for vid, s_end in list(self.planned.items()):
            i = index.get(vid)
            if i is not None and view.x(i) >= s_end - self.handback_distance:
                del self.planned[vid]
                self.floors[vid] = self._floor
                self._end[vid] = s_end
                self.side[vid], self._decel[vid] = self._port.exit_side(vid, self.leave_decel)
                active.add(vid)
                self.leavers += 1
        if self.floors and tick:
            for vid, side in self.side.items():  # asked again every tick: SUMO changes when it is safe
                if not side:  # not known on a junction's internal lane: asked again on the next lane
                    side = self.side[vid] = self._port.exit_side(vid, self.leave_decel)[0]
                self._port.request_lane_change(vid, side, self._duration)

    def check(self, view) -> None:
        """A leaving AV still on the AV lane where it would have to brake harder than d_max
        to stop D before the end of its last lane stops the run: SUMO found no gap for it, and
        stopping it on the AV lane would endanger the AVs behind it (docs/PLUGIN.md)."""
        index, p = view.index, self._p
        for vid in self.floors:
            i = index.get(vid)
            if i is None:
                continue
            v, s_end = view.v(i), self._end[vid]
            if stopping_point(view.x(i), v, p) > s_end:
                raise ControlError(
                    f"AV {vid!r} must leave the AV lane before s = {s_end:.0f} m, but SUMO found no gap to "
                    f"change lanes in the last {self.handback_distance:.0f} m; stopping it on the AV lane would "
                    "endanger the AVs behind it: give it more room (handback_distance) or less traffic beside"
                )

    def left(self, vid: str) -> float | None:
        """``vid`` is off the AV lane: forget its leave. Returns its decel from before its leave
        started (to give back), None if it had not started one."""
        self.planned.pop(vid, None)
        self.floors.pop(vid, None)
        self._end.pop(vid, None)
        self.side.pop(vid, None)
        return self._decel.pop(vid, None)

    def beside(self, vid: str) -> tuple[float, list[tuple[float, float]]]:
        """What a leaving AV sees of the lane it changes to (:meth:`LeavingPort.side_lane`)."""
        return self._port.side_lane(vid, self.side.get(vid, 0))
