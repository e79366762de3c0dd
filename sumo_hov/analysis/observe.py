"""Observe-only accounting of a run: the same figures for any merging method.

:class:`LaneAccounting` is fed, after every SUMO step, what SUMO reports on the AV lane and
on the ramp lanes (vehicle, x, speed) and nothing else, so it measures sumo-hov's controller
and SUMO's own car-following and lane changing by one code path (``sumo-hov compare``,
docs/BASELINES.md). Pure: no SUMO here; :meth:`sumo_hov.sumo.session.Session.lane_states` reads the
snapshots.

- a_tot, d_tot (Eqs. 6-7): for every vehicle on the AV lane that was seen (on the AV lane or
  on a ramp lane) the step before, a = (v - v_before) / dt; theta(+-a) a^2 dt summed in
  line-up order, as the controller's ACC loop sums them (:func:`sumo_hov.control.acc_loop._sum`),
  so on a sumo-hov run the two agree (tests/integration/test_compare.py).
- merges M: ramp vehicles seen on a ramp lane one step and on the AV lane the next.
- failed merges: ramp vehicles that stood (speed below ``STANDSTILL``) on an acceleration lane
  (the merge region), or that left the ramp lanes other than onto the AV lane (removed); each
  counted once.
- smallest gap: bumper-to-bumper, between consecutive AV-lane vehicles in x, every step.
- brakings over d_max: episodes in which an AV-lane vehicle's speed fell by more than
  ``d_max`` dt (+ ``BRAKE_TOL`` dt) in one step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sumo_hov.control.acc_loop import _sum
from sumo_hov.control.results import lane_summary, merge_rate

STANDSTILL = 0.1
"""[m/s] A ramp vehicle slower than this on an acceleration lane stands: its merge failed."""
BRAKE_TOL = 0.01
"""[m/s^2] Margin above d_max before a deceleration counts as a braking over d_max."""


@dataclass
class Observed:
    """What :class:`LaneAccounting` measured so far."""

    acc_sq: float = 0.0
    """Sum over AV-lane vehicles of the integral of theta(a) a^2 dt (Eq. 6) [m^2/s^3]."""
    dec_sq: float = 0.0
    """The same for theta(-a) a^2 (Eq. 7)."""
    merges: int = 0
    failed: set[str] = field(default_factory=set)
    min_gap: float = math.inf
    negative_gaps: int = 0
    max_decel: float = 0.0
    hard_brakings: int = 0
    """Episodes of braking harder than d_max (+ BRAKE_TOL) on the AV lane."""
    av_ids: set[str] = field(default_factory=set)
    """Every vehicle seen on the AV lane."""
    merge_x: list[float] = field(default_factory=list)
    """x of each merge (the merged vehicle's front, the step it is first seen on the AV lane) [m]."""


class LaneAccounting:
    """Observe-only Eqs. (6)-(7), merges, failed merges, gaps and hard brakings.

    Args:
        dt: SUMO's step length [s].
        vehicle_length: length subtracted from front-to-front distances [m].
        d_max: deceleration above which a braking counts (the vType's decel) [m/s^2].
        accel_lanes: the ramp lanes that lie beside the AV lane (the merge region).
        ramp_prefix: IDs of the ramp vehicles; a vehicle with another ID on a ramp lane (a
            mainline AV that SUMO's lane changer moved onto the acceleration lane) neither
            merges nor fails ("": every vehicle on a ramp lane is a ramp vehicle).
    """

    def __init__(
        self, dt: float, vehicle_length: float, d_max: float, accel_lanes: frozenset[str], ramp_prefix: str = ""
    ):
        self.dt, self.length, self.accel_lanes, self.ramp_prefix = dt, vehicle_length, accel_lanes, ramp_prefix
        self._brake_dv = (d_max + BRAKE_TOL) * dt
        self.seen = Observed()
        self._speed: dict[str, float] = {}  # every vehicle seen the step before -> its speed then
        self._ramp: set[str] = set()  # ramp-lane vehicles the step before
        self._lane: set[str] = set()  # AV-lane vehicles the step before
        self._braking: set[str] = set()

    def step(self, av: list[tuple[str, float, float]], ramp: list[tuple[str, str, float]]) -> None:
        """One step: ``av`` the AV lane's (vehicle, x, speed) in increasing x; ``ramp`` the
        ramp lanes' (vehicle, lane, speed)."""
        s, dt, before, ramp_before = self.seen, self.dt, self._speed, self._ramp
        up, down, now, braking = [], [], {}, set()
        lowest = math.inf
        x_prev = None
        for vid, x, v in av:
            now[vid] = v
            if x_prev is not None:
                gap = x - x_prev - self.length
                if gap < s.min_gap:
                    s.min_gap = gap
                if gap < 0:
                    s.negative_gaps += 1
            x_prev = x
            v0 = before.get(vid)
            if vid in ramp_before and vid not in self._lane:
                s.merges += 1
                s.merge_x.append(x)
            if v0 is None or v == v0:
                continue
            a = (v - v0) / dt
            lowest = min(lowest, a)
            (up if a > 0 else down).append(a * a)
            if v0 - v > self._brake_dv:
                braking.add(vid)
                if vid not in self._braking:
                    s.hard_brakings += 1
        if up:
            s.acc_sq += _sum(up) * dt
        if down:
            s.dec_sq += _sum(down) * dt
        if lowest < -s.max_decel:
            s.max_decel = -lowest
        on_ramp = set()
        for vid, lane, v in ramp:
            now[vid] = v
            if not vid.startswith(self.ramp_prefix):
                continue  # a mainline AV on a ramp lane: not a merging vehicle
            on_ramp.add(vid)
            if v < STANDSTILL and lane in self.accel_lanes:
                s.failed.add(vid)
        lane_now = {vid for vid, _, _ in av}
        s.av_ids |= lane_now - self._lane
        for vid in ramp_before - on_ramp - lane_now:
            s.failed.add(vid)  # left the ramp lanes, not onto the AV lane: removed
        self._speed, self._ramp, self._lane, self._braking = now, on_ramp, lane_now, braking

    def metrics(self, t_max: float) -> dict[str, float]:
        """The figures, a_tot and d_tot normalised by M T_max as the paper's (NaN without merges)."""
        s = self.seen
        return {
            **lane_summary(s.acc_sq, s.dec_sq, s.merges, t_max),
            "merges": s.merges,
            "merge_rate_per_s": merge_rate(s.merges, t_max),
            "failed_merges": len(s.failed),
            "min_gap_m": s.min_gap,
            "negative_gaps": s.negative_gaps,
            "max_decel_mps2": s.max_decel,
            "hard_brakings": s.hard_brakings,
        }
