"""The merging controller: steps through the paper's rules on top of a SUMO session.

After every SUMO step, :meth:`HovController.step` runs a short pipeline of phases:

1. ``_register``: take control of departed AVs (SUMO's speed checks and lane changes
   off), hand ramp vehicles of a user's demand to their site, forget arrived ones;
2. ``_read``: the AV lane's line-up, lane by lane, as a view that reads a vehicle's
   position (mapped to the corridor's s) and speed from SUMO when first asked; and each
   site's ramp vehicle m, mapped to the site's x;
3. ``SiteLogic.decide`` for every site (every decision interval): queue, release
   (Eqs. 8-11), approach and entry speed, the region rules and the merge gate (Eqs. 4, 5,
   13-16), Appendix A episodes;
4. ``_command``: for every AV whose update is not known to be a no-op, the acceleration
   integrals of Eqs. (6)-(7) and safety checks from the speeds SUMO reports, then its
   desired acceleration (Eq. 1 / 5 with the sites' overrides), the lag of Eq. (2), the
   limits of Eq. (3), and a speed command where the speed changes; then each site's ramp
   vehicle.

The controller owns each AV's acceleration state; SUMO's car-following never moves an AV.
An AV that cruises at v_max with no acceleration, at equilibrium spacing or more behind a
leader that does too, is *settled*: its update is exactly a no-op (docs/PERFORMANCE.md),
so it is neither read nor computed until its leader becomes active or a rule overrides it.
"""

from __future__ import annotations

from bisect import bisect_left
from dataclasses import dataclass, field

import numpy as np

from sumo_hov.acc import held_demand, lag_factors, mid_lag_factor, vehicle_step
from sumo_hov.config import ModelParams
from sumo_hov.merge import (
    appendix_a_release,
    appendix_a_trigger,
    appendix_a_watched,
    approach_step,
    expected_entry_speed,
    hold_time,
    pair_releases,
    region_decision,
    release_lookahead,
    release_pair,
)
from sumo_hov.sim import Session
from sumo_hov.site import MergeSite


@dataclass
class Attempt:
    """The one ramp vehicle of a site that is at x_g or on its way to merging."""

    vid: str
    queued_at: float
    """Time it joined the queue (arrival for finite demand, else when placed) [s]."""
    head_at: float | None = None
    """Time it stood at x_g as head of the queue [s]."""
    phase: str = "placed"
    """placed -> waiting -> approach -> region -> merging."""
    release_at: float | None = None
    m_demand: float = 0.0


@dataclass
class Episode:
    """An Appendix A watch on the follower b of a freshly merged vehicle m."""

    m: str
    b: str
    braking: bool = False


@dataclass
class LaneStats:
    """Running sums and extremes on the AV lane, from SUMO's reported speeds and positions."""

    acc_sq: float = 0.0
    """Sum over AV-lane vehicles of the integral of theta(a) a^2 dt (Eq. 6) [m^2/s^3]."""
    dec_sq: float = 0.0
    """Same for theta(-a) a^2 (Eq. 7)."""
    min_gap: float = float("inf")
    """Smallest bumper-to-bumper gap on the AV lane [m]."""
    max_decel: float = 0.0
    """Largest deceleration of an AV-lane vehicle between two steps [m/s^2]."""
    speed_violations: int = 0
    """AV-lane samples with a speed outside [0, v_max]."""
    negative_gaps: int = 0


@dataclass
class SiteStats:
    """What one merge site measured."""

    merges: int = 0
    failed_merges: int = 0
    waits: list[float] = field(default_factory=list)
    """Head-of-queue waits at x_g [s]."""
    queue_times: list[float] = field(default_factory=list)
    """Release time minus the time the vehicle joined the queue [s]."""
    entry_speeds: list[float] = field(default_factory=list)
    queue_samples: int = 0
    queue_sum: float = 0.0
    queue_max: int = 0


_NONE: frozenset[str] = frozenset()
_TOL = 1e-9
SETTLE_DEMAND = 1e-8
"""[m/s^2] Largest negative demand of a vehicle that may settle: far above the noise of
SUMO's positions (~1e-13 m x alpha/h), far below the ~1e-7 at which a demand could move
a speed by SPEED_SNAP in one 0.1 s step (the speed change of a first step from a = 0 is
a^d (dt - tau (1 - e^(-dt/tau)))). Whether a vehicle settles is decided on the outcome of
its update, so this is a threshold for speed, not for correctness."""


