"""The merging controller: the paper's method as the phases of a step on a simulation session.

After every SUMO step, :meth:`HovController.step` runs:

1. ``_register``: the last step's departures and arrivals (:class:`Admission`: departed AVs
   are driven once they are on the AV lane, placed ramp heads held at x_g, ramp vehicles of
   a user's demand handed to their site);
2. ``_read``: the AV lane's line-up, re-read only when it may have changed
   (:class:`LineUpChanges`), its newcomers taken over and its leavers given back, as a lazy
   view (:class:`sumo_hov.control.lane_view.LaneView`); the leaving AVs (:class:`Leaving`);
   each site's ramp vehicle m in the site's x;
3. ``_perceive``: with imperfect communication, what the rules see of the other vehicles;
4. ``_decide``, every decision interval: each site's :meth:`SiteLogic.decide` (queue,
   release, approach, region rules and gate, Appendix A), whose commands are applied at once,
   the sites' overrides of b blamed on them; the ramps of a user's demand sampled;
5. ``_command``: the ACC loop (:class:`sumo_hov.control.acc_loop.AccLoop`) for every AV whose
   update is not known to be a no-op, then each site's ramp-vehicle speed.

The controller owns each AV's acceleration state; SUMO's car-following never moves an AV.
The parts live in :mod:`sumo_hov.control`, each reading SUMO through a small port of its own;
this module wires them to the session (:class:`sumo_hov.control.ports.SessionPort`).
"""

from __future__ import annotations

from functools import partial

import numpy as np

from sumo_hov.control.acc_loop import AccLoop
from sumo_hov.control.admission import Admission
from sumo_hov.control.arguments import shared_av_lane, site_logics
from sumo_hov.control.changes import LineUpChanges
from sumo_hov.control.commands import apply
from sumo_hov.control.comms import Channel, CommandLine
from sumo_hov.control.geometry import MergeSite
from sumo_hov.control.lane_view import LaneView
from sumo_hov.control.leaving import AvPath, Leaving
from sumo_hov.control.lineup import LineUp
from sumo_hov.control.policing import ControlError, Policing
from sumo_hov.control.ports import SessionPort
from sumo_hov.control.ramp_demand import RampDemand
from sumo_hov.control.records import Phase, Role, StepTiming, VehicleState
from sumo_hov.control.results import ResultMethods
from sumo_hov.control.sensing import Sensor
from sumo_hov.control.site_logic import SiteLogic
from sumo_hov.control.trace import Trace, window_of
from sumo_hov.model.params import Comms, ModelParams, Sensing

__all__ = ["ControlError", "HovController", "SiteLogic"]

_NONE: frozenset[str] = frozenset()
_NO_BRAKES: dict[str, int] = {}  # returned while no Appendix A episode is open: never written to
_MERGING = Phase.MERGING  # a module constant: checked every step


