"""The merging controller: the paper's method as the phases of a step on a SUMO session.

After every SUMO step, :meth:`HovController.step` runs:

1. ``_register``: take control of departed AVs (SUMO's speed checks and lane changes
   off), hold placed ramp heads at x_g, hand ramp vehicles of a user's demand to their
   site, forget arrived ones;
2. ``_read``: the AV lane's line-up, lane by lane, as a lazy view
   (:class:`sumo_hov.control.lane_view.LaneView`), and each site's ramp vehicle m in the site's x;
3. every decision interval, each site's :meth:`SiteLogic.decide` (queue, release,
   approach, region rules and gate, Appendix A), whose commands are applied at once;
4. the ACC loop (:class:`sumo_hov.control.acc_loop.AccLoop`) for every AV whose update
   is not known to be a no-op, then each site's ramp-vehicle speed.

The controller owns each AV's acceleration state; SUMO's car-following never moves an AV.
The parts live in :mod:`sumo_hov.control`; this module is the only one of them that talks
to the :class:`sumo_hov.sumo.session.Session` (docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import math

import numpy as np

from sumo_hov.control.acc_loop import AccLoop
from sumo_hov.control.commands import apply
from sumo_hov.control.comms import Channel
from sumo_hov.control.geometry import MergeSite
from sumo_hov.control.lane_view import LaneView
from sumo_hov.control.lineup import LineUp
from sumo_hov.control.records import Phase, StepTiming, VehicleState
from sumo_hov.control.site_logic import SiteLogic
from sumo_hov.control.trace import Trace, window_of
from sumo_hov.model.params import Comms, ModelParams
from sumo_hov.model.stats import max_or_nan, mean_or_nan, normalised_rms, quantile_or_nan
from sumo_hov.sumo.session import Session

__all__ = ["ControlError", "HovController", "SiteLogic"]

_NONE: frozenset[str] = frozenset()


class ControlError(RuntimeError):
    """The simulation did something the controller cannot go on from: a vehicle that is not
    an AV on the AV lane, a ramp vehicle there without a merge, a teleported vehicle."""


class _AvPath:
    """The AV lane's normal lanes by edge, for finding where a route leaves it."""

    def __init__(self, session: Session, lanes: tuple[str, ...], offsets: tuple[float, ...]):
        self._session = session
        normal = [(lane, s) for lane, s in zip(lanes, offsets, strict=True) if not lane.startswith(":")]
        self.lane_of = {lane.rpartition("_")[0]: lane for lane, _ in normal}
        self.next_edge = {
            a.rpartition("_")[0]: b.rpartition("_")[0] for (a, _), (b, _) in zip(normal, normal[1:], strict=False)
        }
        self._end = {}
        for lane, s in normal:
            self._end[lane.rpartition("_")[0]] = s + session.api.lane.getLength(lane)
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
            if nxt in self._links_of(self.lane_of[edge]):
                return None  # drives off the AV lane by a connection (its end, a direct exit)
            return self._end[edge]
        return None

    def _links_of(self, lane: str) -> frozenset[str]:
        links = self._links.get(lane)
        if links is None:
            links = frozenset(link[0].rpartition("_")[0] for link in self._session.api.lane.getLinks(lane))
            self._links[lane] = links
        return links


_MERGING = Phase.MERGING  # a module constant: checked every step