def _sum(values: list[float]) -> float:
    """The sum numpy's reduction gives (the reference's order), without numpy for 1 or 2."""
    if len(values) <= 2:
        return values[0] + values[1] if len(values) == 2 else values[0]
    return float(np.sum(values))


class SiteLogic:
    """The ramp queue, release, merge gate and Appendix A of one merge site (Eqs. 4, 8-16).

    Works in the site's own x (x = 0 at its merge region); the AV-lane view it is given is
    in the corridor's coordinate s, with x = s - s0.
    """

    def __init__(self, ctrl: HovController, site: MergeSite, ramp_arrivals: np.ndarray | None = None):
        self.ctrl = ctrl
        self.site = site
        self.p = ctrl.p
        self.stats = SiteStats()
        self.attempt: Attempt | None = None
        self.episodes: list[Episode] = []
        self._arrivals = None if ramp_arrivals is None else list(np.sort(ramp_arrivals))
        self._next_arrival = 0
        self._placed = 0
        self._queue: list[tuple[str, float]] = []  # demand mode: (ramp vehicle, departure), in order
        self._v_m0 = expected_entry_speed(site.hold_x, self.p)
        self._release_skip: tuple | None = None
        """(decision ticks the cruising pairs cannot release, for which m, line-up, how many
        vehicles were read, which of them were active)."""
        self._t_m = hold_time(site.hold_x, self.p)
        self._tick_advance = self.p.v_max * ctrl.dt * ctrl._every * (1.0 + 1e-9)
        """Largest advance of a vehicle at v_max between two decision ticks [m]."""
        self.m: tuple[float, float] | None = None
        """(x_m, v_m) of the ramp vehicle this step, while it is on the ramp."""
        self.m_lane = ""
        """The lane the ramp vehicle is on this step."""
        self.next_attempt: Attempt | None = None
        """The next head, placed at x_g while ``attempt`` merges (refill at the gate)."""

    # --- reading -------------------------------------------------------------------------
    def read_m(self) -> None:
        self.m = None
        att = self.attempt
        if att is not None and att.vid in self.ctrl._ramp_state:
            lane, pos, speed = self.ctrl.session.vehicle_state(att.vid)
            offset = self.site.ramp_lanes.get(lane)
            if offset is not None:
                self.m, self.m_lane = (pos + offset, speed), lane

    # --- decisions -----------------------------------------------------------------------
    def decide(self, t: float, view: _View, overrides: dict[str, float]) -> None:
        self._update_episodes(t, view)
        att = self.attempt
        if att is not None and att.phase == "merging" and att.vid in view.index:
            self._merge_completed(t, view)
            att = None
        if att is None:
            self._place_next(t)
            att = self.attempt
            self.read_m()  # the new head, if it is there already, is held from this step on
        self._sample_queue(t)
        if att is None or self.m is None:
            return
        x_m, v_m = self.m
        if att.phase == "merging":
            raise RuntimeError(f"SUMO did not carry out the lane change of {att.vid} into the AV lane")
        if att.phase == "waiting":
            pair = self._release_pair(view, att)
            if pair is not None:
                att.phase, att.release_at = "approach", t
                self.stats.waits.append(t - att.head_at)
                self.stats.queue_times.append(t - att.queued_at)
                if self.site.queue == "demand":
                    self.ctrl.session.resume(att.vid)
                    self.ctrl.session.take_control(att.vid)
                self._event(t, "release", att.vid, x_m, v_m, a=view.ids[pair + 1], b=view.ids[pair])
        if att.phase == "approach" and x_m >= 0.0:
            att.phase = "region"
            self.stats.entry_speeds.append(v_m)
        if att.phase == "region":
            self._region_tick(t, view, att, x_m, v_m, overrides)

    def _release_pair(self, view: _View, att: Attempt) -> int | None:
        """Eqs. (8)-(11) on the vehicles upstream of the merge region.

        At a full evaluation, :func:`release_lookahead` tells for how many decision ticks
        the pairs of vehicles cruising at v_max cannot release. Until then, and while the
        line-up stays and no other vehicle there becomes active, only the pairs with a
        vehicle that was active are evaluated (exactly); the others are known not to release.
        """
        skip = self._release_skip
        if skip is not None:
            ticks, vid, ids, n, watched = skip
            if ticks > 0 and vid == att.vid and ids is view.ids and view.active_below(n) <= watched:
                self._release_skip = (ticks - 1, vid, ids, n, watched)
                return self._release_among(view, watched, n)
            self._release_skip = None
        xs, vs = view.upstream_of(self.site.s0)
        pair = release_pair(xs, vs, self.site.hold_x, self.p)
        if pair is None and view.active_ids is not None:
            n = len(xs)
            watched = view.active_below(n)
            pairs = {j for i in watched for j in (i - 1, i)}
            ahead = release_lookahead(xs, self.p.v_max, self.site.hold_x, self.p, leave_out=pairs)
            ticks = int(min(ahead / self._tick_advance, 1e9))
            if ticks > 0:
                self._release_skip = (ticks, att.vid, view.ids, n, watched)
        return pair

    def _release_among(self, view: _View, watched: frozenset[int], n: int) -> int | None:
        """The pair nearest the merge region, among those with a watched vehicle, that releases."""
        s0, t_m, p = self.site.s0, self._t_m, self.p
        for i in sorted({j for k in watched for j in (k - 1, k) if 0 <= j < n - 1}, reverse=True):
            x_b = view.x(i) - s0
            if x_b < 0.0 and pair_releases(x_b, view.v(i), view.x(i + 1) - s0, view.v(i + 1), t_m, p):
                return i
        return None

    def _region_tick(self, t, view: _View, att: Attempt, x_m: float, v_m: float, overrides) -> None:
        p, site = self.p, self.site
        if x_m + v_m * self.ctrl.dt * self.ctrl._every >= site.merge_length:  # would pass L before the next tick
            self.ctrl.session.remove_vehicle(att.vid)
            self.stats.failed_merges += 1
            self._event(t, "failed", att.vid, x_m, v_m)
            self.ctrl._ramp_state.pop(att.vid, None)
            self.attempt = None
            self.m = None
            self._place_next(t)
            return
        s0 = site.s0
        j = view.first_at_or_after(x_m, s0)  # a is the first AV at or ahead of m
        a_id = view.ids[j] if j < len(view.ids) else None
        b_id = view.ids[j - 1] if j > 0 else None
        x_a, v_a = (view.x(j) - s0, view.v(j)) if a_id else (np.inf, p.v_max)
        x_b, v_b = (view.x(j - 1) - s0, view.v(j - 1)) if b_id else (-np.inf, p.v_max)
        a_m = self.ctrl._ramp_state[att.vid][0]
        d = region_decision(x_a, v_a, x_b, v_b, x_m, v_m, a_m, site.merge_length, p)
        att.m_demand = d.m_demand
        if d.b_demand is not None and b_id is not None:
            overrides[b_id] = min(d.b_demand, overrides.get(b_id, d.b_demand))
        if d.merge and self.m_lane in site.accel_lanes:  # not while on a junction's internal lane
            self.ctrl.session.change_lane(att.vid, site.accel_lanes[self.m_lane], self.ctrl.dt)
            att.phase = "merging"
            if self.ctrl.refill == "gate" and site.queue != "demand":
                # the next head is inserted by the step that carries out this lane change,
                # so it stands at x_g at the step m is seen on the AV lane (decision 10)
                self.next_attempt = self._new_head(t)
            spacing = float(x_a - x_b)
            self._event(
                t, "merge", att.vid, x_m, v_m, a=a_id, b=b_id, rule=d.rule, s_a=d.s_a, s_b=d.s_b, spacing=spacing
            )

    def _merge_completed(self, t: float, view: _View) -> None:
        m = self.attempt.vid
        self.stats.merges += 1
        self.ctrl._ramp_state.pop(m, None)
        i = view.index[m]
        if i > 0 and appendix_a_watched(view.v(i - 1) - view.v(i), self.p):
            self.episodes.append(Episode(m=m, b=view.ids[i - 1]))
        self.attempt, self.next_attempt = self.next_attempt, None

    def _update_episodes(self, t: float, view: _View) -> None:
        if not self.episodes:
            return
        kept = []
        for ep in self.episodes:
            i, j = view.index.get(ep.m), view.index.get(ep.b)
            if i is None or j is None or j != i - 1:
                if ep.braking:
                    self._event(t, "appendix_a_end", ep.b, m=ep.m, reason="pair broken")
                continue
            x_m, v_m, x_b, v_b = view.x(i), view.v(i), view.x(j), view.v(j)
            if appendix_a_release(x_m, v_m, x_b, v_b, self.p):
                if ep.braking:
                    self._event(t, "appendix_a_end", ep.b, float(x_b - self.site.s0), float(v_b), m=ep.m)
                continue
            if not ep.braking and appendix_a_trigger(x_m, v_m, x_b, v_b, self.p):
                ep.braking = True
                self._event(t, "appendix_a_start", ep.b, float(x_b - self.site.s0), float(v_b), m=ep.m)
            kept.append(ep)
        self.episodes = kept

    def braking(self):
        """Vehicles b under Appendix A braking now."""
        return (ep.b for ep in self.episodes if ep.braking)

    # --- the ramp queue ------------------------------------------------------------------
    def register_ramp_vehicle(self, vid: str, t: float) -> None:
        """Demand mode: a ramp vehicle of the user's demand departed; it will stop at x_g."""
        site = self.site
        self.ctrl.session.keep_lane(vid)  # SUMO must not merge it on its own
        self.ctrl.session.stop_at(vid, site.hold_lane, site.hold_pos)
        self._queue.append((vid, t))

    def forget(self, vid: str) -> None:
        """A vehicle left the network: it no longer queues here."""
        self._queue = [(v, t) for v, t in self._queue if v != vid]

    def _queue_length(self, t: float) -> int:
        """Vehicles that have arrived at the ramp and are not yet placed at x_g."""
        if self.site.queue == "demand":
            return len(self._queue)
        if self._arrivals is None:
            return 1
        while self._next_arrival < len(self._arrivals) and self._arrivals[self._next_arrival] <= t + _TOL:
            self._next_arrival += 1
        return self._next_arrival - self._placed

    def _place_next(self, t: float) -> None:
        if self.attempt is None:
            self.attempt = self._new_head(t)

    def _new_head(self, t: float) -> Attempt | None:
        """The next vehicle of the queue at x_g: placed there (managed queue) or found
        stopped there (demand); None if the queue is empty or the head not there yet."""
        if self._queue_length(t) <= 0:
            return None
        site = self.site
        if site.queue == "demand":
            head, departed = self._queue[0]
            if not self.ctrl.session.stopped_at(head, site.hold_lane):
                return None
            self._queue.pop(0)
            self.ctrl._ramp_state[head] = [0.0, 0.0, 0.0]
            return Attempt(vid=head, queued_at=departed, head_at=t, phase="waiting")
        vid = f"{site.name}.{self._placed}"
        queued = t if self._arrivals is None else float(self._arrivals[self._placed])
        self.ctrl.session.add_vehicle(vid, site.ramp_route, site.ramp_type, 0, site.hold_pos, 0.0)
        self._placed += 1
        return Attempt(vid=vid, queued_at=queued)

    def _sample_queue(self, t: float) -> None:
        if self._arrivals is None and self.site.queue != "demand":
            return
        att = self.attempt
        waiting = self._queue_length(t) + (att is not None and att.phase in ("placed", "waiting"))
        waiting += self.next_attempt is not None
        s = self.stats
        s.queue_samples += 1
        s.queue_sum += waiting
        s.queue_max = max(s.queue_max, waiting)

    # --- commands ------------------------------------------------------------------------
    def command(self) -> None:
        """Speed command of the ramp vehicle (hold, Eq. 12, or the region rules)."""
        if self.m is None:
            return
        att, p, ctrl = self.attempt, self.p, self.ctrl
        v_m = self.m[1]
        state = ctrl._ramp_state[att.vid]
        if att.phase == "waiting":
            if self.site.queue == "demand":
                return  # SUMO holds it at its stop
            target = 0.0  # hold at x_g
        else:
            if att.phase == "approach":  # Eq. (12) with the lag, integrated exactly
                target, state[0] = approach_step(v_m, state[0], ctrl.dt, self._v_m0, p)
            else:  # the region rules' demand, held over the decision interval
                target, state[0] = vehicle_step(v_m, state[0], att.m_demand, ctrl.dt, ctrl._decay, ctrl._gain, p.v_max)
        if state[1] != target:
            ctrl._getters[2](att.vid, target)
            state[1] = target

    def _event(self, t: float, kind: str, vid: str, x: float | None = None, v: float | None = None, **extra) -> None:
        self.ctrl.events.append(
            {"time": round(t, 6), "site": self.site.name, "event": kind, "vehicle": vid, "x": x, "speed": v, **extra}
        )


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
    ):
        if not sites:
            raise ValueError("at least one merge site is needed")
        self.session = session
        self.p = params
        self.dt = step_length
        self._every = max(1, round(decision_interval / step_length))
        if refill not in ("gate", "merged"):
            raise ValueError(f"refill: {refill!r} is not 'gate' or 'merged'")
        self.refill = refill
        """When a managed queue places its next head at x_g (docs/MODEL.md, decision 10)."""
        self._av_types = frozenset(av_types)
        self._d_prime = params.brake_factor * params.d_max
        self._decay, self._gain = lag_factors(step_length, params.tau)
        self._mid_lag = mid_lag_factor(step_length, params.tau)
        av_lanes = sites[0].av_lanes
        if any(dict(site.av_lanes) != dict(av_lanes) for site in sites):
            raise ValueError("all merge sites must share one AV lane (the same lanes and offsets)")
        self._av_lanes = tuple(av_lanes)
        self._av_offsets = tuple(float(av_lanes[lane]) for lane in self._av_lanes)
        # the AV lane's line-up (vehicles in increasing s) and each vehicle's state:
        # [acceleration, last commanded speed, speed SUMO reported when last read]
        self._ids: tuple[str, ...] = ()
        self._index: dict[str, int] = {}
        self._state: dict[str, list] = {}
        self._ramp_state: dict[str, list[float]] = {}  # ramp vehicle -> [a, v_set, v_prev]
        # vehicles whose last update was not a no-op (docs/PERFORMANCE.md): every other AV
        # cruises at v_max with no acceleration at equilibrium spacing or more, and stays so
        # exactly until its leader is active, so it is neither read nor computed
        self._active: set[str] = set()
        self._skip_settled = skip_settled
        self._getters = session.getters()
        # the line-up changes only by departures, arrivals, merges, and vehicles driving on
        # from lanes outside the AV lane: when none of these happened, the per-lane counts
        # tell all (vehicles keep their order along the lanes)
        self._entry_lanes = session.entry_lanes(self._av_lanes)
        self._entered: tuple = ()
        self._lineup_may_change = True
        self.updates = 0
        """AV updates computed so far (vehicle-steps; the rest were exact no-ops, skipped)."""
        arrivals = ramp_arrivals or {}
        self.sites = [SiteLogic(self, site, arrivals.get(site.name)) for site in sites]
        self._demand_sites = [site for site in self.sites if site.site.queue == "demand"]
        self._ramp_types = frozenset(t for site in self._demand_sites for t in site.site.ramp_types)
        self._foreign: set[str] = set()  # vehicles that are not AVs: must never be on the AV lane
        self._overrides: dict[str, float] = {}
        self.events: list[dict] = []
        self.stats = LaneStats()
        self.departed_by_type: dict[str, int] = {}

    # --- the pipeline --------------------------------------------------------------------
    def step(self) -> None:
        """Run all phases once; call after every SUMO step."""
        self.session.refresh()
        t = self.session.time()
        self._register(t)
        view = self._read()
        if round(t / self.dt) % self._every == 0:  # ticks at multiples of the interval, whatever the step
            self._overrides = {}
            for site in self.sites:
                site.decide(t, view, self._overrides)
        self._command(view)

    def step_listener(self):
        """A ``traci.StepListener`` (also accepted by libsumo) that calls :meth:`step`."""
        from traci import StepListener

        ctrl = self

        class _Listener(StepListener):
            def step(self, t=0):
                ctrl.step()
                return True

        return _Listener()

    def _register(self, t: float) -> None:
        departed, arrived = self.session.departed(), self.session.arrived()
        self._lineup_may_change = bool(departed or arrived)
        for vid in departed:
            vtype = self.session.vehicle_type(vid)
            self.departed_by_type[vtype] = self.departed_by_type.get(vtype, 0) + 1
            if vtype in self._ramp_types and self._register_ramp(vid, vtype, t):
                continue  # SUMO drives it to x_g; control starts at release
            if vtype not in self._av_types:
                self._foreign.add(vid)
            else:
                self.session.take_control(vid)
                for logic in self.sites:
                    for att in (logic.attempt, logic.next_attempt):
                        if att is not None and vid == att.vid:  # a placed head: at rest at x_g from now on
                            att.head_at = t
                            att.phase = "waiting"
                            self._ramp_state[vid] = [0.0, 0.0, np.nan]
                            self._getters[2](vid, 0.0)
        for vid in arrived:
            self._foreign.discard(vid)
            for logic in self._demand_sites:
                logic.forget(vid)

    def _register_ramp(self, vid: str, vtype: str, t: float) -> bool:
        """Hand a ramp vehicle of the user's demand to the site whose hold point is on its route."""
        edges = set(self.session.route(vid))
        for logic in self._demand_sites:
            site = logic.site
            if vtype in site.ramp_types and site.hold_lane.rpartition("_")[0] in edges:
                logic.register_ramp_vehicle(vid, t)
                return True
        return False

    def _read(self) -> _View:
        session, lanes = self.session, self._av_lanes
        counts = session.lane_counts(lanes)
        entered = tuple(map(session.lane_ids, self._entry_lanes))
        if (
            not self._skip_settled
            or self._lineup_may_change
            or entered != self._entered
            or sum(counts) != len(self._ids)
            or self._merging()
        ):
            ids, counts = session.lane_vehicles(lanes)
        else:
            ids = self._ids
        self._entered = entered
        if ids != self._ids:
            if self._foreign and not self._foreign.isdisjoint(ids):
                intruder = sorted(self._foreign.intersection(ids))[0]
                raise RuntimeError(f"vehicle {intruder!r}, not an AV, is on the AV lane: restrict its permissions")
            self._realign(ids)
        active = (set(self._active) if self._active else _NONE) if self._skip_settled else None
        view = _View(self._ids, self._index, counts, self._av_offsets, self._getters, self.p.v_max, active)
        for site in self.sites:
            site.read_m()
            if site.m is not None:  # its speed, for Eqs. (6)-(7) once it is on the AV lane
                self._ramp_state[site.attempt.vid][2] = site.m[1]
        return view

    def _realign(self, ids: tuple[str, ...]) -> None:
        """Carry each vehicle's state over to a new AV-lane line-up (departures, merges, arrivals).

        A vehicle new to the lane (a departure, or a merged ramp vehicle with its state) is
        active; a departure starts with no acceleration, no speed commanded yet, and its
        current speed as previous speed (so it adds nothing to Eqs. 6-7 in its first step).
        """
        state, ramp, active = self._state, self._ramp_state, self._active
        index = {vid: i for i, vid in enumerate(ids)}
        for vid in [vid for vid in state if vid not in index]:  # left the AV lane
            del state[vid]
            active.discard(vid)
        if len(state) < len(ids):
            for vid in ids:
                if vid not in state:
                    state[vid] = list(ramp.get(vid) or (0.0, np.nan, None))
                    active.add(vid)
        self._ids = ids
        self._index = index

    # --- commands ------------------------------------------------------------------------
    def _command(self, view: _View) -> None:
        """Measure, then command, every AV that is active, follows an active AV, or is
        overridden: Eqs. (6)-(7) sums and safety checks from the speeds SUMO reports, then
        Eqs. (1)/(5) with the sites' overrides, (2), (3), and a speed command where the
        speed changes. Every other AV cruises at v_max with no acceleration, at equilibrium
        spacing or more behind a leader that does too: its update is exactly a no-op."""
        p, ids, index, state, active = self.p, view.ids, view.index, self._state, self._active
        n = len(ids)
        if self._skip_settled and not (view.active_ids or self._overrides or self._any_episode()):
            for site in self.sites:  # the whole AV lane is settled (most steps)
                site.command()
            return
        overrides = {index[vid]: demand for vid, demand in self._overrides.items() if vid in index}
        braking = {index[b] for site in self.sites for b in site.braking()}
        if self._skip_settled:
            todo = {index[vid] for vid in view.active_ids}
            todo.update([i - 1 for i in todo if i > 0])
            todo.update(overrides)
            todo.update(braking)
            todo = sorted(todo)  # line-up order: the sums of Eqs. (6)-(7) add in a fixed order
        else:
            todo = range(n)
        d_max, a_max, mid_lag = p.d_max, p.a_max, self._mid_lag
        v_max, dt, length, d_prime = p.v_max, self.dt, p.vehicle_length, self._d_prime
        decay, gain = self._decay, self._gain
        v_lo, v_hi = -_TOL, v_max + _TOL
        stats, set_speed = self.stats, self._getters[2]
        xs, vs = view.read(sorted({*todo, *(i + 1 for i in todo if i + 1 < n)}))
        acc = []
        for i in todo:
            vid = ids[i]
            st = state[vid]
            x, v, a = xs[i], vs[i], st[0]
            # measure (Eqs. 6-7 and the safety checks)
            if st[2] is not None and v != st[2]:
                acc.append((v - st[2]) / dt)
            st[2] = v
            if v < v_lo or v > v_hi:
                stats.speed_violations += 1
            # command: Eq. (1) at the middle of the step, held over it
            if i + 1 < n:
                x_lead = xs[i + 1]
                a_des = held_demand(x_lead, vs[i + 1], state[ids[i + 1]][0], x, v, a, dt, mid_lag, p)
                gap = (x_lead - x) - length
                if gap < stats.min_gap:
                    stats.min_gap = gap
                if gap < 0:
                    stats.negative_gaps += 1
            else:
                a_des = np.inf  # free road
            a_des = min(max(a_des, -d_max), a_max)  # Eq. (3a)
            if overrides and i in overrides:
                a_des = min(a_des, overrides[i])
            if braking and i in braking:
                a_des = -d_prime
            v_new, a_new = vehicle_step(v, a, a_des, dt, decay, gain, v_max)  # Eqs. (2), (3b)
            st[0] = a_new
            if v_new != st[1]:
                set_speed(vid, v_new)
                st[1] = v_new
            if v == v_max and v_new == v_max and a == 0.0 and a_new == 0.0 and a_des >= -SETTLE_DEMAND:
                active.discard(vid)  # a no-op, and stays one while its leader is settled
            else:
                active.add(vid)
        self.updates += len(todo)
        if acc:
            self._add_accelerations(acc)
        for site in self.sites:
            site.command()

    def _any_episode(self) -> bool:
        for site in self.sites:  # noqa: SIM110 - per step: a loop is cheaper than any() of a generator
            if site.episodes:
                return True
        return False

    def _merging(self) -> bool:
        """Whether a ramp vehicle was told to change into the AV lane at the last step."""
        for site in self.sites:  # noqa: SIM110 - as in _any_episode
            if site.attempt is not None and site.attempt.phase == "merging":
                return True
        return False

    def _add_accelerations(self, acc: list[float]) -> None:
        """Eqs. (6)-(7) integrands of one step, and the largest deceleration."""
        s, dt = self.stats, self.dt
        up = [a * a for a in acc if a > 0]
        down = [a * a for a in acc if a < 0]
        if up:
            s.acc_sq += _sum(up) * dt
        if down:
            s.dec_sq += _sum(down) * dt
        lowest = min(acc)
        if all(a == a for a in acc):  # numpy's min (the reference) is nan if any is nan
            s.max_decel = max(s.max_decel, -lowest)

    # --- results -------------------------------------------------------------------------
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

    def lane_metrics(self, t_max: float | None = None) -> dict[str, float]:
        """a_tot and d_tot (Eqs. 6-7, normalised by M T_max) and the AV-lane safety figures."""
        import math

        t_max = t_max if t_max is not None else self.session.time()
        s, m = self.stats, self.merges
        norm = m * t_max
        return {
            "a_tot": math.sqrt(s.acc_sq / norm) if norm > 0 else math.nan,
            "d_tot": math.sqrt(s.dec_sq / norm) if norm > 0 else math.nan,
            "t_max_s": t_max,
            "merges": m,
            "min_gap_m": s.min_gap,
            "max_decel_mps2": s.max_decel,
            "negative_gaps": s.negative_gaps,
            "speed_violations": s.speed_violations,
        }

    def write_events(self, path) -> None:
        """Write the events table to ``path`` (CSV)."""
        self.events_frame().to_csv(path, index=False)

    def site_metrics(self, t_max: float | None = None) -> dict[str, dict]:
        """Per-site merges, merge rate, failed merges, mean wait and entry speed."""
        t_max = t_max if t_max is not None else self.session.time()
        out = {}
        for logic in self.sites:
            st = logic.stats
            out[logic.site.name] = {
                "merges": st.merges,
                "merge_rate_per_s": st.merges / t_max if t_max > 0 else float("nan"),
                "failed_merges": st.failed_merges,
                "mean_wait_s": float(np.mean(st.waits)) if st.waits else float("nan"),
                "entry_speed_mps": float(np.mean(st.entry_speeds)) if st.entry_speeds else float("nan"),
            }
        return out