class HovController(ResultMethods):
    """The paper's method on a running simulation: ACC for every AV on the AV lane, and the
    merging rules at each merge site. Call :meth:`step` after every SUMO step (or attach it
    as a ``traci.StepListener`` with :meth:`step_listener`)."""

    def __init__(
        self,
        session: SessionPort,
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
        failed_merges: str = "remove",
        integration: str = "second_order",
        sensing: Sensing | None = None,
    ):
        av_lanes = shared_av_lane(sites, refill)
        self.session, self.p, self.dt, self.refill = session, params, step_length, refill
        self.timing = StepTiming.of(step_length, decision_interval, params.tau, integration == "first_order")
        self._every = self.timing.every
        self._av_lanes = tuple(av_lanes)
        self._av_offsets = tuple(float(av_lanes[lane]) for lane in self._av_lanes)
        self.lineup = LineUp()
        self._ramp_state: dict[str, VehicleState] = {}  # ramp vehicles of every site
        self.channel = Channel(comms, step_length, comms_seed) if comms is not None and not comms.ideal else None
        """What the rules see of the other vehicles (None: exactly what SUMO reports, the paper's
        ideal communication); docs/MODEL.md, *Imperfect communication*."""
        self.sensor = Sensor.of(sensing, comms, step_length, comms_seed)
        """What each AV's own sensors read of its leader for Eq. (1), from ``comms_seed``'s streams
        (None: exactly what SUMO reports); docs/MODEL.md, *On-board sensing*."""
        self._skip_settled = skip_settled and self.channel is None and self.sensor is None  # readings change
        late = self.channel is not None and self.channel.lag > 0 and comms.scope != "acc" and comms.commands == "late"
        self._commands = CommandLine(self.channel.lag) if late else None  # m's commands to b over V2V
        getters = session.getters()  # the adapter's cheapest per-step calls
        self._refresh, self._time = session.refresh, session.time
        self._view_getters, self._set_speed = getters, getters[2]
        self.acc = AccLoop(params, self.timing, self._set_speed, self._skip_settled, session.acceleration,
                           session.emergency_decel)  # fmt: skip
        self._entry_lanes = session.entry_lanes(self._av_lanes)
        exit_lanes = session.exit_lanes(self._av_lanes)
        self.events: list[dict] = []
        self.sites = site_logics(sites, params, self.timing, session, self._ramp_state, self.events, refill,
                                 ramp_arrivals, failed_merges)  # fmt: skip
        self._overrides: dict[str, float] = {}
        self.trace: Trace | None = None
        """The controller's states inside the trajectory windows, once :meth:`record_trajectories` was called."""
        self._build_parts(frozenset(av_types), exit_lanes, handback_distance, leave_decel)

    def _build_parts(self, av_types: frozenset[str], exit_lanes: tuple[str, ...], handback: float, decel: float):
        """The parts that take control and give it back, each on its port of the session."""
        session, lanes, apply_commands = self.session, self._av_lanes, partial(apply, self.session)
        self.demand = RampDemand(session, self.sites, self.p, apply_commands)
        self.police = Policing(self.sites, av_types, self.demand.ramp_types, session.vehicle_type)
        path = AvPath(lanes, self._av_offsets, session.api.lane.getLength, session.api.lane.getLinks)
        self.leaving = Leaving(session, path, self.p, self.timing.dt * self._every, self.acc.leaving, handback, decel)
        self.acc.side_lane = self.leaving.beside
        self.admission = Admission(session, self.sites, av_types, self.lineup, self._ramp_state, self.demand,
                                   self.police, self.leaving, apply_commands)  # fmt: skip
        self.changes = LineUpChanges(session, lanes, self._entry_lanes, exit_lanes, not self._skip_settled,
                                     self._merging, self.acc.leaving, self.admission.may_join)  # fmt: skip
        self.departed_by_type = self.admission.departed_by_type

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

    def roles(self) -> dict[str, Role]:
        """Each vehicle the controller has now and its role (read-only; sumo-gui's colours)."""
        out = dict.fromkeys(self.lineup.ids, Role.AV)
        for site in self.sites:
            out.update(site.roles())
        return out

    def step_listener(self):
        """A ``traci.StepListener`` (also accepted by libsumo) that calls :meth:`step`."""
        return self.session.step_listener(self.step)

    # --- the pipeline --------------------------------------------------------------------
    def step(self) -> None:
        """Run all phases once; call after every SUMO step."""
        self._refresh()
        t = self._time()
        if self.trace is not None:
            self.trace.t = t
        tick = self._every == 1 or round(t / self.dt) % self._every == 0  # decisions at multiples of the interval
        self._register(t)
        view = self._read(tick)
        seen_acc = seen_merge = None  # the paper's ideal communication: the rules see what SUMO reports
        if self.channel is not None:
            seen_acc, seen_merge = self._perceive(t, view)
        if self.sensor is not None:  # Eq. (1)'s on-board reading, lagged or noisy
            seen_acc = self.sensor.perceive(t, view, self.lineup.state)
        if tick:
            self._decide(t, view if seen_merge is None else seen_merge)
        self._command(view, seen_acc)

    def _register(self, t: float) -> None:
        """Departures and arrivals; no vehicle of the controller's may have been teleported."""
        self.changes.may_change = self.admission.register(t)
        teleports = self.session.starting_teleports()
        if teleports:
            self.police.teleports(teleports, self.lineup.state, self._ramp_state, self.demand.queued())

    def _read(self, tick: bool) -> LaneView:
        """The line-up and the view of the AV lane; the leaving AVs; each site's m."""
        lineup = self.lineup
        ids, counts = self.changes.read(lineup.ids)
        if ids is not lineup.ids and ids != lineup.ids:  # the same tuple unless re-read: no item compared
            new = lineup.newcomers(ids)
            self.admission.admit(ids, new)
            lineup.realign(ids, new, self._ramp_state)
        active = (set(lineup.active) if lineup.active else _NONE) if self._skip_settled else None
        view = LaneView(lineup.ids, lineup.index, counts, self._av_offsets, self._view_getters, self.p.v_max, active)
        leaving = self.leaving
        if leaving.planned or leaving.floors:
            leaving.start(view, lineup.active, tick)
        if leaving.floors:
            leaving.check(view)
        for site in self.sites:
            if site.attempt is None:
                site.m = None
                continue
            site.read_m()
            if site.m is not None:  # its speed, for Eqs. (6)-(7) once it is on the AV lane
                self._ramp_state[site.attempt.vid].v_seen = site.m[1]
        return view

    def _perceive(self, t: float, view: LaneView) -> tuple:
        """With imperfect communication: (what the ACC law sees, what the merge rules see)
        under ``comms.scope`` (None: exactly what SUMO reports)."""
        ramp = [(site.attempt.vid, site.m[0] + site.site.s0, site.m[1], self._ramp_state[site.attempt.vid].a)
                for site in self.sites if site.m is not None and site.attempt.vid in self._ramp_state]  # fmt: skip
        seen = self.channel.perceive(t, view, self.lineup.state, ramp)
        scope = self.channel.comms.scope
        return (seen if scope != "merge" else None), (seen if scope != "acc" else None)

    def _decide(self, t: float, view) -> None:
        """Each site's decision tick, its commands applied at once; the ramps of a user's demand sampled."""
        self._overrides = {}
        overrides = self._overrides
        for site in self.sites:
            before = dict(overrides) if overrides else None
            commands = site.decide(t, view, overrides)
            if overrides and overrides != before:
                self._blame(site, before)
            if commands:
                apply(self.session, commands)
        if self.demand.sites:
            self.demand.sample()

    def _blame(self, site: SiteLogic, before: dict[str, float] | None) -> None:
        """Eq. (13)/(16) on b: the disturbance of each newly overridden vehicle is this site's."""
        state = self.lineup.state
        for vid, demand in self._overrides.items():
            if vid in state and (before is None or before.get(vid) != demand):
                state[vid].cause = site.index
                if self.trace is not None:
                    rule = site.attempt.rule if site.attempt is not None else ""
                    self.trace.override_rules[vid] = "eq16" if rule == "eq16" else "eq13"

    def _command(self, view: LaneView, seen=None) -> None:
        """The ACC loop for every AV that is active, follows an active AV, or is overridden
        (every other AV's update is exactly a no-op), then each site's ramp vehicle. With
        imperfect communication each AV sees its leader as received (``seen``)."""
        if not self._skip_settled or view.active_ids or self._overrides or self._any_episode():
            index = view.index
            demands, brakes = self._overrides, self._brakes()
            if self._commands is not None:  # m's commands reach b over the channel, late
                self._commands.send(round(self.session.time() / self.dt), demands, brakes)
                demands, brakes = self._commands.overrides, self._commands.braking
            overrides = {index[vid]: demand for vid, demand in demands.items() if vid in index} if demands else demands
            braking = set()
            for b, cause in brakes.items() if brakes else ():
                if b in index:
                    braking.add(index[b])
                    self.lineup.state[b].cause = cause
            self.acc.run(view, self.lineup, overrides, braking, seen)
        for site in self.sites:
            if site.m is None:
                continue
            if self.trace is not None:
                site.trace_m(self.trace)
            cmd = site.command()
            if cmd is not None:
                self._set_speed(cmd.vid, cmd.speed)

    def _brakes(self) -> dict[str, int]:
        """b -> the site whose Appendix A braking at d'_max holds b now."""
        if not self._any_episode():
            return _NO_BRAKES
        return {b: site.index for site in self.sites if site.appendix_a.episodes for b in site.braking()}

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

    # --- what was taken over and given back (the results: sumo_hov.control.results) -------
    @property
    def joined(self) -> int:
        """AVs taken over on the AV lane that neither departed there nor merged at a site."""
        return self.admission.joined

    @property
    def handed_back(self) -> int:
        """AVs given back to SUMO alive (they changed off the AV lane, or drove off its end)."""
        return self.admission.handed_back

    @property
    def leavers(self) -> int:
        """AVs whose route leaves the AV lane, given SUMO's lane changing back to leave it."""
        return self.leaving.leavers
