"""The merging controller: steps through the paper's rules on top of a SUMO session.

After every SUMO step, :meth:`HovController.step` runs a short pipeline of phases:

1. ``_register``: take control of departed AVs (SUMO's speed checks and lane changes
   off), hand ramp vehicles of a user's demand to their site, forget arrived ones;
2. ``_read``: the AV lane lane by lane (settled vehicles left out), mapped to the
   corridor's s, and each site's ramp vehicle m, mapped to the site's x;
3. ``_measure``: accumulate the acceleration integrals of Eqs. (6)-(7) and safety checks
   from the speeds SUMO reports;
4. ``SiteLogic.decide`` for every site (every decision interval): queue, release
   (Eqs. 8-11), approach and entry speed, the region rules and the merge gate (Eqs. 4, 5,
   13-16), Appendix A episodes;
5. ``_command``: desired accelerations for every AV (Eq. 1 / 5 with the sites' overrides),
   the lag of Eq. (2), the limits of Eq. (3), a speed command where the speed changes,
   then each site's ramp vehicle.

The controller owns each AV's acceleration state; SUMO's car-following never moves an AV.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sumo_hov.acc import follow_demand, lag_decay, lag_step, speed_step, vehicle_step
from sumo_hov.config import ModelParams
from sumo_hov.merge import (
    appendix_a_release,
    appendix_a_trigger,
    approach_demand,
    expected_entry_speed,
    region_decision,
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


_TOL = 1e-9
SETTLE_DEMAND = 1e-8
"""[m/s^2] Largest negative demand of a vehicle that may settle: far above the noise of
SUMO's positions (~1e-13 m x alpha/h), far below the 5e-8 at which a demand could move
a speed by SPEED_SNAP in one step."""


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
        self.m: tuple[float, float] | None = None
        """(x_m, v_m) of the ramp vehicle this step, while it is on the ramp."""
        self.m_lane = ""
        """The lane the ramp vehicle is on this step."""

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
            self._merge_completed(view)
            att = None
        if att is None:
            self._place_next(t)
            att = self.attempt
        self._sample_queue(t)
        if att is None or self.m is None:
            return
        x_m, v_m = self.m
        if att.phase == "merging":
            raise RuntimeError(f"SUMO did not carry out the lane change of {att.vid} into the AV lane")
        s0 = self.site.s0
        x = view.x - s0 if s0 else view.x
        if att.phase == "waiting":
            pair = release_pair(x, view.v, self.site.hold_x, self.p)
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
            self._region_tick(t, view, x, att, x_m, v_m, overrides)

    def _region_tick(self, t, view: _View, x, att: Attempt, x_m: float, v_m: float, overrides) -> None:
        p, site = self.p, self.site
        if x_m + v_m * self.ctrl.dt >= site.merge_length:
            self.ctrl.session.remove_vehicle(att.vid)
            self.stats.failed_merges += 1
            self._event(t, "failed", att.vid, x_m, v_m)
            self.ctrl._ramp_state.pop(att.vid, None)
            self.attempt = None
            self.m = None
            self._place_next(t)
            return
        j = int(np.searchsorted(x, x_m))
        a_id = view.ids[j] if j < len(view.ids) else None
        b_id = view.ids[j - 1] if j > 0 else None
        x_a, v_a = (x[j], view.v[j]) if a_id else (np.inf, p.v_max)
        x_b, v_b = (x[j - 1], view.v[j - 1]) if b_id else (-np.inf, p.v_max)
        a_m = self.ctrl._ramp_state[att.vid][0]
        d = region_decision(x_a, v_a, x_b, v_b, x_m, v_m, a_m, site.merge_length, p)
        att.m_demand = d.m_demand
        if d.b_demand is not None and b_id is not None:
            overrides[b_id] = min(d.b_demand, overrides.get(b_id, d.b_demand))
        if d.merge and self.m_lane in site.accel_lanes:  # not while on a junction's internal lane
            self.ctrl.session.change_lane(att.vid, site.accel_lanes[self.m_lane], self.ctrl.dt)
            att.phase = "merging"
            spacing = float(x_a - x_b)
            self._event(
                t, "merge", att.vid, x_m, v_m, a=a_id, b=b_id, rule=d.rule, s_a=d.s_a, s_b=d.s_b, spacing=spacing
            )

    def _merge_completed(self, view: _View) -> None:
        m = self.attempt.vid
        self.stats.merges += 1
        self.ctrl._ramp_state.pop(m, None)
        i = view.index[m]
        if i > 0:
            self.episodes.append(Episode(m=m, b=view.ids[i - 1]))
        self.attempt = None

    def _update_episodes(self, t: float, view: _View) -> None:
        kept = []
        for ep in self.episodes:
            i, j = view.index.get(ep.m), view.index.get(ep.b)
            if i is None or j is None or j != i - 1 or ep.b in self.ctrl._settled:
                if ep.braking:
                    self._event(t, "appendix_a_end", ep.b, m=ep.m, reason="pair broken")
                continue
            x_m, v_m, x_b, v_b = view.x[i], view.v[i], view.x[j], view.v[j]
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
        if self.attempt is not None or self._queue_length(t) <= 0:
            return
        site = self.site
        if site.queue == "demand":
            head, departed = self._queue[0]
            if not self.ctrl.session.stopped_at(head, site.hold_lane):
                return
            self._queue.pop(0)
            self.attempt = Attempt(vid=head, queued_at=departed, head_at=t, phase="waiting")
            self.ctrl._ramp_state[head] = [0.0, 0.0, 0.0]
            return
        vid = f"{site.name}.{self._placed}"
        queued = t if self._arrivals is None else float(self._arrivals[self._placed])
        self.ctrl.session.add_vehicle(vid, site.ramp_route, site.ramp_type, 0, site.hold_pos, 0.0)
        self.attempt = Attempt(vid=vid, queued_at=queued)
        self._placed += 1

    def _sample_queue(self, t: float) -> None:
        if self._arrivals is None and self.site.queue != "demand":
            return
        att = self.attempt
        waiting = self._queue_length(t) + (att is not None and att.phase in ("placed", "waiting"))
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
            m_des = float(approach_demand(v_m, self._v_m0, p)) if att.phase == "approach" else att.m_demand
            target, state[0] = vehicle_step(v_m, state[0], m_des, ctrl.dt, ctrl._decay, p.v_max)
        if state[1] != target:
            ctrl.session.set_speed(att.vid, target)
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
        plugin: bool = False,
    ):
        if not sites:
            raise ValueError("at least one merge site is needed")
        self.session = session
        self.p = params
        self.dt = step_length
        self._every = max(1, round(decision_interval / step_length))
        self._av_types = frozenset(av_types)
        self._d_prime = params.brake_factor * params.d_max
        self._decay = lag_decay(step_length, params.tau)
        av_lanes = sites[0].av_lanes
        if any(dict(site.av_lanes) != dict(av_lanes) for site in sites):
            raise ValueError("all merge sites must share one AV lane (the same lanes and offsets)")
        self._av_lanes = tuple(av_lanes)
        self._av_offsets = np.array([av_lanes[lane] for lane in self._av_lanes])
        self._settle_from = max(site.s0 + site.merge_length for site in sites)
        # AV-lane state, aligned with self._ids (vehicles in increasing s): acceleration
        # state, last commanded speed, and speed SUMO reported at the previous step
        self._ids: tuple[str, ...] = ()
        self._index: dict[str, int] = {}
        self._a = np.empty(0)
        self._v_set = np.empty(0)
        self._v_prev = np.empty(0)
        self._ramp_state: dict[str, list[float]] = {}  # ramp vehicle -> [a, v_set, v_prev]
        # vehicles at the front of the lane, past every merge region, that cruise at v_max at
        # equilibrium or more behind a leader that does too: their update is exactly a
        # no-op from then on (docs/PERFORMANCE.md), so they need not be read or computed
        self._settled: set[str] = set()
        self._skip_settled = skip_settled
        self._steps = 0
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
        t = self.session.time()
        self._register(t)
        view = self._read()
        self._measure(view)
        if self._steps % self._every == 0:
            self._overrides = {}
            for site in self.sites:
                site.decide(t, view, self._overrides)
        self._command(view)
        self._steps += 1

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
        for vid in self.session.departed():
            vtype = self.session.vehicle_type(vid)
            self.departed_by_type[vtype] = self.departed_by_type.get(vtype, 0) + 1
            if vtype in self._ramp_types and self._register_ramp(vid, vtype, t):
                continue  # SUMO drives it to x_g; control starts at release
            if vtype not in self._av_types:
                self._foreign.add(vid)
            else:
                self.session.take_control(vid)
                for logic in self.sites:
                    att = logic.attempt
                    if att is not None and vid == att.vid:
                        att.head_at = t
                        att.phase = "waiting"
                        self._ramp_state[vid] = [0.0, np.nan, np.nan]
        for vid in self.session.arrived():
            self._settled.discard(vid)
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
        st = self.session.read_lanes(self._av_lanes, self._settled if self._skip_settled else ())
        x = st.pos + np.repeat(self._av_offsets, st.counts)
        ids, v = st.ids, st.speed
        if x.size > 1 and not np.all(x[1:] > x[:-1]):
            order = np.argsort(x, kind="stable")
            ids, x, v = [ids[i] for i in order], x[order], v[order]
        ids = tuple(ids)
        if ids != self._ids:
            if self._foreign and not self._foreign.isdisjoint(ids):
                intruder = sorted(self._foreign.intersection(ids))[0]
                raise RuntimeError(f"vehicle {intruder!r}, not an AV, is on the AV lane: restrict its permissions")
            self._realign(ids, v)
        view = _View(self._ids, x, v, self._index)
        settled = self._settled
        while view.n_settled < len(ids) and ids[-1 - view.n_settled] in settled:
            view.n_settled += 1
        for site in self.sites:
            site.read_m()
        return view

    def _realign(self, ids: tuple[str, ...], v: np.ndarray) -> None:
        """Carry each vehicle's state over to a new AV-lane line-up (departures, merges, arrivals).

        A vehicle new to the lane starts with no acceleration, no speed commanded yet, and
        its current speed as previous speed (so it adds nothing to Eqs. 6-7 in its first step).
        """
        old = {vid: (a, vs, vp) for vid, a, vs, vp in zip(self._ids, self._a, self._v_set, self._v_prev, strict=True)}
        rows = [
            old.get(vid) or self._ramp_state.get(vid) or (0.0, np.nan, speed)
            for vid, speed in zip(ids, v.tolist(), strict=True)
        ]
        state = np.array(rows, dtype=float).reshape(len(ids), 3)
        self._a, self._v_set, self._v_prev = state[:, 0].copy(), state[:, 1].copy(), state[:, 2].copy()
        self._ids = ids
        self._index = {vid: i for i, vid in enumerate(ids)}

    def _measure(self, view: _View) -> None:
        s, p, v = self.stats, self.p, view.v
        dv = v - self._v_prev
        acc = dv[dv != 0.0] / self.dt  # most vehicles cruise: only the others contribute
        if acc.size:
            s.acc_sq += float(np.sum(acc[acc > 0] ** 2)) * self.dt
            s.dec_sq += float(np.sum(acc[acc < 0] ** 2)) * self.dt
            s.max_decel = max(s.max_decel, float(-acc.min()))
        active = view.x.size - view.n_settled
        if active > 0 and view.x.size > 1:
            gaps = np.diff(view.x[: active + 1]) - p.vehicle_length
            smallest = float(gaps.min())
            s.min_gap = min(s.min_gap, smallest)
            if smallest < 0:
                s.negative_gaps += int(np.count_nonzero(gaps < 0))
        if v.size and (v.min() < -_TOL or v.max() > p.v_max + _TOL):
            s.speed_violations += int(np.count_nonzero((v < -_TOL) | (v > p.v_max + _TOL)))
        self._v_prev = v
        for site in self.sites:
            if site.m is not None:
                self._ramp_state[site.attempt.vid][2] = site.m[1]

    # --- commands ------------------------------------------------------------------------
    def _command(self, view: _View) -> None:
        p, n = self.p, len(view.ids)
        x_lead = np.append(view.x[1:], np.inf) if n else view.x
        v_lead = np.append(view.v[1:], p.v_max) if n else view.v
        a_des = follow_demand(x_lead, v_lead, view.x, view.v, self._a, p)
        for vid, demand in self._overrides.items():
            i = view.index.get(vid)
            if i is not None:
                a_des[i] = min(a_des[i], demand)
        for site in self.sites:
            for b in site.braking():
                a_des[view.index[b]] = -self._d_prime
        a_before = self._a
        a_new = lag_step(a_before, a_des, self.dt, p.tau)
        v_new, self._a = speed_step(view.v, a_new, self.dt, p.v_max)
        self._settle(view, a_before, a_des, v_new)
        changed = np.flatnonzero(v_new != self._v_set)
        for i, speed in zip(changed.tolist(), v_new[changed].tolist(), strict=True):
            self.session.set_speed(view.ids[i], speed)
        self._v_set[changed] = v_new[changed]
        for site in self.sites:
            site.command()

    def _settle(self, view: _View, a_before: np.ndarray, a_des: np.ndarray, v_new: np.ndarray) -> None:
        """Extend the settled run at the front of the lane by the vehicles just behind it that
        cruise at v_max with no acceleration and a demand of at least -SETTLE_DEMAND."""
        v_max, a_real = self.p.v_max, self._a
        i = len(view.ids) - view.n_settled - 1
        while (
            i >= 0
            and view.x[i] > self._settle_from
            and view.v[i] == v_max
            and v_new[i] == v_max
            and a_before[i] == 0.0
            and a_real[i] == 0.0
            and a_des[i] >= -SETTLE_DEMAND
        ):
            self._settled.add(view.ids[i])
            i -= 1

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
    """AV-lane vehicles sorted by x, and the ramp vehicle m (x_m, v_m) if it is on the ramp."""

    __slots__ = ("ids", "x", "v", "index", "m", "n_settled")

    def __init__(self, ids: tuple[str, ...], x: np.ndarray, v: np.ndarray, index: dict[str, int]):
        self.ids = ids
        self.x = x
        self.v = v
        self.index = index
        self.m: tuple[float, float] | None = None
        self.n_settled = 0
        """How many vehicles at the end of ``ids`` are settled."""