class _View:
    """The AV lane after a step: its line-up (vehicles in increasing s) and, read from SUMO
    on first use, each vehicle's s and speed. A vehicle that is not active cruises at
    exactly v_max, so its speed needs no read."""

    __slots__ = ("ids", "index", "active_ids", "_counts", "_offsets", "_x", "_v", "_position", "_speed", "_v_max")

    def __init__(self, ids, index, counts, offsets, getters, v_max: float, active_ids=None):
        self.ids: tuple[str, ...] = ids
        self.index: dict[str, int] = index
        self.active_ids: set[str] | None = active_ids
        """The active vehicles at the start of the step (None: treat all as active, read every speed)."""
        self._counts = counts
        self._offsets = offsets
        self._x: dict[int, float] = {}
        self._v: dict[int, float] = {}
        self._position, self._speed = getters[0], getters[1]
        self._v_max = v_max

    def x(self, i: int) -> float:
        """s of the front bumper of vehicle ``i`` [m]: lane position plus its lane's offset."""
        x = self._x.get(i)
        if x is None:
            lane, first = 0, self._counts[0]
            while i >= first:
                lane += 1
                first += self._counts[lane]
            x = self._x[i] = self._position(self.ids[i]) + self._offsets[lane]
        return x

    def v(self, i: int) -> float:
        """Speed of vehicle ``i`` [m/s]."""
        v = self._v.get(i)
        if v is None:
            vid = self.ids[i]
            if self.active_ids is not None and vid not in self.active_ids:
                return self._v_max  # settled: it cruises at exactly v_max
            v = self._v[i] = self._speed(vid)
        return v

    def read(self, indices: list[int]) -> tuple[dict[int, float], dict[int, float]]:
        """s and speed of the vehicles ``indices`` (increasing), as {index: value}."""
        cache, vcache, ids, counts, offsets = self._x, self._v, self.ids, self._counts, self._offsets
        position, speed, settled = self._position, self._speed, self.active_ids
        lane, end = 0, counts[0]
        for i in indices:
            if i not in cache:
                while i >= end:
                    lane += 1
                    end += counts[lane]
                cache[i] = position(ids[i]) + offsets[lane]
            if i not in vcache:
                if settled is not None and ids[i] not in settled:
                    vcache[i] = self._v_max  # settled: it cruises at exactly v_max
                else:
                    vcache[i] = speed(ids[i])
        return cache, vcache

    def upstream_of(self, s0: float) -> tuple[list[float], list[float]]:
        """x = s - s0 and speeds of the vehicles upstream of s0, and of the first at or past it."""
        # read lane by lane in bulk up to the first lane whose last vehicle is at or past s0
        cache, ids, first = self._x, self.ids, 0
        for count, offset in zip(self._counts, self._offsets, strict=True):
            last = first + count
            missing = [i for i in range(first, last) if i not in cache]
            if missing:
                pos = map(self._position, [ids[i] for i in missing])
                cache.update(zip(missing, [p + offset for p in pos], strict=True))
            if count and cache[last - 1] >= s0:
                break
            first = last
        xs = []
        for i in range(len(ids)):
            x = cache[i] - s0
            xs.append(x)
            if x >= 0.0:
                break
        n = len(xs)
        if self.active_ids is None:
            return xs, [self.v(i) for i in range(n)]
        vs = [self._v_max] * n  # settled vehicles cruise at v_max; read the active ones
        for vid in self.active_ids:
            i = self.index[vid]
            if i < n:
                vs[i] = self.v(i)
        return xs, vs

    def active_below(self, n: int) -> frozenset[int]:
        """Indices of the active vehicles among the first ``n``."""
        if self.active_ids is None:
            return frozenset(range(min(n, len(self.ids))))
        index = self.index
        return frozenset(i for i in map(index.__getitem__, self.active_ids) if i < n)

    def first_at_or_after(self, x: float, s0: float) -> int:
        """Index of the first vehicle with s - s0 >= x (len(ids) if none), by bisection."""
        return bisect_left(range(len(self.ids)), x, key=lambda i: self.x(i) - s0)
