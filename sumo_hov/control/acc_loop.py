"""The ACC law on the AV lane: measure, then command, every AV whose update is not a no-op.

For each such AV: the integrands of Eqs. (6)-(7) and the safety checks from the speeds
SUMO reports, then Eq. (1) held over the step at its midpoint (``acc.held_demand``),
Eq. (3a), the sites' overrides (Eqs. 13, 16) and Appendix A braking, the exact step of
Eqs. (2)-(3b) (``acc.vehicle_step``), and a speed command where the speed changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from sumo_hov.control.lineup import LineUp
from sumo_hov.control.records import LaneStats, StepTiming
from sumo_hov.model.acc import held_demand_of, vehicle_step
from sumo_hov.model.kinematics import emergency_need
from sumo_hov.model.params import ModelParams

_TOL = 1e-9
CREEP = 0.05
"""[m/s] A closing speed below this is rounding or creeping in a queue, never an emergency."""
EMERGENCY_DECEL = 9.0
"""[m/s^2] The emergency layer's cap where the vehicle's own is not known (SUMO's default emergencyDecel)."""
LEAVE_DRIFT = 3.0
"""[m/s] Largest speed of a leaving AV relative to the gap it lines up with."""
LEAVE_HEADWAY = 1.5
"""[s] Time gap a leaving AV wants on each side in the lane it changes to (SUMO checks its own safe gaps besides)."""


def gap_speed(pos: float, v: float, others: list[tuple[float, float]], length: float, v_max: float) -> float:
    """The speed that lines a vehicle up with the nearest gap long enough to change into, in
    the lane beside: its front at ``pos``; ``others`` the (front position, speed) of the
    vehicles there. A gap fits where the vehicle's front can be LEAVE_HEADWAY x v behind the
    gap's leader's back and its back as far ahead of the follower's front. The result is the
    gap's speed (the slower of its two vehicles) plus a proportional pull towards the nearest
    place in it, at most LEAVE_DRIFT either way; v_max where the lane beside is empty."""
    if not others:
        return v_max
    cars = sorted(others)
    ends = [(-math.inf, v_max), *cars, (math.inf, v_max)]
    best = None
    for (x_f, v_f), (x_l, v_l) in zip(ends, ends[1:], strict=False):
        lo = x_f + LEAVE_HEADWAY * v + length
        hi = x_l - length - LEAVE_HEADWAY * v
        if lo > hi:
            continue
        offset = min(max(pos, lo), hi) - pos
        speed = min(v_f if math.isfinite(x_f) else v_max, v_l if math.isfinite(x_l) else v_max)
        if best is None or abs(offset) < abs(best[0]):
            best = (offset, speed)
    if best is None:
        return min(speed for _, speed in cars)  # no gap: fall in with the traffic beside
    offset, speed = best
    return speed + max(-LEAVE_DRIFT, min(LEAVE_DRIFT, 0.2 * offset))


SETTLE_DEMAND = 1e-8
"""[m/s^2] Largest negative demand of a vehicle that may settle: far above the noise of
SUMO's positions (~1e-13 m x alpha/h), far below the ~1e-7 at which a demand could move
a speed by SPEED_SNAP in one 0.1 s step (the speed change of a first step from a = 0 is
a^d (dt - tau (1 - e^(-dt/tau)))). Whether a vehicle settles is decided on the outcome of
its update, so this is a threshold for speed, not for correctness."""


_BEHIND, _AHEAD = (-1).__add__, (1).__add__  # i -> i - 1, i + 1 in C (map() over them runs no bytecode)


def _sum(values: list[float]) -> float:
    """The sum numpy's reduction gives (the reference's order): below 8 values numpy adds them
    one after the other, as ``sum`` does (the values are squares, so no -0.0 arises); from 8 on
    it sums pairwise, so numpy is called (tested bit-identical on random values)."""
    if len(values) < 8:
        return sum(values)
    return float(np.sum(values))


class AccLoop:
    """One step of the ACC law over a :class:`LineUp`, measuring into a :class:`LaneStats`."""

    def __init__(
        self, p: ModelParams, timing: StepTiming, set_speed: Callable[[str, float], None], skip: bool,
        acceleration: Callable[[str], float] | None = None, emergency_decel: Callable[[str], float] | None = None,
    ):  # fmt: skip
        self.p, self.timing, self._set_speed, self.skip = p, timing, set_speed, skip
        self._emergency_decel = emergency_decel or (lambda vid: EMERGENCY_DECEL)
        """vehicle -> the hardest it may brake [m/s^2] (its vType's emergencyDecel): the emergency layer's cap."""
        self.leaving: dict[str, float] = {}
        """AVs that must leave the AV lane (their route leaves it) -> the lowest speed they may
        slow to: the controller asks SUMO to change their lane (SUMO does it where the gaps are
        safe) and keeps their speed (:meth:`_leave_demand`); docs/PLUGIN.md, *AVs that join
        and leave*."""
        self.side_lane: Callable[[str], tuple[float, list[tuple[float, float]]]] | None = None
        """vehicle -> (its lane position, [(lane position, speed)] on the lane it must change to)."""
        self._acceleration = acceleration
        self.site_sq: dict[int, list[float]] = {}
        """Site index -> [integral of theta(a) a^2, of theta(-a) a^2] of the accelerations that
        site's merges caused (-1: caused by none)."""
        self.stats = LaneStats()
        self.trace = None
        """A :class:`sumo_hov.control.trace.Trace` recording each update in its windows, or None."""
        self.updates = 0
        """AV updates computed so far (vehicle-steps; the rest were exact no-ops, skipped)."""
        self._d_prime = p.brake_factor * p.d_max
        self._demand = held_demand_of(timing.demand_dt, timing.mid_lag, p)
        self._constants = (
            -p.d_max, p.a_max, p.v_max, p.vehicle_length, self._d_prime, -_TOL, p.v_max + _TOL,
            timing.dt, timing.decay, timing.gain, self._demand, -SETTLE_DEMAND, CREEP,
        )  # fmt: skip
        """What :meth:`run` reads of the parameters and the timing, as one tuple (one unpacking a step)."""

    def todo(self, view, lineup: LineUp, overrides: dict[int, float], braking: set[int]):
        """Line-up indices to update this step, in line-up order (the sums of Eqs. 6-7 add in
        a fixed order): the active AVs, their followers and the overridden ones; all if not
        skipping."""
        if not self.skip:
            return range(len(view.ids))
        todo = set(map(view.index.__getitem__, view.active_ids))
        todo.update(set(map(_BEHIND, todo)))  # C-level maps: no bytecode per vehicle
        todo.discard(-1)
        if overrides:
            todo.update(overrides)
        if braking:
            todo.update(braking)
        return sorted(todo)

    def run(self, view, lineup: LineUp, overrides: dict[int, float], braking: set[int], seen=None) -> None:
        """Update every AV of :meth:`todo`; ``overrides`` and ``braking`` by line-up index.
        ``seen``: the leaders' states as received (imperfect communication) or as each AV's sensor
        reads them (``sensing.SensedLeaders``), each AV's own state exact; None: all exact."""
        ids, state, active, n, min_gap = view.ids, lineup.state, lineup.active, len(view.ids), self.stats.min_gap
        todo, xs, vs = self._read(view, lineup, overrides, braking, n)
        d_min, a_max, v_max, length, d_prime, v_lo, v_hi, dt, decay, gain, eq1, settle, creep = self._constants
        stats, set_speed, leaving, trace, acc, causes = self.stats, self._set_speed, self.leaving, self.trace, [], []
        for i in todo:  # inline, one loop: a call per vehicle and step would cost more than the rest of its update
            st = state[vid := ids[i]]
            x, v, a = xs[i], vs[i], st.a
            if (v_seen := st.v_seen) is not None and v != v_seen:  # measure (Eqs. 6-7 and the safety checks)
                acc.append((v - v_seen) / dt)
                causes.append(st.cause)
            st.v_seen = v
            if v < v_lo or v > v_hi:
                stats.speed_violations += 1
            if has_lead := i + 1 < n:  # command: Eq. (1) at the middle of the step, held over it (acc.held_demand)
                x_lead, v_lead, lead = xs[i + 1], vs[i + 1], state[ids[i + 1]]
                a_lead = lead.a
                a_des = eq1(x_lead, v_lead, a_lead, x, v, a) if seen is None else eq1(*seen.state(i + 1), x, v, a)
                st.cause = lead.cause if st.cause < 0 else st.cause  # a disturbance travels upstream with its site
                gap = (x_lead - x) - length
                min_gap = gap if gap < min_gap else min_gap
                if gap < 0:
                    stats.negative_gaps += 1
                a_des = a_eq1 = min(max(a_des, d_min), a_max)  # Eq. (3a)
            else:
                a_des = a_eq1 = a_max  # free road: Eq. (1) is +inf, Eq. (3a) a_max
            if leaves := (leaving and vid in leaving):
                a_des = min(a_des, self._leave_demand(vid, v))
            a_capped = a_des
            if overrides and i in overrides:
                a_des = min(a_des, overrides[i])
            if braking and i in braking:
                a_des = -d_prime
            if has_lead and (v > v_lead + creep or a_lead < -d_prime):  # can d_max keep D? (decision 26)
                a_des = self._emergency(vid, x_lead - x, v, v_lead, a_lead, a, a_des)
            if trace is not None:
                trace.av(vid, x, v, a, a_des, a_eq1, a_capped, bool(braking) and i in braking)
            v_new, st.a = vehicle_step(v, a, a_des, dt, decay, gain, v_max)  # Eqs. (2), (3b)
            if v_new != st.v_set:
                set_speed(vid, v_new)
                st.v_set = v_new
            if v == v_max and v_new == v_max and a == 0.0 and st.a == 0.0 and a_des >= settle and not leaves:
                active.discard(vid)  # a no-op, and stays one while its leader is settled
                st.cause = -1
            else:
                active.add(vid)
        self._close(min_gap, len(todo), acc, causes)

    def _read(self, view, lineup: LineUp, overrides: dict[int, float], braking: set[int], n: int):
        """The AVs to update (:meth:`todo`), and the s and speed of them and their leaders (of ``n``)."""
        todo = self.todo(view, lineup, overrides, braking)
        reads = set(todo)
        reads.update(map(_AHEAD, todo))
        reads.discard(n)
        xs, vs = view.read(sorted(reads))
        return todo, xs, vs

    def _close(self, min_gap: float, updates: int, acc: list[float], causes: list[int]) -> None:
        """The step's bookkeeping: the smallest gap, the updates, the integrands of Eqs. (6)-(7)."""
        self.stats.min_gap = min_gap
        self.updates += updates
        if acc:
            self._add_accelerations(acc)
            self._attribute(acc, causes)

    def _emergency(self, vid: str, spacing: float, v: float, v_lead: float, a_lead: float, a: float,
                   a_des: float) -> float:  # fmt: skip
        """Decision 26: ``a_des`` of an AV at ``v`` (acceleration state ``a``) ``spacing`` behind a
        leader at ``v_lead`` (acceleration state ``a_lead``), unless braking at d_max cannot keep D
        between them: then the least deceleration that can (:func:`emergency_need`), up to its
        vType's emergencyDecel, counted. The leader is taken to hold its speed, or, where it brakes
        harder than any rule of the paper asks (d'_max, Appendix A), to go on braking to a stop:
        it is in an emergency of its own."""
        p = self.p
        need = emergency_need(spacing - p.D, v, v_lead, a_lead if a_lead < -self._d_prime else 0.0, a, p.tau)
        if need <= p.d_max:
            return a_des  # d_max keeps D: the paper's dynamics
        demand = -min(need, self._emergency_decel(vid))
        if demand >= a_des:
            return a_des
        self.stats.emergency_steps += 1
        self.stats.emergency_max = max(self.stats.emergency_max, -demand)
        return demand

    def _leave_demand(self, vid: str, v: float) -> float:
        """The cap on a leaving AV's demand: Eq. (12)'s law towards the speed that lines it up
        with the nearest gap on the lane it must change to (:func:`gap_speed`), not below its
        floor, braking at most d_max / 2."""
        p = self.p
        pos, others = self.side_lane(vid)
        v_t = max(self.leaving[vid], min(p.v_max, gap_speed(pos, v, others, p.vehicle_length, p.v_max)))
        return max(p.k * (v_t - v), -0.5 * p.d_max)

    def _attribute(self, acc: list[float], causes: list[int]) -> None:
        """The integrands of Eqs. (6)-(7) by the site that caused them (-1: none)."""
        sums, dt = self.site_sq, self.timing.dt
        for a, cause in zip(acc, causes, strict=True):
            pair = sums.get(cause)
            if pair is None:
                pair = sums[cause] = [0.0, 0.0]
            pair[0 if a > 0 else 1] += a * a * dt

    def _add_accelerations(self, acc: list[float]) -> None:
        """Eqs. (6)-(7) integrands of one step, and the largest deceleration."""
        s, dt = self.stats, self.timing.dt
        up = [a * a for a in acc if a > 0]
        down = [a * a for a in acc if a < 0]
        if up:
            s.acc_sq += _sum(up) * dt
        if down:
            s.dec_sq += _sum(down) * dt
        lowest = min(acc)
        if all(a == a for a in acc):  # numpy's min (the reference) is nan if any is nan
            s.max_decel = max(s.max_decel, -lowest)
