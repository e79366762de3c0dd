"""One merge site's state machine: queue, release, approach, region rules, gate (Eqs. 4, 5, 8-16).

The logic works in the site's own x (x = 0 at its merge region); the AV-lane view it is
given is in the corridor's coordinate s, with x = s - s0. It reads SUMO only through a
:class:`SimReader` and never drives it: every decision returns the commands to carry out
(:mod:`sumo_hov.control.commands`), so it can be tested against a fake view and reader.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from sumo_hov.control.appendix_a import AppendixAWatch
from sumo_hov.control.commands import ChangeLane, Command, Remove, Resume, SetSpeed, TakeControl
from sumo_hov.control.geometry import MergeSite, SiteError
from sumo_hov.control.queue import RampQueue
from sumo_hov.control.records import Attempt, Phase, Role, SiteStats, StepTiming, VehicleState, event
from sumo_hov.control.release import ReleaseScan
from sumo_hov.model.acc import vehicle_step
from sumo_hov.model.approach import approach_demand, approach_step
from sumo_hov.model.params import ModelParams
from sumo_hov.model.ramp_limits import (
    SpeedLimits,
    limited_approach_step,
    limited_arrival,
    limited_step,
    ramp_limits_bind,
)
from sumo_hov.model.region import region_decision
from sumo_hov.model.release import Arrival, expected_entry_speed

_PLACED, _WAITING, _APPROACH, _REGION, _MERGING, _LATE = (  # module constants: the per-step path avoids Enum lookups
    Phase.PLACED, Phase.WAITING, Phase.APPROACH, Phase.REGION, Phase.MERGING, Phase.LATE,
)  # fmt: skip
_NO_COMMANDS: list[Command] = []  # returned by idle ticks: never appended to
_APPROACH_CACHE = 4096  # steps of the approach kept per site (one approach at 0.1 s is ~105)


LATE_MARGIN = 1.0
"""[m] An m whose front comes this close to L unmerged stops there (late merges, decision 25)."""


def _speed_limits(site: MergeSite, p: ModelParams, late: bool) -> tuple[SpeedLimits | None, Arrival | None]:
    """The limits m's speed obeys where they bind, and the arrival they give (decision 20). With
    late merges a limit of 0 just past L makes m able to stop there braking at d_max (decision 25)."""
    pieces = tuple(site.speed_limits)
    if late:
        pieces += ((site.merge_length, site.merge_length + LATE_MARGIN, 0.0),)
    if not pieces:
        return None, None
    limits = SpeedLimits(pieces, p.d_max)
    if not late and not ramp_limits_bind(site.hold_x, site.merge_length, p, limits):
        return None, None  # (the stop at L always binds: it lies past L, where ramp_limits_bind does not look)
    try:
        return limits, limited_arrival(site.hold_x, p, limits)
    except ValueError as err:  # a lane limited to 0 m/s: m never arrives
        raise SiteError(f"site {site.name!r}: {err}") from None


class SimReader(Protocol):
    """What a site reads of the simulation besides the AV-lane view."""

    def vehicle_state(self, vid: str) -> tuple[str, float, float]:
        """(lane, lane position, speed) of a vehicle."""

    def stopped_at(self, vid: str, lane: str) -> bool:
        """Whether a vehicle stands at its stop on ``lane``."""


class SiteLogic:
    """The ramp queue, release, merge gate and Appendix A of one merge site."""

    def __init__(
        self,
        site: MergeSite,
        p: ModelParams,
        timing: StepTiming,
        reader: SimReader,
        ramp_states: dict[str, VehicleState],
        events: list[dict],
        refill: str = "gate",
        arrivals: np.ndarray | None = None,
        late: bool = False,
    ):
        self.site, self.p, self.timing, self.refill = site, p, timing, refill
        self.late = late
        """An m that reaches L unmerged stops there and merges late (decision 25), else it is removed."""
        self.first_ramp_lane = min(site.ramp_lanes, key=site.ramp_lanes.__getitem__)
        """The ramp's most upstream lane (a queue reaching back there spills over)."""
        self.index = -1
        """This site's position in the controller's list (what AV-lane vehicles it disturbs carry)."""
        self._reader = reader
        self._ramp = ramp_states  # shared with the controller: the ramp vehicles' states
        self._events = events
        self.stats = SiteStats()
        self.queue = RampQueue(site, arrivals, reader.stopped_at)
        self._managed = self.queue.managed
        self.limits, arrival = _speed_limits(site, p, late)
        """The ramp's speed limits where they bind (decision 20), else None: the paper's ramp."""
        self.arrival = arrival if arrival is not None else Arrival.paper(site.hold_x, p)
        """What the release rule predicts for m (T_m, v_m0 of Eqs. 10-11)."""
        self.release = ReleaseScan(
            site.s0,
            site.hold_x,
            p,
            p.v_max * timing.dt * timing.every,
            edge=site.upstream_end if p.open_lane_release else None,
            arrival=arrival,
        )
        self.appendix_a = AppendixAWatch(site.s0, p, self._emit)
        self.attempt: Attempt | None = None
        self.next_attempt: Attempt | None = None
        """The next head, placed at x_g while ``attempt`` merges (refill at the gate)."""
        self._v_m0 = expected_entry_speed(site.hold_x, p)
        self._approach_steps: dict[tuple[float, float], tuple[float, float]] = {}
        self.m: tuple[float, float] | None = None
        """(x_m, v_m) of the ramp vehicle this step, while it is on the ramp."""
        self.m_lane = ""
        """The lane the ramp vehicle is on this step."""
        self.trace = None
        """A :class:`sumo_hov.control.trace.Trace` taking the queue's samples, or None."""

    # --- reading -------------------------------------------------------------------------
    def read_m(self) -> None:
        """Read the ramp vehicle's x and speed (None once it has left the ramp's lanes)."""
        self.m = None
        att = self.attempt
        if att is not None and att.vid in self._ramp:
            lane, pos, speed = self._reader.vehicle_state(att.vid)
            offset = self.site.ramp_lanes.get(lane)
            if offset is not None:
                self.m, self.m_lane = (pos + offset, speed), lane

    def head_departed(self, vid: str, t: float) -> list[Command] | None:
        """A placed head entered the simulation: at rest at x_g from this step on (None if
        ``vid`` is not this site's)."""
        for att in (self.attempt, self.next_attempt):
            if att is not None and vid == att.vid:
                att.head_at, att.phase = t, _WAITING
                self._ramp[vid] = VehicleState(0.0, 0.0, np.nan)
                return [SetSpeed(vid, 0.0)]
        return None

    # --- decisions -----------------------------------------------------------------------
    def decide(self, t: float, view, overrides: dict[str, float]) -> list[Command]:
        """One decision tick; imposed demands on b go into ``overrides`` (vehicle -> demand)."""
        if self.attempt is None and self.next_attempt is None and not self.appendix_a.episodes:
            queue = self.queue
            if queue.length(t) <= 0:  # nothing to place, watch or move: the queue's sample is 0
                if queue.sampled:
                    self.stats.queue_samples += 1
                    if self.trace is not None:
                        self.trace.queue(self.site.name, t, 0)
                self.m = None
                return _NO_COMMANDS
        out: list[Command] = []
        self.appendix_a.update(t, view)
        att = self.attempt
        if att is not None and att.phase is _MERGING and att.vid in view.index:
            self._merge_completed(view)
            att = None
        if att is None:
            att = self._place_next(t, out)
            self.read_m()  # the new head, if it is there already, is held from this step on
        heads = (att is not None and (att.phase is _PLACED or att.phase is _WAITING)) + (self.next_attempt is not None)
        self.queue.sample(t, heads, self.stats)
        if self.trace is not None and self.queue.sampled:
            self.trace.queue(self.site.name, t, self.queue.length(t) + heads)
        if att is None or self.m is None:
            return out
        x_m, v_m = self.m
        if att.phase is _MERGING:
            raise RuntimeError(f"SUMO did not carry out the lane change of {att.vid} into the AV lane")
        if att.phase is _WAITING:
            self._try_release(t, view, att, x_m, v_m, out)
        if att.phase is _APPROACH and x_m >= 0.0:
            att.phase = _REGION
            self.stats.entry_speeds.append(v_m)
        if att.phase is _REGION or att.phase is _LATE:
            self._region_tick(t, view, att, x_m, v_m, overrides, out)
        return out

    def _try_release(self, t: float, view, att: Attempt, x_m: float, v_m: float, out: list[Command]) -> None:
        """Eqs. (8)-(11): release m if some pair of the AV lane lets it go now."""
        pair = self.release.find(view, att.vid)
        if pair is None:
            return
        b_id, a_id = pair
        att.phase, att.release_at, att.a, att.b, att.released = _APPROACH, t, a_id, b_id, (a_id, b_id)
        self.stats.releases += 1
        self.stats.waits.append(t - att.head_at)
        self.stats.queue_times.append(t - att.queued_at)
        if not self.queue.managed:
            out += [Resume(att.vid), TakeControl(att.vid)]
            self.queue.left_stop(att.vid)
        self._emit(t, "release", att.vid, x_m, v_m, a=a_id, b=b_id)

    def _region_tick(self, t, view, att: Attempt, x_m: float, v_m: float, overrides, out: list[Command]) -> None:
        """The region rules (Eqs. 4, 5, 13-16) for m and its neighbours a and b; the gate. An m about
        to pass L unmerged is removed, or with late merges stops at L and merges from there."""
        p, site = self.p, self.site
        ahead = v_m * self.timing.dt * self.timing.every
        if att.phase is _LATE or (self.late and x_m + max(ahead, LATE_MARGIN) >= site.merge_length):
            self._late_tick(t, view, att, x_m, v_m, out)
            return
        if x_m + ahead >= site.merge_length:  # passes L before the next tick
            self._fail(t, att, x_m, v_m, out)
            return
        j, a_id, b_id, x_a, v_a, x_b, v_b = self._neighbours(view, x_m, att)
        att.a, att.b = a_id, b_id
        d = region_decision(x_a, v_a, x_b, v_b, x_m, v_m, self._ramp[att.vid].a, site.merge_length, p)
        att.m_demand, att.rule = d.m_demand, d.rule
        if d.b_demand is not None and b_id is not None:
            overrides[b_id] = min(d.b_demand, overrides.get(b_id, d.b_demand))
        if d.merge and self.m_lane in site.accel_lanes:  # not while on a junction's internal lane
            self._merge(t, view, att, x_m, v_m, j, d, out)

    def _neighbours(self, view, x_m: float, att: Attempt | None = None):
        """(j, a, b, x_a, v_a, x_b, v_b): a is the first AV at or ahead of m (index j in the view), b
        the one behind; a missing a is far ahead at v_max, a missing b the open lane's (decision 16).
        With ``region_pair = "released"`` (decision 14's ablation), a and b are the pair that
        released m while both are on the AV lane."""
        p, s0 = self.p, self.site.s0
        j = view.first_at_or_after(x_m, s0)
        a_id = view.ids[j] if j < len(view.ids) else None
        b_id = view.ids[j - 1] if j > 0 else None
        if p.region_pair == "released" and att is not None and att.released is not None:
            index = view.index
            if all(vid is not None and vid in index for vid in att.released):
                a_id, b_id = att.released
                i_a, i_b = index[a_id], index[b_id]
                return j, a_id, b_id, view.x(i_a) - s0, view.v(i_a), view.x(i_b) - s0, view.v(i_b)
        x_a, v_a = (view.x(j) - s0, view.v(j)) if a_id else (np.inf, p.v_max)
        x_b, v_b = (view.x(j - 1) - s0, view.v(j - 1)) if b_id else (self.site.upstream_end, p.v_max)
        return j, a_id, b_id, x_a, v_a, x_b, v_b

    def _merge(self, t: float, view, att: Attempt, x_m: float, v_m: float, j: int, d, out: list[Command]) -> None:
        """The gate is open: m changes onto the AV lane at the next step."""
        site, a_id, b_id = self.site, (view.ids[j] if j < len(view.ids) else None), (view.ids[j - 1] if j > 0 else None)
        out.append(ChangeLane(att.vid, site.accel_lanes[self.m_lane], self.timing.dt))
        late = att.phase is _LATE
        att.phase = _MERGING
        self._ramp[att.vid].cause = self.index
        if self.refill == "gate" and self.queue.managed:
            # the next head is inserted by the step that carries out this lane change,
            # so it stands at x_g at the step m is seen on the AV lane (decision 10)
            self.next_attempt, added = self.queue.next_head(t)
            out += added
        truth = getattr(view, "truth", None)  # with imperfect communication: the spacing as it is
        s0 = site.s0
        view = truth if truth is not None else view
        x_a = view.x(j) - s0 if a_id else np.inf
        x_b = view.x(j - 1) - s0 if b_id else site.upstream_end
        if late:
            self.stats.late_waits.append(t - att.late_at)
        self._emit(t, "merge", att.vid, x_m, v_m, a=a_id, b=b_id, rule="late" if late else d.rule, s_a=d.s_a,
                   s_b=d.s_b, spacing=float(x_a - x_b))  # fmt: skip

    def _late_tick(self, t: float, view, att: Attempt, x_m: float, v_m: float, out: list[Command]) -> None:
        """Decision 25: m stops at L (at most d_max: the speed limit of 0 past L) and merges from
        there once the gate opens and the AVs behind can absorb its speed; it commands no b."""
        if att.phase is not _LATE:
            att.phase, att.late_at = _LATE, t
            self.stats.late_merges += 1
            self._emit(t, "late", att.vid, x_m, v_m)
        j, att.a, att.b, x_a, v_a, x_b, v_b = self._neighbours(view, x_m)
        d = region_decision(x_a, v_a, x_b, v_b, x_m, v_m, self._ramp[att.vid].a, self.site.merge_length, self.p)
        att.m_demand, att.rule = (d.m_demand, d.rule) if d.merge else (-self.p.d_max, "late")
        if d.merge and self.m_lane in self.site.accel_lanes:
            self._merge(t, view, att, x_m, v_m, j, d, out)

    def _fail(self, t: float, att: Attempt, x_m: float, v_m: float, out: list[Command]) -> None:
        """m would pass x = L unmerged: removed, counted, and the next head placed."""
        out.append(Remove(att.vid))
        self.stats.failed_merges += 1
        self._emit(t, "failed", att.vid, x_m, v_m)
        self._ramp.pop(att.vid, None)
        self.attempt = None
        self.m = None
        self._place_next(t, out)

    def _merge_completed(self, view) -> None:
        m = self.attempt.vid
        self.stats.merges += 1
        self._ramp.pop(m, None)
        i = view.index[m]
        if i > 0:
            self.appendix_a.arm(m, view.ids[i - 1], view.v(i - 1) - view.v(i))
        self.attempt, self.next_attempt = self.next_attempt, None

    def _place_next(self, t: float, out: list[Command]) -> Attempt | None:
        if self.attempt is None:
            self.attempt, added = self.queue.next_head(t)
            out += added
            if self.attempt is not None and self.attempt.phase is _WAITING:  # found at its stop (demand)
                self._ramp[self.attempt.vid] = VehicleState(0.0, 0.0, 0.0)
        return self.attempt

    # --- the queue of the user's demand --------------------------------------------------
    def register_ramp_vehicle(self, vid: str, t: float) -> list[Command]:
        """Demand mode: a ramp vehicle of the user's demand departed; it will stop at x_g."""
        return self.queue.register(vid, t)

    def forget(self, vid: str) -> None:
        self.queue.forget(vid)

    def braking(self):
        """Vehicles b under Appendix A braking now."""
        return self.appendix_a.braking()

    @property
    def episodes(self):
        return self.appendix_a.episodes

    def roles(self) -> dict[str, Role]:
        """This site's ramp vehicles not yet released, its m and m's a and b (read-only)."""
        out = dict.fromkeys(self.queue.waiting_ids(), Role.QUEUED)  # a user's demand: on the way to x_g or there
        for att in (self.next_attempt, self.attempt):
            if att is None:
                continue
            if att.phase is _PLACED or att.phase is _WAITING:
                out[att.vid] = Role.QUEUED
                continue
            out.update({vid: role for vid, role in ((att.a, Role.A), (att.b, Role.B)) if vid is not None})
            out[att.vid] = Role.M
        return out

    # --- commands ------------------------------------------------------------------------
    def command(self) -> SetSpeed | None:
        """Speed command of the ramp vehicle this step (hold, Eq. 12, or the region rules)."""
        if self.m is None:
            return None
        att, p, timing = self.attempt, self.p, self.timing
        v_m = self.m[1]
        state = self._ramp[att.vid]
        if att.phase is _WAITING:
            if not self._managed:
                return None  # SUMO holds it at its stop
            target = 0.0  # hold at x_g
        elif self.limits is not None:  # a ramp whose speed limits bind (decision 20)
            x_m = self.m[0]
            if att.phase is _APPROACH:
                target, state.a = limited_approach_step(v_m, state.a, x_m, timing.dt, self._v_m0, p, self.limits)
            else:
                v_free, a_free = vehicle_step(v_m, state.a, att.m_demand, timing.dt, timing.decay, timing.gain, p.v_max)
                target, state.a = limited_step(v_m, state.a, x_m, timing.dt, v_free, a_free, self.limits, p)
        elif att.phase is _APPROACH:  # Eq. (12) with the lag, integrated exactly
            key = (v_m, state.a)  # every approach from rest runs through the same states: a pure function, cached
            step = self._approach_steps.get(key)
            if step is None:
                step = approach_step(v_m, state.a, timing.dt, self._v_m0, p)
                if len(self._approach_steps) < _APPROACH_CACHE:
                    self._approach_steps[key] = step
            target, state.a = step
        else:  # the region rules' demand, held over the decision interval
            target, state.a = vehicle_step(v_m, state.a, att.m_demand, timing.dt, timing.decay, timing.gain, p.v_max)
        if state.v_set != target:
            state.v_set = target
            return SetSpeed(att.vid, target)
        return None

    def trace_m(self, trace) -> None:
        """Record m's state, demand and rule of this step into ``trace`` (before :meth:`command`)."""
        att, p = self.attempt, self.p
        x_m, v_m = self.m
        a, phase = self._ramp[att.vid].a, att.phase
        if phase is _WAITING:
            a_des, rule = np.nan, "hold" if self._managed else "sumo"
        elif phase is _APPROACH:
            a_des, rule = (approach_demand(v_m, self._v_m0, p) if self.limits is None else np.nan), "approach"
        else:
            a_des, rule = att.m_demand, "merge" if phase is _MERGING else att.rule
        trace.ramp(self.site.name, att.vid, x_m, v_m, a, a_des, rule)

    def _emit(self, t: float, kind: str, vid: str, x: float | None = None, v: float | None = None, **extra) -> None:
        self._events.append(event(t, self.site.name, kind, vid, x, v, **extra))
