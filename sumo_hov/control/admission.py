"""Taking control of AVs and giving it back (docs/PLUGIN.md, *What the controller does on your network*).

Only vehicles on the AV lane are driven. Each step's departures and arrivals are registered:
an AV that departs is taken over once it is seen on the AV lane, a placed ramp head is held at
x_g at once, a ramp vehicle of the user's demand goes to its site. A vehicle new to the line-up
(a departure, a merge, a join from another lane) is checked (:mod:`sumo_hov.control.policing`)
and taken over, its SUMO modes recorded; one that left the line-up alive gets them back.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from sumo_hov.control.leaving import Leaving
from sumo_hov.control.lineup import LineUp
from sumo_hov.control.policing import Policing
from sumo_hov.control.ramp_demand import RampDemand
from sumo_hov.control.records import VehicleState

_NONE: frozenset[str] = frozenset()
MERGED_MODES = (31, 1621)
"""SUMO's default speed and lane-change modes: what a merged ramp vehicle is given back."""
NO_SPEED_GAIN = ~0b11_0000
"""Lane-change mode mask without speed-gain changes: a leaver is not moved back onto the faster AV lane."""


class AdmissionPort(Protocol):
    """What taking and giving back control needs of the session."""

    def departed(self) -> tuple[str, ...]:
        """Vehicles that entered the simulation in the last step."""

    def arrived(self) -> tuple[str, ...]:
        """Vehicles that left the simulation in the last step."""

    def vehicle_type(self, vid: str) -> str:
        """A vehicle's vType."""

    def take_control(self, vid: str) -> None:
        """SUMO's speed checks and lane changes off."""

    def modes(self, vid: str) -> tuple[int, int]:
        """(speed mode, lane-change mode) of a vehicle."""

    def hand_back(self, vid: str, speed_mode: int, lane_change_mode: int, decel: float | None = None) -> None:
        """Give a vehicle back to SUMO with these modes (and decel)."""


class Admission:
    """Departures, arrivals, take-over and hand-back of the vehicles on the AV lane.

    Args:
        port: the session's calls for taking and giving back control.
        sites: the controller's sites (their placed heads).
        av_types: vTypes that are driven on the AV lane.
        lineup: the AV lane's line-up (who is driven now).
        ramp_state: the ramp vehicles' states (those that merge are not new AVs).
        demand, police, leaving: the parts for the user's ramp demand, the checks, and the AVs
            that must leave.
        apply_commands: carries out a list of commands (:func:`sumo_hov.control.commands.apply`).
    """

    def __init__(
        self, port: AdmissionPort, sites: list, av_types: frozenset[str], lineup: LineUp,
        ramp_state: dict[str, VehicleState], demand: RampDemand, police: Policing, leaving: Leaving,
        apply_commands: Callable[[list], None],
    ):  # fmt: skip
        self._port, self._sites, self._av_types, self._apply = port, sites, av_types, apply_commands
        self._state, self._ramp = lineup.state, ramp_state
        self._demand, self._police, self._leaving = demand, police, leaving
        self.departed_by_type: dict[str, int] = {}
        self._departed_types: dict[str, str] = {}  # this step's departures
        self._arrived: frozenset[str] = _NONE  # this step's arrivals
        self._foreign: set[str] = set()  # vehicles that are not AVs: must never be on the AV lane
        self._modes: dict[str, tuple[int, int]] = {}  # SUMO's modes of each driven AV, to give back
        self.joined = 0
        """AVs taken over on the AV lane that neither departed there nor merged at a site."""
        self.handed_back = 0
        """AVs given back to SUMO alive (they changed off the AV lane, or drove off its end)."""

    def register(self, t: float) -> bool:
        """The last step's departures and arrivals; True if there were any (the line-up may have changed)."""
        port, demand = self._port, self._demand
        departed, arrived = port.departed(), port.arrived()
        self._arrived = frozenset(arrived) if arrived else _NONE
        if self._departed_types:
            self._departed_types = {}
        for vid in departed:
            vtype = port.vehicle_type(vid)
            self.departed_by_type[vtype] = self.departed_by_type.get(vtype, 0) + 1
            if vtype in demand.ramp_types and demand.register(vid, vtype, t):
                continue  # SUMO drives it to x_g; control starts at release
            if vtype not in self._av_types:
                self._foreign.add(vid)
                continue
            self._departed_types[vid] = vtype  # driven once it is seen on the AV lane
            for logic in self._sites:
                held = logic.head_departed(vid, t)
                if held is not None:  # a placed ramp head: held at x_g from this step on
                    port.take_control(vid)
                    self._apply(held)
        if demand.sites:
            demand.watch_stops()
        for vid in arrived:
            self._foreign.discard(vid)
            demand.forget(vid)
        return bool(departed or arrived)

    def may_join(self, ids: tuple[str, ...]) -> bool:
        """Whether a vehicle new to the AV lane came neither by departure nor by a merge."""
        departed, ramp = self._departed_types, self._ramp
        return any(vid not in departed and vid not in ramp for vid in set(ids).difference(self._state))

    def admit(self, ids: tuple[str, ...], new: list[str]) -> None:
        """Give back the vehicles that left the AV lane alive, take over those new to it (``ids``:
        the new line-up, ``new``: its vehicles without a state, in line-up order)."""
        state = self._state
        if len(state) + len(new) != len(ids):  # some left it (their hand-backs are independent of order)
            for vid in sorted(state.keys() - set(ids)):
                self._hand_back(vid)
        port, ramp, police = self._port, self._ramp, self._police
        for vid in new:
            merged = vid in ramp
            if police.newcomer(vid, self._departed_types.get(vid), vid in self._foreign, merged):
                self.joined += 1
            self._modes[vid] = port.modes(vid) if not merged else MERGED_MODES
            if not merged:
                port.take_control(vid)
            self._leaving.plan(vid)

    def _hand_back(self, vid: str) -> None:
        decel = self._leaving.left(vid)
        modes = self._modes.pop(vid, None)
        if vid not in self._arrived and modes is not None:
            # changed off, or drove off the AV lane's end
            if decel is not None:  # left for its route: no speed-gain changes back onto the AV lane
                self._port.hand_back(vid, modes[0], modes[1] & NO_SPEED_GAIN, decel)
            else:
                self._port.hand_back(vid, *modes)
            self.handed_back += 1