class HovController:
    """The paper's method on a running simulation: ACC for every AV on the AV lane, and the
    merging rules at each merge site. Call :meth:`step` after every SUMO step (or attach it
    as a ``traci.StepListener`` with :meth:`step_listener`)."""

    def __init__(
        self,
        session: Session,
        sites: list[MergeSite],
        params: ModelParams,
        step_length: float,
        decision_interval: float = 0.1,
        av_types: tuple[str, ...] = ("av", "ramp_av"),
        ramp_arrivals: dict[str, np.ndarray] | None = None,
        skip_settled: bool = True,
        refill: str = "gate",
        handback_distance: float = 1000.0,
        leave_decel: float = 4.5,
        comms: Comms | None = None,
        comms_seed: int = 0,
    ):
        if not sites:
            raise ValueError("at least one merge site is needed")
        if refill not in ("gate", "merged"):
            raise ValueError(f"refill: {refill!r} is not 'gate' or 'merged'")
        av_lanes = sites[0].av_lanes
        if any(dict(site.av_lanes) != dict(av_lanes) for site in sites):
            raise ValueError("all merge sites must share one AV lane (the same lanes and offsets)")
        self.session, self.p, self.dt, self.refill = session, params, step_length, refill
        self.timing = StepTiming.of(step_length, decision_interval, params.tau)
        self._every = self.timing.every
        self._av_types = frozenset(av_types)
        self._av_lanes = tuple(av_lanes)
        self._av_offsets = tuple(float(av_lanes[lane]) for lane in self._av_lanes)
        self.lineup = LineUp()
        self._ramp_state: dict[str, VehicleState] = {}  # ramp vehicles of every site
        self.channel = Channel(comms, step_length, comms_seed) if comms is not None and not comms.ideal else None
        """What the rules see of the other vehicles (None: exactly what SUMO reports, the paper's
        ideal communication); docs/MODEL.md, *Imperfect communication*."""
        skip_settled = skip_settled and self.channel is None  # a received state is never settled
        self._skip_settled = skip_settled
        getters = session.getters()  # the adapter's cheapest per-step calls
        self._view_getters, self._set_speed = getters, getters[2]
        self.acc = AccLoop(params, self.timing, self._set_speed, skip_settled, session.acceleration)
        self.acc.side_lane = lambda vid: session.side_lane(vid, self._leave_lane.get(vid, 0))
        # the line-up changes only by departures, arrivals, merges, and vehicles driving on
        # from lanes outside the AV lane: when none of these happened, the per-lane counts
        # tell all (vehicles keep their order along the lanes)
        self._entry_lanes = session.entry_lanes(self._av_lanes)
        self._entered: tuple = ()
        # and a vehicle that drives off the AV lane (its end, a direct exit) leaves the lane it was
        # on: watched too, so that a join by lane change in the same step cannot hide it
        self._exit_lanes = session.exit_lanes(self._av_lanes)
        self._exited: tuple = ()
        self._lineup_may_change = True
        self.events: list[dict] = []
        arrivals = ramp_arrivals or {}
        self.sites = [
            SiteLogic(
                site, params, self.timing, session, self._ramp_state, self.events, refill, arrivals.get(site.name)
            )
            for site in sites
        ]
        for k, logic in enumerate(self.sites):
            logic.index = k
        self._demand_sites = [logic for logic in self.sites if not logic.queue.managed]
        self._at_stop: set[str] = set()
        """Ramp vehicles of the user's demand standing at their site's hold point (from SUMO's
        stop events: one call per step instead of two per waiting head and tick)."""
        self._hold_lanes = {logic.site.hold_lane for logic in self._demand_sites}
        for logic in self._demand_sites:
            logic.queue.watch_stops(self._at_stop)
        self._ramp_types = frozenset(t for logic in self._demand_sites for t in logic.site.ramp_types)
        self._foreign: set[str] = set()  # vehicles that are not AVs: must never be on the AV lane
        self._overrides: dict[str, float] = {}
        self.departed_by_type: dict[str, int] = {}
        # AVs that join and leave (docs/PLUGIN.md): only vehicles on the AV lane are driven;
        # an AV whose route leaves the AV lane is handed back to SUMO before it must leave
        self.handback_distance = handback_distance
        self.leave_decel = leave_decel
        """Deceleration [m/s^2] SUMO assumes of a leaving AV when it checks the gaps of its lane
        change (SUMO's passenger-car default; the vType's decel, often d_max, blocks most changes)."""
        # Eq. (1) from equilibrium spacing h v_max + D behind a leader slower by dv starts braking
        # when the spacing has shrunk by (h k / alpha) dv, then brakes at d_max after the lag tau:
        # it stops short while dv^2 / (2 d_max) + tau dv < h v_max + (h k / alpha) dv
        c = params.tau - params.h * params.k / params.alpha
        dv = params.d_max * (-c + math.sqrt(c * c + 2.0 * params.h * params.v_max / params.d_max))
        self._leave_dv = 0.75 * dv
        """Three quarters of the largest speed difference to a slower leader that Eq. (1)
        absorbs from equilibrium spacing (10.3 m/s for Table 1)."""
        self._path = _AvPath(session, self._av_lanes, self._av_offsets)
        self._departed_types: dict[str, str] = {}  # this step's departures
        self._arrived: frozenset[str] = _NONE
        self._modes: dict[str, tuple] = {}  # SUMO's modes (and decel, once changed) of each driven AV, to give back
        self._leaving: dict[str, float] = {}  # AV -> s of the end of the last AV-lane lane it may use
        self._leave_end: dict[str, float] = {}  # the same for AVs asked to change lanes
        self._leave_lane: dict[str, int] = {}  # those AVs -> the side they change to (+1 left, -1 right)
        self._pending_site: dict[str, int] = {}  # vehicles SUMO could not insert yet -> their site (-1: none)
        self.joined = 0
        """AVs taken over on the AV lane that neither departed there nor merged at a site."""
        self.handed_back = 0
        """AVs given back to SUMO alive (they changed off the AV lane, or drove off its end)."""
        self.leavers = 0
        """AVs whose route leaves the AV lane, given SUMO's lane changing back to leave it."""
        self.trace: Trace | None = None
        """The controller's states inside the trajectory windows, once :meth:`record_trajectories` was called."""

    def record_trajectories(self) -> Trace:
        """From the next step on, record each computed vehicle's acceleration state, a^d and
        rule inside every site's window (:mod:`sumo_hov.control.trace`); the results stay
        identical. Returns the :class:`Trace` (written by :func:`sumo_hov.analysis.trajectories.write_trace`)."""
        av = dict(zip(self._av_lanes, self._av_offsets, strict=True))
        self.trace = Trace(window_of(logic.site, av) for logic in self.sites)
        self.acc.trace = self.trace
        for logic in self.sites:
            logic.trace = self.trace
        return self.trace

    # --- the pipeline --------------------------------------------------------------------
    def step(self) -> None:
        """Run all phases once; call after every SUMO step."""
        self.session.refresh()
        t = self.session.time()
        if self.trace is not None:
            self.trace.t = t
        self._register(t)
        teleports = self.session.starting_teleports()
        if teleports:
            self._check_teleports(teleports)
        view = self._read()
        seen = None
        if self.channel is not None:
            ramp = [(site.attempt.vid, site.m[0] + site.site.s0, site.m[1], self._ramp_state[site.attempt.vid].a)
                    for site in self.sites if site.m is not None and site.attempt.vid in self._ramp_state]  # fmt: skip
            seen = self.channel.perceive(t, view, self.lineup.state, ramp)
        seen_acc, seen_merge = (None, None) if seen is None else self._scoped(seen)
        if round(t / self.dt) % self._every == 0:  # decisions at multiples of the interval, whatever the step
            self._overrides = {}
            state = self.lineup.state
            overrides = self._overrides
            for site in self.sites:
                before = dict(overrides) if overrides else None
                commands = site.decide(t, view if seen_merge is None else seen_merge, overrides)
                if overrides and overrides != before:  # Eq. (13)/(16) on b: its disturbance is this site's
                    for vid, demand in overrides.items():
                        if vid in state and (before is None or before.get(vid) != demand):
                            state[vid].cause = site.index
                            if self.trace is not None:
                                rule = site.attempt.rule if site.attempt is not None else ""
                                self.trace.override_rules[vid] = "eq16" if rule == "eq16" else "eq13"
                if commands:
                    apply(self.session, commands)
            if self._demand_sites:
                self._sample_ramps()
        self._command(view, seen_acc)

    def _scoped(self, seen):
        """(what the ACC law sees, what the merge rules see) under ``comms.scope``."""
        scope = self.channel.comms.scope
        return (seen if scope != "merge" else None), (seen if scope != "acc" else None)

    def step_listener(self):
        """A ``traci.StepListener`` (also accepted by libsumo) that calls :meth:`step`."""
        return self.session.step_listener(self.step)

    def _register(self, t: float) -> None:
        departed, arrived = self.session.departed(), self.session.arrived()
        self._lineup_may_change = bool(departed or arrived)
        self._arrived = frozenset(arrived) if arrived else _NONE
        if self._departed_types:
            self._departed_types = {}
        for vid in departed:
            vtype = self.session.vehicle_type(vid)
            self.departed_by_type[vtype] = self.departed_by_type.get(vtype, 0) + 1
            if vtype in self._ramp_types and self._register_ramp(vid, vtype, t):
                continue  # SUMO drives it to x_g; control starts at release
            if vtype not in self._av_types:
                self._foreign.add(vid)
                continue
            self._departed_types[vid] = vtype  # driven once it is seen on the AV lane
            for logic in self.sites:
                held = logic.head_departed(vid, t)
                if held is not None:  # a placed ramp head: held at x_g from this step on
                    self.session.take_control(vid)
                    apply(self.session, held)
        if self._demand_sites:
            started = self.session.stops_started()
            if started:
                for vid in started:
                    if self.session.lane_of(vid) in self._hold_lanes:
                        self._at_stop.add(vid)
        for vid in arrived:
            self._foreign.discard(vid)
            self._at_stop.discard(vid)
            for logic in self._demand_sites:
                logic.forget(vid)

    def _register_ramp(self, vid: str, vtype: str, t: float) -> bool:
        """Hand a ramp vehicle of the user's demand to the site whose hold point is on its route."""
        edges = set(self.session.route(vid))
        for logic in self._demand_sites:
            site = logic.site
            if vtype in site.ramp_types and site.hold_lane.rpartition("_")[0] in edges:
                apply(self.session, logic.register_ramp_vehicle(vid, t))
                return True
        return False

    def _read(self) -> LaneView:
        session, lanes, lineup = self.session, self._av_lanes, self.lineup
        counts = session.lane_counts(lanes)
        entered = tuple(map(session.lane_ids, self._entry_lanes))
        exited = tuple(map(session.lane_ids, self._exit_lanes)) if self._exit_lanes else ()
        if (
            not self._skip_settled
            or self._lineup_may_change
            or entered != self._entered
            or exited != self._exited
            or sum(counts) != len(lineup.ids)
            or self._merging()
            or self.acc.leaving
        ):
            ids, counts = session.lane_vehicles(lanes)
            if ids != lineup.ids and (self.acc.leaving or self._may_join(ids, lineup.state)):
                ids, counts = session.lane_vehicles_in_order(lanes)
        else:
            ids = lineup.ids
        self._entered, self._exited = entered, exited
        if ids != lineup.ids:
            self._admit(ids)
            lineup.realign(ids, self._ramp_state)
        active = (set(lineup.active) if lineup.active else _NONE) if self._skip_settled else None
        view = LaneView(lineup.ids, lineup.index, counts, self._av_offsets, self._view_getters, self.p.v_max, active)
        if self._leaving or self.acc.leaving:
            self._hand_back_leaving(view)
        if self.acc.leaving:
            self._check_leavers(view)
        for site in self.sites:
            if site.attempt is None:
                site.m = None
                continue
            site.read_m()
            if site.m is not None:  # its speed, for Eqs. (6)-(7) once it is on the AV lane
                self._ramp_state[site.attempt.vid].v_seen = site.m[1]
        return view

    def _may_join(self, ids: tuple[str, ...], state: dict) -> bool:
        """Whether a vehicle new to the AV lane came neither by departure nor by a merge."""
        departed, ramp = self._departed_types, self._ramp_state
        new = [vid for vid in ids if vid not in state]
        return any(vid not in departed and vid not in ramp for vid in new)

    def _admit(self, ids: tuple[str, ...]) -> None:
        """Take over the vehicles new to the AV lane, give back those that left it alive."""
        state, session = self.lineup.state, self.session
        present = set(ids)
        for vid in [vid for vid in state if vid not in present]:
            self._leaving.pop(vid, None)
            self.acc.leaving.pop(vid, None)
            self._leave_end.pop(vid, None)
            self._leave_lane.pop(vid, None)
            modes = self._modes.pop(vid, None)
            if vid not in self._arrived and modes is not None:
                if len(modes) > 2:  # left for its route: no speed-gain changes back onto the AV lane
                    speed_mode, lc_mode, decel = modes
                    modes = (speed_mode, lc_mode & ~0b11_0000, decel)
                session.hand_back(vid, *modes)  # changed off, or drove off the AV lane's end
                self.handed_back += 1
        for vid in ids:
            if vid in state:
                continue
            if vid in self._foreign:
                raise ControlError(self._intrusion(vid, self.session.vehicle_type(vid)))
            merged = self._ramp_state.get(vid)
            if merged is None:
                vtype = self._departed_types.get(vid)
                if vtype is None:  # came from another lane: a join
                    vtype = session.vehicle_type(vid)
                    if vtype not in self._av_types:
                        raise ControlError(self._intrusion(vid, vtype))
                    self.joined += 1
                if vtype in self._ramp_types or self._is_ramp_head(vid):
                    raise ControlError(
                        f"ramp vehicle {vid!r} (vType {vtype!r}) reached the AV lane without a merge by the controller"
                    )
            elif not self._merged_now(vid):
                raise ControlError(f"ramp vehicle {vid!r} reached the AV lane without a merge by the controller")
            self._modes[vid] = session.modes(vid) if merged is None else (31, 1621)
            if merged is None:
                session.take_control(vid)
            leave_at = self._path.leave_point(session.route_ahead(vid))
            if leave_at is not None:
                self._leaving[vid] = leave_at

    def _hand_back_leaving(self, view: LaneView) -> None:
        """Start the leave of every AV within ``handback_distance`` of the end of the last
        AV-lane lane its route can use: it asks SUMO for the lane change at every tick, and
        the controller keeps its speed until it has left the AV lane (then SUMO drives it)."""
        index = view.index
        for vid, s_end in list(self._leaving.items()):
            i = index.get(vid)
            if i is not None and view.x(i) >= s_end - self.handback_distance:
                del self._leaving[vid]
                self.acc.leaving[vid] = self.p.v_max - self._leave_dv
                self._leave_end[vid] = s_end
                self._leave_lane[vid], decel = self.session.exit_side(vid, self.leave_decel)
                self._modes[vid] = (*self._modes[vid][:2], decel)
                self.lineup.active.add(vid)
                self.leavers += 1
        if self.acc.leaving and round(self.session.time() / self.dt) % self._every == 0:
            for vid, side in self._leave_lane.items():  # asked again every tick: SUMO changes when it is safe
                if not side:  # not known on a junction's internal lane: asked again on the next lane
                    side = self._leave_lane[vid] = self.session.exit_side(vid, self.leave_decel)[0]
                self.session.request_lane_change(vid, side, self.timing.dt * self._every)

    def _check_leavers(self, view: LaneView) -> None:
        """A leaving AV still on the AV lane where it would have to brake harder than d_max
        to stop D before the end of its last lane stops the run: SUMO found no gap for it, and
        stopping it on the AV lane would endanger the AVs behind it (docs/PLUGIN.md)."""
        index, p = view.index, self.p
        b = p.d_max
        for vid in self.acc.leaving:
            i = index.get(vid)
            if i is None:
                continue
            v, s_end = view.v(i), self._leave_end[vid]
            if view.x(i) + v * p.tau + v * v / (2.0 * b) + p.D > s_end:
                raise ControlError(
                    f"AV {vid!r} must leave the AV lane before s = {s_end:.0f} m, but SUMO found no gap to "
                    f"change lanes in the last {self.handback_distance:.0f} m; stopping it on the AV lane would "
                    "endanger the AVs behind it: give it more room (handback_distance) or less traffic beside"
                )

    def _intrusion(self, vid: str, vtype: str) -> str:
        ramp = sorted({t for logic in self.sites for t in logic.site.ramp_types})
        return (
            f"vehicle {vid!r} of vType {vtype!r} is on the AV lane, and {vtype!r} is neither an AV type "
            f"({', '.join(sorted(self._av_types - set(ramp)))}) nor a ramp type ({', '.join(ramp)}): add it to "
            "av_types (mainline AVs) or to its site's ramp_types, or restrict the AV lane's permissions"
        )

    def _is_ramp_head(self, vid: str) -> bool:
        return any(
            att is not None and att.vid == vid for logic in self.sites for att in (logic.attempt, logic.next_attempt)
        )

    def _merged_now(self, vid: str) -> bool:
        return any(logic.attempt is not None and logic.attempt.vid == vid and logic.attempt.phase is _MERGING
                   for logic in self.sites)  # fmt: skip

    def _sample_ramps(self) -> None:
        """Per decision tick, for the sites of the user's demand: how many of each ramp's
        vehicles SUMO could not insert, and whether the queue reaches back to the ramp's start."""
        pending = self.session.pending()
        if pending or self._pending_site:
            known = self._pending_site
            self._pending_site = {vid: known[vid] if vid in known else self._site_of_route(vid) for vid in pending}
        counts = [0] * len(self.sites)
        for k in self._pending_site.values():
            if k >= 0:
                counts[k] += 1
        room = 2.0 * (self.p.vehicle_length + self.p.min_gap)
        session = self.session
        for logic in self._demand_sites:
            st, k = logic.stats, logic.index
            st.pending = counts[k]
            if counts[k] > st.pending_max:
                st.pending_max = counts[k]
            spilled = counts[k] > 0
            if not spilled:
                last = logic.queue.last_waiting()
                if last is not None and session.lane_of(last) == logic.first_ramp_lane:
                    pos, speed = session.position_speed(last)
                    spilled = pos < room and speed < 1.0
            st.spill_samples += spilled

    def _site_of_route(self, vid: str) -> int:
        edges = set(self.session.route(vid))
        for logic in self._demand_sites:
            if (
                logic.site.hold_lane.rpartition("_")[0] in edges
                and self.session.vehicle_type(vid) in logic.site.ramp_types
            ):
                return logic.index
        return -1

    def _check_teleports(self, teleports: tuple[str, ...]) -> None:
        """No vehicle of the controller's may be teleported (it would reach the AV lane unmerged)."""
        queued = {vid for logic in self._demand_sites for vid in logic.queue.waiting_ids()}
        for vid in teleports:
            if vid in self.lineup.state or vid in self._ramp_state or vid in queued:
                raise ControlError(
                    f"SUMO teleported vehicle {vid!r} (a vehicle on the AV lane or queued at a site): run SUMO "
                    "with --time-to-teleport -1 (docs/PLUGIN.md)"
                )

    def _command(self, view: LaneView, seen=None) -> None:
        """The ACC loop for every AV that is active, follows an active AV, or is overridden
        (every other AV's update is exactly a no-op), then each site's ramp vehicle. With
        imperfect communication each AV sees its leader as received (``seen``)."""
        if not self._skip_settled or view.active_ids or self._overrides or self._any_episode():
            index = view.index
            overrides = {index[vid]: demand for vid, demand in self._overrides.items() if vid in index}
            braking = set()
            for site in self.sites:
                if not site.appendix_a.episodes:
                    continue
                for b in site.braking():
                    if b in index:
                        braking.add(index[b])
                        self.lineup.state[b].cause = site.index
            self.acc.run(view, self.lineup, overrides, braking, seen)
        for site in self.sites:
            if site.m is None:
                continue
            if self.trace is not None:
                site.trace_m(self.trace)
            cmd = site.command()
            if cmd is not None:
                self._set_speed(cmd.vid, cmd.speed)

    def _any_episode(self) -> bool:
        for site in self.sites:  # noqa: SIM110 - per step: a loop is cheaper than any() of a generator
            if site.appendix_a.episodes:
                return True
        return False

    def _merging(self) -> bool:
        """Whether a ramp vehicle was told to change into the AV lane at the last step."""
        for site in self.sites:  # noqa: SIM110 - as in _any_episode
            if site.attempt is not None and site.attempt.phase is _MERGING:
                return True
        return False

    # --- results -------------------------------------------------------------------------
    @property
    def stats(self):
        """The AV lane's running sums (Eqs. 6-7) and safety figures."""
        return self.acc.stats

    @property
    def updates(self) -> int:
        """AV updates computed so far (vehicle-steps; the rest were exact no-ops, skipped)."""
        return self.acc.updates

    @property
    def merges(self) -> int:
        return sum(site.stats.merges for site in self.sites)

    @property
    def failed_merges(self) -> int:
        return sum(site.stats.failed_merges for site in self.sites)

    def events_frame(self):
        """The events (release, merge, failed, appendix_a_start/end) as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.events)

    def write_events(self, path) -> None:
        """Write the events table to ``path`` (CSV)."""
        self.events_frame().to_csv(path, index=False)

    def lane_metrics(self, t_max: float | None = None) -> dict[str, float]:
        """a_tot and d_tot (Eqs. 6-7, normalised by M T_max) and the AV-lane safety figures."""
        t_max = t_max if t_max is not None else self.session.time()
        s, m = self.stats, self.merges
        return {
            "a_tot": normalised_rms(s.acc_sq, m, t_max),
            "d_tot": normalised_rms(s.dec_sq, m, t_max),
            "t_max_s": t_max,
            "merges": m,
            "min_gap_m": s.min_gap,
            "max_decel_mps2": s.max_decel,
            "negative_gaps": s.negative_gaps,
            "speed_violations": s.speed_violations,
        }

    def site_metrics(self, t_max: float | None = None) -> dict[str, dict]:
        """Per-site results (docs/PLUGIN.md, *Per-site results*): merges, releases, failed
        merges, merge rate, head-of-queue wait and time in queue (mean, 95th percentile,
        largest), queue length (time mean, largest), queue spill-back, vehicles SUMO could
        not insert, entry speed, and a_tot/d_tot of the AV-lane accelerations this site's
        merges caused (Eqs. 6-7 normalised by this site's merges and T_max)."""
        t_max = t_max if t_max is not None else self.session.time()
        out = {}
        for logic in self.sites:
            st = logic.stats
            acc_sq, dec_sq = self.acc.site_sq.get(logic.index, (0.0, 0.0))
            samples = st.queue_samples
            out[logic.site.name] = {
                "merges": st.merges,
                "releases": st.releases,
                "failed_merges": st.failed_merges,
                "merge_rate_per_s": st.merges / t_max if t_max > 0 else float("nan"),
                "mean_wait_s": mean_or_nan(st.waits),
                "p95_wait_s": quantile_or_nan(st.waits, 0.95),
                "max_wait_s": max_or_nan(st.waits),
                "mean_queue_time_s": mean_or_nan(st.queue_times),
                "p95_queue_time_s": quantile_or_nan(st.queue_times, 0.95),
                "max_queue_time_s": max_or_nan(st.queue_times),
                "mean_queue_length": st.queue_sum / samples if samples else float("nan"),
                "max_queue_length": st.queue_max if samples else float("nan"),
                "spillback_share": st.spill_samples / samples if samples and not logic.queue.managed else float("nan"),
                "not_inserted": st.pending if not logic.queue.managed else float("nan"),
                "max_not_inserted": st.pending_max if not logic.queue.managed else float("nan"),
                "entry_speed_mps": mean_or_nan(st.entry_speeds),
                "a_tot": normalised_rms(acc_sq, st.merges, t_max),
                "d_tot": normalised_rms(dec_sq, st.merges, t_max),
            }
        return out

    def metrics_frame(self, t_max: float | None = None):
        """:meth:`site_metrics` as a tidy pandas DataFrame: one row per site and metric."""
        import pandas as pd

        rows = [
            {"site": site, "metric": name, "value": float(value)}
            for site, metrics in self.site_metrics(t_max).items()
            for name, value in metrics.items()
        ]
        return pd.DataFrame(rows, columns=["site", "metric", "value"])
