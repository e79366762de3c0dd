"""The only module that talks to SUMO: a session over libsumo or TraCI.

A ``Session`` starts SUMO with an argument list (or attaches to a running one), steps it,
and exchanges plain data: the vehicles on given lanes, one vehicle's position and speed;
the command methods set speeds, request lane changes, add and remove vehicles. libsumo and TraCI
expose the same API, so one code path serves both; the backend is an explicit argument.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

from sumo_hov.sumo.holds import Holds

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


class Session:
    """A running SUMO simulation driven over libsumo or TraCI."""

    def __init__(self, args: list[str], backend: str = "libsumo", gui: bool = False):
        if gui and backend != "traci":
            raise SumoError("start: sumo-gui needs the traci backend")
        self.backend, self.gui = backend, gui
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
        self._bind(module)

    @classmethod
    def attach(cls, api, backend: str | None = None) -> Session:
        """A session over a simulation the caller started (the libsumo module, the traci
        module, or a traci connection); closing it is left to the caller."""
        self = cls.__new__(cls)
        if backend is None:
            backend = "libsumo" if getattr(api, "__name__", "") == "libsumo" else "traci"
        self.backend, self.gui = backend, False
        self._tc = _constants()
        self._api = api
        self._open = False
        self._bind(api)
        return self

    def _bind(self, module) -> None:
        """The per-step calls, bound once. libsumo's Python wrappers add a call layer per
        value; its compiled functions are used directly."""
        api = self._api
        self.holds = Holds(api.vehicle)
        raw = getattr(module, "_libsumo", None) if self.backend == "libsumo" else None

        def pick(name: str, fallback):
            return getattr(raw, name, fallback)

        self._get_pos = pick("vehicle_getLanePosition", api.vehicle.getLanePosition)
        self._get_speed = pick("vehicle_getSpeed", api.vehicle.getSpeed)
        self._get_lane = pick("vehicle_getLaneID", api.vehicle.getLaneID)
        self._set_speed = pick("vehicle_setSpeed", api.vehicle.setSpeed)
        self._get_lane_ids = pick("lane_getLastStepVehicleIDs", api.lane.getLastStepVehicleIDs)
        self._get_lane_count = pick("lane_getLastStepVehicleNumber", api.lane.getLastStepVehicleNumber)
        self._step = (lambda: raw.simulation_step(0.0)) if raw is not None else api.simulationStep
        self._get_time = pick("simulation_getTime", api.simulation.getTime)
        self._get_departed = pick("simulation_getDepartedIDList", api.simulation.getDepartedIDList)
        self._get_arrived = pick("simulation_getArrivedIDList", api.simulation.getArrivedIDList)
        self._get_teleports = pick("simulation_getStartingTeleportIDList", api.simulation.getStartingTeleportIDList)
        self._get_stops_started = pick(
            "simulation_getStopStartingVehiclesIDList", api.simulation.getStopStartingVehiclesIDList
        )
        self._by_subscription = self.backend != "libsumo"
        self._results = None
        if raw is not None:  # libsumo's compiled getters return tuples already: called without a wrapper per step
            self.departed, self.arrived = self._get_departed, self._get_arrived
            self.starting_teleports = self._get_teleports

    @property
    def api(self):
        """The libsumo module or TraCI connection behind this session."""
        return self._api

    # --- time -----------------------------------------------------------------------
    def step(self) -> None:
        self._step()

    def time(self) -> float:
        return self._get_time()

    def step_length(self) -> float:
        """SUMO's step length [s]."""
        return float(self._api.simulation.getDeltaT())

    def departed(self) -> tuple[str, ...]:
        return tuple(self._get_departed())

    def arrived(self) -> tuple[str, ...]:
        return tuple(self._get_arrived())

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

    def modes(self, vid: str) -> tuple[int, int]:
        """(speed mode, lane-change mode) of a vehicle, to give back when handing it back."""
        vehicle = self._api.vehicle
        return vehicle.getSpeedMode(vid), vehicle.getLaneChangeMode(vid)

    def hand_back(self, vid: str, speed_mode: int, lane_change_mode: int, decel: float | None = None) -> None:
        """Give a vehicle back to SUMO: its own speed checks, lane changes and car-following
        (with ``decel``, SUMO's comfortable deceleration of this vehicle, if given)."""
        vehicle = self._api.vehicle
        if decel is not None:
            vehicle.setDecel(vid, decel)
        vehicle.setSpeedMode(vid, speed_mode)
        vehicle.setLaneChangeMode(vid, lane_change_mode)
        vehicle.setSpeed(vid, -1.0)
        if self.backend != "libsumo":
            vehicle.unsubscribe(vid)

    def exit_side(self, vid: str, decel: float) -> tuple[int, float]:
        """Prepare a vehicle to change off its lane for its route: the side (+1 left, -1 right,
        0 none) by SUMO's best lanes, and its deceleration before ``decel`` was set for SUMO's
        gap checks. Lane changes are then the controller's requests only, which SUMO carries
        out where the gaps to the other vehicles are safe for a vehicle braking at ``decel``."""
        vehicle = self._api.vehicle
        lane = vehicle.getLaneID(vid)
        offset = next((best[3] for best in vehicle.getBestLanes(vid) if best[0] == lane), 0)
        vehicle.setLaneChangeMode(vid, 0b10_0000_0000)  # TraCI requests only, respecting others' gaps
        before = vehicle.getDecel(vid)
        vehicle.setDecel(vid, decel)
        return (offset > 0) - (offset < 0), before

    def side_lane(self, vid: str, side: int) -> tuple[float, list[tuple[float, float]]]:
        """The vehicles on the lane next to a vehicle's, on ``side``: (its own lane position,
        [(lane position, speed) of each vehicle there]); positions on that lane, which lies
        beside the vehicle's on the same edge (empty where there is no such lane)."""
        lane = self._get_lane(vid)
        pos = self._get_pos(vid)
        edge, _, index = lane.rpartition("_")
        if not side or edge.startswith(":"):
            return pos, []
        try:
            ids = self._get_lane_ids(f"{edge}_{int(index) + side}")
        except Exception:  # noqa: BLE001 - no such lane: libsumo and TraCI raise different types
            return pos, []
        return pos, [(self._get_pos(other), self._get_speed(other)) for other in ids]

    def request_lane_change(self, vid: str, side: int, duration: float) -> None:
        """Ask SUMO to move a vehicle one lane to ``side`` when it is safe, within ``duration``."""
        if side:
            self._api.vehicle.changeLaneRelative(vid, side, duration)

    def acceleration(self, vid: str) -> float:
        """SUMO's acceleration of a vehicle over the last step [m/s^2]."""
        return self._api.vehicle.getAcceleration(vid)

    def emergency_decel(self, vid: str) -> float:
        """The hardest a vehicle may brake [m/s^2]: its vType's emergencyDecel (at least its decel)."""
        vehicle = self._api.vehicle
        return max(vehicle.getEmergencyDecel(vid), vehicle.getDecel(vid))

    def route_ahead(self, vid: str) -> tuple[str, ...]:
        """The edges of a vehicle's route from the one it is on."""
        vehicle = self._api.vehicle
        return tuple(vehicle.getRoute(vid))[max(0, vehicle.getRouteIndex(vid)) :]

    def starting_teleports(self) -> tuple[str, ...]:
        """Vehicles SUMO started to teleport in the last step."""
        return tuple(self._get_teleports())

    def stops_started(self) -> tuple[str, ...]:
        """Vehicles that started a stop in the last step."""
        return tuple(self._get_stops_started())

    def pending(self) -> tuple[str, ...]:
        """Vehicles whose departure time has come but SUMO could not insert yet."""
        return tuple(self._api.simulation.getPendingVehicles())

    def option(self, name: str) -> str:
        """The value of one of SUMO's options, as SUMO prints it."""
        return str(self._api.simulation.getOption(name))

    def vehicle_types(self) -> tuple[str, ...]:
        """The vTypes the simulation has loaded."""
        return tuple(self._api.vehicletype.getIDList())

    def refresh(self) -> None:
        """Start the reads of a new step (TraCI: the subscription results are fetched anew)."""
        self._results = None

    def lane_vehicles(self, lanes: tuple[str, ...]) -> tuple[tuple[str, ...], list[int]]:
        """Every vehicle on ``lanes``, lane by lane from upstream (each lane's from its start),
        and how many are on each lane."""
        per_lane = [tuple(ids) for ids in map(self._get_lane_ids, lanes)]
        return sum(per_lane, ()), [len(ids) for ids in per_lane]

    def lane_vehicles_in_order(self, lanes: tuple[str, ...]) -> tuple[tuple[str, ...], list[int]]:
        """As :meth:`lane_vehicles`, each lane's vehicles sorted by lane position: SUMO lists a
        vehicle that changed onto a lane in the last step out of order."""
        per_lane = [tuple(sorted(ids, key=self._get_pos)) for ids in map(self._get_lane_ids, lanes)]
        return sum(per_lane, ()), [len(ids) for ids in per_lane]

    def lane_states(self, lanes: dict[str, float]) -> list[tuple[str, str, float, float]]:
        """(vehicle, lane, s, speed) of every vehicle on ``lanes`` (lane -> offset of its
        start in s), read directly (observe-only: ``sumo_hov.analysis.observe``), sorted by s."""
        pos, speed, ids = self._get_pos, self._get_speed, self._get_lane_ids
        out = [(vid, lane, pos(vid) + offset, speed(vid)) for lane, offset in lanes.items() for vid in ids(lane)]
        out.sort(key=lambda row: row[2])
        return out

    def lane_counts(self, lanes: tuple[str, ...]) -> list[int]:
        """How many vehicles are on each of ``lanes`` (cheaper than their IDs)."""
        return list(map(self._get_lane_count, lanes))

    def lane_ids(self, lane: str) -> tuple[str, ...]:
        """The vehicles on one lane, from its start."""
        return tuple(self._get_lane_ids(lane))

    def entry_lanes(self, lanes: tuple[str, ...]) -> tuple[str, ...]:
        """Those of ``lanes`` that a vehicle can drive onto from a lane that is not one of
        them (by the network's connections, junction internal lanes included)."""
        path = set(lanes)
        entered = set()
        for lane in self._api.lane.getIDList():
            if lane not in path:
                entered.update(link[0] for link in self._api.lane.getLinks(lane) if link[0] in path)
        return tuple(lane for lane in lanes if lane in entered)

    def exit_lanes(self, lanes: tuple[str, ...]) -> tuple[str, ...]:
        """Those of ``lanes`` from which a vehicle can drive onto a lane that is not one of
        them (the AV lane's downstream end, a direct exit)."""
        path = set(lanes)
        return tuple(lane for lane in lanes if any(link[0] not in path for link in self._api.lane.getLinks(lane)))

    def position(self, vid: str) -> float:
        """Lane position of the front bumper [m] (libsumo: a direct getter, in-process and
        cheaper than subscriptions; TraCI: the subscription made by :meth:`take_control`,
        one message per step for all vehicles)."""
        if self._by_subscription:
            return self._subscribed(vid)[self._tc.VAR_LANEPOSITION]
        return self._get_pos(vid)

    def speed(self, vid: str) -> float:
        """Speed [m/s], read like :meth:`position`."""
        if self._by_subscription:
            return self._subscribed(vid)[self._tc.VAR_SPEED]
        return self._get_speed(vid)

    def getters(self) -> tuple[Callable[[str], float], Callable[[str], float], Callable[[str, float], None]]:
        """The cheapest (position, speed, set_speed) callables for the per-step loop: libsumo's
        compiled functions, or this session's methods over TraCI. Valid for the session's life."""
        if self._by_subscription:
            return self.position, self.speed, self.set_speed
        return self._get_pos, self._get_speed, self._set_speed

    def _subscribed(self, vid: str) -> dict:
        if self._results is None:
            self._results = self._api.vehicle.getAllSubscriptionResults()
        return self._results[vid]

    def lane_of(self, vid: str) -> str:
        """The lane a vehicle is on (read directly, not from a subscription)."""
        return self._get_lane(vid)

    def position_speed(self, vid: str) -> tuple[float, float]:
        """Lane position and speed of any vehicle (read directly, not from a subscription)."""
        return self._get_pos(vid), self._get_speed(vid)

    def vehicle_state(self, vid: str) -> tuple[str, float, float]:
        """Lane ID, lane position and speed of one vehicle."""
        return self._get_lane(vid), self._get_pos(vid), self._get_speed(vid)

    def stop_at(self, vid: str, lane: str, pos: float) -> None:
        """Make a vehicle stop with its front at ``pos`` on ``lane`` until :meth:`resume` (harder
        than its decel if it must: :mod:`sumo_hov.sumo.holds`)."""
        self.holds.stop_at(vid, lane, pos)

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
        self.holds.resumed(vid)

    def set_speed(self, vid: str, speed: float) -> None:
        self._set_speed(vid, float(speed))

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

    def step_listener(self, callback: Callable[[], None]):
        """A ``traci.StepListener`` (libsumo accepts the same) that calls ``callback()`` after each step."""
        from traci import StepListener

        class _Listener(StepListener):
            def step(self, t=0):
                callback()
                return True

        return _Listener()

    def show_merge(self, ctrl) -> None:
        """In sumo-gui: :func:`sumo_hov.sumo.gui.show_merge` for the controller ``ctrl``; else nothing."""
        if self.gui:
            from sumo_hov.sumo.gui import show_merge

            show_merge(self, ctrl)

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
