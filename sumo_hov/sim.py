"""The only module that talks to SUMO: a session over libsumo or TraCI.

A ``Session`` starts SUMO with an argument list, steps it, and exchanges plain data:
``snapshot()`` returns the subscribed vehicles' lane, position and speed; the command
methods set speeds, request lane changes, add and remove vehicles. libsumo and TraCI
expose the same API, so one code path serves both; the backend is an explicit argument.
"""

from __future__ import annotations

import itertools
from collections.abc import Container
from dataclasses import dataclass

import numpy as np

_labels = itertools.count()


class SumoError(RuntimeError):
    """SUMO could not be started or failed during the run; the message names the stage."""


def _constants():
    import traci.constants as tc

    return tc


def _backend_module(backend: str):
    if backend == "libsumo":
        import libsumo

        return libsumo
    if backend == "traci":
        import traci

        return traci
    raise ValueError(f"unknown backend {backend!r} (libsumo or traci)")


def sumo_binary(gui: bool = False) -> str:
    """Path of the sumo (or sumo-gui) binary, found when a simulation starts."""
    import sumolib

    return sumolib.checkBinary("sumo-gui" if gui else "sumo")


def sumo_version() -> str:
    import sumolib

    return getattr(sumolib, "__version__", "unknown")


@dataclass
class LaneState:
    """Vehicles on a group of lanes after a step, as parallel sequences."""

    ids: list[str]
    counts: list[int]
    """How many of ``ids`` are on each requested lane, in order."""
    pos: np.ndarray
    """Lane position of the front bumper [m]."""
    speed: np.ndarray
    """Speed [m/s]."""


