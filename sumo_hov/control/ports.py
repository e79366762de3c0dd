"""What the controller needs of a simulation session, as a Protocol: the parts' own ports
together (:class:`sumo_hov.sumo.session.Session` is one; a test can pass a fake)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from sumo_hov.control.admission import AdmissionPort
from sumo_hov.control.changes import LineUpPort
from sumo_hov.control.leaving import LeavingPort
from sumo_hov.control.ramp_demand import DemandPort
from sumo_hov.control.site_logic import SimReader


class CommandPort(Protocol):
    """What :func:`sumo_hov.control.commands.apply` carries the commands out on."""

    def set_speed(self, vid: str, speed: float) -> None: ...
    def take_control(self, vid: str) -> None: ...
    def resume(self, vid: str) -> None: ...
    def change_lane(self, vid: str, lane_index: int, duration: float) -> None: ...
    def remove_vehicle(self, vid: str) -> None: ...
    def add_vehicle(self, vid: str, route: str, vtype: str, lane: int, pos: float, speed: float) -> None: ...
    def keep_lane(self, vid: str) -> None: ...
    def stop_at(self, vid: str, lane: str, pos: float) -> None: ...


class SessionPort(AdmissionPort, DemandPort, LeavingPort, LineUpPort, SimReader, CommandPort, Protocol):
    """A simulation session as the controller uses it."""

    @property
    def api(self) -> Any:
        """SUMO's API (its ``lane`` domain gives the AV lane's lengths and links)."""

    def refresh(self) -> None:
        """Start the reads of a new step."""

    def time(self) -> float:
        """The simulation time [s]."""

    def starting_teleports(self) -> tuple[str, ...]:
        """Vehicles SUMO started to teleport in the last step."""

    def getters(self) -> tuple[Callable[[str], float], Callable[[str], float], Callable[[str, float], None]]:
        """The cheapest (position, speed, set_speed) callables for the per-step loop."""

    def acceleration(self, vid: str) -> float:
        """SUMO's acceleration of a vehicle over the last step [m/s^2]."""

    def emergency_decel(self, vid: str) -> float:
        """The hardest a vehicle may brake [m/s^2] (its vType's emergencyDecel)."""

    def entry_lanes(self, lanes: tuple[str, ...]) -> tuple[str, ...]:
        """Those of ``lanes`` a vehicle can drive onto from outside them."""

    def exit_lanes(self, lanes: tuple[str, ...]) -> tuple[str, ...]:
        """Those of ``lanes`` from which a vehicle can drive off them."""

    def step_listener(self, callback: Callable[[], None]) -> Any:
        """A ``traci.StepListener`` that calls ``callback()`` after each step."""
