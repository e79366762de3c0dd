"""The ramp vehicles of a user's own demand (docs/PLUGIN.md, *Ramp vehicles*): each handed to
the site whose hold point is on its route, the stops at the hold points watched, and per
decision tick a sample of each ramp's demand (vehicles SUMO could not insert yet, queue
spill-back to the ramp's first lane) for the per-site results."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from sumo_hov.model.params import ModelParams


class DemandPort(Protocol):
    """What the ramp demand needs of the session."""

    def route(self, vid: str) -> tuple[str, ...]:
        """The edges of a vehicle's route."""

    def vehicle_type(self, vid: str) -> str:
        """A vehicle's vType."""

    def lane_of(self, vid: str) -> str:
        """The lane a vehicle is on."""

    def stops_started(self) -> tuple[str, ...]:
        """Vehicles that started a stop in the last step."""

    def pending(self) -> tuple[str, ...]:
        """Vehicles whose departure time has come but SUMO could not insert yet."""

    def position_speed(self, vid: str) -> tuple[float, float]:
        """(lane position, speed) of a vehicle."""


class RampDemand:
    """The sites whose queue is the user's own demand, and their ramp vehicles.

    Args:
        port: the session's calls for the ramp demand.
        sites: every site of the controller (:class:`sumo_hov.control.site_logic.SiteLogic`);
            those with a managed queue are left alone.
        p: the model's parameters (the room of two queued vehicles).
        apply_commands: carries out a list of commands (:func:`sumo_hov.control.commands.apply`).
    """

    def __init__(self, port: DemandPort, sites: list, p: ModelParams, apply_commands: Callable[[list], None]):
        self._port, self._apply, self._n_sites = port, apply_commands, len(sites)
        self.sites = [logic for logic in sites if not logic.queue.managed]
        self.at_stop: set[str] = set()
        """Ramp vehicles of the user's demand standing at their site's hold point (from SUMO's
        stop events: one call per step instead of two per waiting head and tick)."""
        self._hold_lanes = {logic.site.hold_lane for logic in self.sites}
        for logic in self.sites:
            logic.queue.watch_stops(self.at_stop)
        self.ramp_types = frozenset(t for logic in self.sites for t in logic.site.ramp_types)
        self._pending_site: dict[str, int] = {}  # vehicles SUMO could not insert yet -> their site (-1: none)
        self._room = 2.0 * (p.vehicle_length + p.min_gap)  # a queue this close to the ramp's start spills over

    def register(self, vid: str, vtype: str, t: float) -> bool:
        """Hand a ramp vehicle of the user's demand to the site whose hold point is on its
        route; False if there is none."""
        edges = set(self._port.route(vid))
        for logic in self.sites:
            site = logic.site
            if vtype in site.ramp_types and site.hold_lane.rpartition("_")[0] in edges:
                self._apply(logic.register_ramp_vehicle(vid, t))
                return True
        return False

    def watch_stops(self) -> None:
        """Note the vehicles that started their stop at a hold point in the last step."""
        started = self._port.stops_started()
        if started:
            for vid in started:
                if self._port.lane_of(vid) in self._hold_lanes:
                    self.at_stop.add(vid)

    def forget(self, vid: str) -> None:
        """A vehicle arrived: it no longer stands or queues anywhere."""
        self.at_stop.discard(vid)
        for logic in self.sites:
            logic.forget(vid)

    def queued(self) -> set[str]:
        """The vehicles on their way to a hold point or queued there."""
        return {vid for logic in self.sites for vid in logic.queue.waiting_ids()}

    def sample(self) -> None:
        """Per decision tick: how many of each ramp's vehicles SUMO could not insert, and
        whether the queue reaches back to the ramp's start."""
        port = self._port
        pending = port.pending()
        if pending or self._pending_site:
            known = self._pending_site
            self._pending_site = {vid: known[vid] if vid in known else self._site_of_route(vid) for vid in pending}
        counts = [0] * self._n_sites
        for k in self._pending_site.values():
            if k >= 0:
                counts[k] += 1
        for logic in self.sites:
            st, k = logic.stats, logic.index
            st.pending = counts[k]
            if counts[k] > st.pending_max:
                st.pending_max = counts[k]
            spilled = counts[k] > 0
            if not spilled:
                last = logic.queue.last_waiting()
                if last is not None and port.lane_of(last) == logic.first_ramp_lane:
                    pos, speed = port.position_speed(last)
                    spilled = pos < self._room and speed < 1.0
            st.spill_samples += spilled

    def _site_of_route(self, vid: str) -> int:
        edges = set(self._port.route(vid))
        for logic in self.sites:
            site = logic.site
            if site.hold_lane.rpartition("_")[0] in edges and self._port.vehicle_type(vid) in site.ramp_types:
                return logic.index
        return -1