class Session:
    """A running SUMO simulation driven over libsumo or TraCI."""

    def __init__(self, args: list[str], backend: str = "libsumo", gui: bool = False):
        if gui and backend != "traci":
            raise SumoError("start: sumo-gui needs the traci backend")
        self.backend = backend
        tc = _constants()
        self._tc = tc
        module = _backend_module(backend)
        cmd = [sumo_binary(gui)] + list(args)
        try:
            if backend == "libsumo":
                module.start(cmd)
                self._api = module
            else:
                label = f"sumo-hov-{next(_labels)}"
                module.start(cmd, label=label)
                self._api = module.getConnection(label)
        except Exception as err:  # noqa: BLE001 - SUMO raises several unrelated types
            raise SumoError(f"start: SUMO did not start ({err}); command: {' '.join(cmd)}") from err
        self._open = True
        vehicle = self._api.vehicle
        # libsumo's Python wrappers add a call layer per value; use the compiled functions
        raw = getattr(module, "_libsumo", None) if backend == "libsumo" else None
        self._get_pos = getattr(raw, "vehicle_getLanePosition", vehicle.getLanePosition)
        self._get_speed = getattr(raw, "vehicle_getSpeed", vehicle.getSpeed)

    @classmethod
    def attach(cls, api, backend: str | None = None) -> Session:
        """A session over a simulation the caller started (the libsumo module, the traci
        module, or a traci connection); closing it is left to the caller."""
        self = cls.__new__(cls)
        if backend is None:
            backend = "libsumo" if getattr(api, "__name__", "") == "libsumo" else "traci"
        self.backend = backend
        self._tc = _constants()
        self._api = api
        self._open = False
        vehicle = api.vehicle
        raw = getattr(api, "_libsumo", None) if backend == "libsumo" else None
        self._get_pos = getattr(raw, "vehicle_getLanePosition", vehicle.getLanePosition)
        self._get_speed = getattr(raw, "vehicle_getSpeed", vehicle.getSpeed)
        return self

    @property
    def api(self):
        """The libsumo module or TraCI connection behind this session."""
        return self._api

    # --- time -----------------------------------------------------------------------
    def step(self) -> None:
        self._api.simulationStep()

    def time(self) -> float:
        return self._api.simulation.getTime()

    def departed(self) -> tuple[str, ...]:
        return tuple(self._api.simulation.getDepartedIDList())

    def arrived(self) -> tuple[str, ...]:
        return tuple(self._api.simulation.getArrivedIDList())

    # --- vehicles -------------------------------------------------------------------
    def vehicle_type(self, vid: str) -> str:
        return self._api.vehicle.getTypeID(vid)

    def take_control(self, vid: str) -> None:
        """Switch off SUMO's own speed checks and lane changes for a vehicle (and, over
        TraCI, subscribe to its position and speed)."""
        vehicle = self._api.vehicle
        vehicle.setSpeedMode(vid, 0)
        vehicle.setLaneChangeMode(vid, 0)
        if self.backend != "libsumo":
            vehicle.subscribe(vid, (self._tc.VAR_LANEPOSITION, self._tc.VAR_SPEED))

    def read_lanes(self, lanes: tuple[str, ...], skip_front: Container[str] = ()) -> LaneState:
        """Every vehicle on ``lanes``, lane by lane from upstream, with lane position and speed.

        Vehicles at the very front of the last lanes that are in ``skip_front`` are left
        out, all but the hindmost of them. libsumo is read with direct getters (in-process,
        cheaper than subscriptions); TraCI with the vehicle subscriptions made by
        :meth:`take_control` (one message per step instead of one per value). Both return
        the same numbers in the same order.
        """
        get_ids = self._api.lane.getLastStepVehicleIDs
        ids: list[str] = []
        counts = []
        for lane in lanes:
            on_lane = get_ids(lane)
            ids.extend(on_lane)
            counts.append(len(on_lane))
        n = len(ids)
        if skip_front:
            k = 0
            while k < n and ids[n - 1 - k] in skip_front:
                k += 1
            drop = max(k - 1, 0)
            n -= drop
            del ids[n:]
            j = len(counts) - 1
            while drop:
                cut = min(counts[j], drop)
                counts[j] -= cut
                drop -= cut
                j -= 1
        if self.backend == "libsumo":
            pos = np.fromiter(map(self._get_pos, ids), float, n)
            speed = np.fromiter(map(self._get_speed, ids), float, n)
        else:
            tc = self._tc
            results = self._api.vehicle.getAllSubscriptionResults()
            pos = np.fromiter((results[v][tc.VAR_LANEPOSITION] for v in ids), float, n)
            speed = np.fromiter((results[v][tc.VAR_SPEED] for v in ids), float, n)
        return LaneState(ids, counts, pos, speed)

    def vehicle_state(self, vid: str) -> tuple[str, float, float]:
        """Lane ID, lane position and speed of one vehicle."""
        vehicle = self._api.vehicle
        return vehicle.getLaneID(vid), self._get_pos(vid), self._get_speed(vid)

    def stop_at(self, vid: str, lane: str, pos: float) -> None:
        """Make a vehicle stop with its front at ``pos`` on ``lane`` until :meth:`resume`."""
        edge, _, index = lane.rpartition("_")
        try:
            self._api.vehicle.setStop(vid, edge, pos=pos, laneIndex=int(index), duration=1e7)
        except Exception as err:  # noqa: BLE001 - libsumo and TraCI raise different types
            raise SumoError(f"hold: ramp vehicle {vid!r} cannot stop at {pos:.1f} m on {lane!r}: {err}") from err

    def stopped_at(self, vid: str, lane: str) -> bool:
        vehicle = self._api.vehicle
        return bool(vehicle.getStopState(vid) & 1) and vehicle.getLaneID(vid) == lane

    def keep_lane(self, vid: str) -> None:
        """No lane changes of SUMO's own for this vehicle (it keeps SUMO's speed control)."""
        self._api.vehicle.setLaneChangeMode(vid, 0)

    def route(self, vid: str) -> tuple[str, ...]:
        return tuple(self._api.vehicle.getRoute(vid))

    def resume(self, vid: str) -> None:
        self._api.vehicle.resume(vid)

    def set_speed(self, vid: str, speed: float) -> None:
        self._api.vehicle.setSpeed(vid, float(speed))

    def change_lane(self, vid: str, lane_index: int, duration: float) -> None:
        self._api.vehicle.changeLane(vid, lane_index, duration)

    def add_vehicle(self, vid: str, route: str, vtype: str, lane: int, pos: float, speed: float) -> None:
        self._api.vehicle.add(
            vid,
            route,
            typeID=vtype,
            depart="now",
            departLane=str(lane),
            departPos=f"{pos:.6f}",
            departSpeed=f"{speed:.6f}",
        )

    def remove_vehicle(self, vid: str) -> None:
        """Remove a vehicle now (its subscription first: SUMO would report it unknown)."""
        if self.backend != "libsumo":
            self._api.vehicle.unsubscribe(vid)
        self._api.vehicle.remove(vid, self._tc.REMOVE_VAPORIZED)

    def close(self) -> None:
        if self._open:
            self._open = False
            self._api.close()

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
