"""What the controller's parts ask SUMO to do, as data. Only the controller applies them,
through :class:`sumo_hov.sumo.session.Session`, in the order they were given."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class VehicleCommand:
    """A command about one vehicle and nothing else."""

    vid: str


class TakeControl(VehicleCommand):
    """SUMO's speed checks and lane changes off: the controller drives the vehicle."""


class Resume(VehicleCommand):
    """Release a vehicle from its SUMO stop (the user's own ramp demand)."""


class Remove(VehicleCommand):
    """Take a vehicle out of the simulation now (a failed merge)."""


class KeepLane(VehicleCommand):
    """No lane changes of SUMO's own (a ramp vehicle must not merge by itself)."""


@dataclass(frozen=True, slots=True)
class SetSpeed:
    vid: str
    speed: float


@dataclass(frozen=True, slots=True)
class ChangeLane:
    vid: str
    lane_index: int
    duration: float


@dataclass(frozen=True, slots=True)
class AddVehicle:
    vid: str
    route: str
    vtype: str
    lane: int
    pos: float
    speed: float


@dataclass(frozen=True, slots=True)
class StopAt:
    vid: str
    lane: str
    pos: float


Command = SetSpeed | TakeControl | Resume | ChangeLane | Remove | AddVehicle | KeepLane | StopAt


def apply(session, commands: list[Command]) -> None:
    """Carry out ``commands`` on a :class:`sumo_hov.sumo.session.Session`, in order."""
    for cmd in commands:
        match cmd:
            case SetSpeed(vid, speed):
                session.set_speed(vid, speed)
            case TakeControl(vid):
                session.take_control(vid)
            case Resume(vid):
                session.resume(vid)
            case ChangeLane(vid, lane_index, duration):
                session.change_lane(vid, lane_index, duration)
            case Remove(vid):
                session.remove_vehicle(vid)
            case AddVehicle(vid, route, vtype, lane, pos, speed):
                session.add_vehicle(vid, route, vtype, lane, pos, speed)
            case KeepLane(vid):
                session.keep_lane(vid)
            case StopAt(vid, lane, pos):
                session.stop_at(vid, lane, pos)
            case _:
                raise TypeError(f"not a command: {cmd!r}")
