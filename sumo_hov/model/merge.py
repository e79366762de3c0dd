"""The merging rules of the paper as pure functions: Eqs. (4), (8)-(16) and Appendix A.

Notation follows the paper: ``m`` is the ramp vehicle, ``a`` the AV-lane vehicle ahead of
it and ``b`` the one behind; ``x`` is the front-bumper position along the AV lane with
x = 0 at the start of the merge region, ``hold_x`` is x_g (< 0). A missing ``a`` is
passed as ``x_a = +inf`` and a missing ``b`` as ``x_b = -inf``. The interpretations of
ambiguous passages are numbered decisions in ``docs/MODEL.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sumo_hov.model.acc import appendix_a_constants, appendix_a_max_decel, follow_demand, lag_factors, speed_limits
from sumo_hov.model.kinematics import equilibrium_spacing
from sumo_hov.model.params import ModelParams


def s_a(x_a, v_a, x_m, v_m, p: ModelParams):
    """Eq. (4a): S_a = x_a - x_m - D - h v_m + T_v (v_a - v_m)."""
    return x_a - x_m - p.D - p.h * v_m + p.t_v * (v_a - v_m)


def s_b(x_m, v_m, x_b, v_b, p: ModelParams):
    """Eq. (4b): S_b = x_m - x_b - D - h v_b + T_v (v_m - v_b)."""
    return x_m - x_b - p.D - p.h * v_b + p.t_v * (v_m - v_b)


def hold_time(hold_x: float, p: ModelParams) -> float:
    """Eq. (10c): T_m, time from x_g to x = 0 at constant a_max."""
    return math.sqrt(-2.0 * hold_x / p.a_max)


def expected_entry_speed(hold_x: float, p: ModelParams) -> float:
    """v_m0 = a_max T_m, the expected speed of m at x = 0 (below Eq. 11), unless the
    scenario sets ``v_m0`` (decision 19)."""
    return _entry_target(hold_time(hold_x, p), p)


def _entry_target(t_m: float, p: ModelParams) -> float:
    return p.v_m0 if p.v_m0 > 0.0 else p.a_max * t_m


def min_merge_spacing(p: ModelParams) -> float:
    """Smallest spacing x_a - x_b of a mergeable gap: 2 (h v_max + D) (Sec. 2, decision 1)."""
    return 2.0 * equilibrium_spacing(p)


@dataclass(frozen=True)
class Arrival:
    """What the release rule predicts for m released now: T_m, its time from x_g to x = 0,
    and v_m0, its speed there (Eqs. 10c, 11). :meth:`paper` gives the paper's prediction
    (constant a_max); a ramp whose speed limits bind has its own (decision 20)."""

    t_m: float
    v_m0: float

    @classmethod
    def paper(cls, hold_x: float, p: ModelParams) -> Arrival:
        t_m = hold_time(hold_x, p)
        return cls(t_m, _entry_target(t_m, p))


def _arrival(hold_x: float, p: ModelParams, arrival: Arrival | None) -> Arrival:
    return arrival if arrival is not None else Arrival.paper(hold_x, p)


def release_pair(
    x, v, hold_x: float, p: ModelParams, edge: float | None = None, arrival: Arrival | None = None,
    open_ahead: bool | None = None,
):  # fmt: skip
    """Eqs. (8)-(11): index ``i`` of the pair (b = i, a = i + 1) that allows release now.

    ``x`` and ``v`` describe the AV-lane vehicles sorted by increasing x; only the pairs
    whose b is upstream of x = 0 (Eq. 8) matter, so the sequences may stop at the first
    vehicle with x >= 0. Of all pairs that satisfy the rule, the one nearest the merge
    region is returned; None if none. Written in plain floats, scanning from the merge
    region upstream, because it runs at every decision while m waits.

    ``edge`` (the x of the AV lane's upstream end, < 0) adds the open lane (decision 21):
    a virtual b at ``edge`` cruising at v_max behind the first vehicle (i = -1), and a
    virtual a at x = +inf ahead of the last one if no vehicle has reached x = 0
    (i + 1 = len(x)). Pairs of real vehicles come first, so wherever the paper's rule
    releases, it releases the same pair. Without ``edge``: the paper's pairs only.
    ``open_ahead`` (default: whether ``edge`` is given) says whether the virtual a is
    considered, for a caller that passes a part of the line-up without its first vehicle.
    """
    n = len(x)
    n_b = 0
    while n_b < n and x[n_b] < 0.0:  # Eq. (8): only pairs whose b has x_b < 0
        n_b += 1
    n_real = min(n_b, n - 1)
    arr = _arrival(hold_x, p, arrival)
    t_m = arr.t_m
    for i in range(n_real - 1, -1, -1):
        if pair_releases(x[i], v[i], x[i + 1], v[i + 1], t_m, p, arr.v_m0):
            return i
    if open_ahead is None:
        open_ahead = edge is not None
    # no vehicle at or past x = 0: the last one has a virtual a
    if open_ahead and n_b == n and n > 0 and pair_releases(x[n - 1], v[n - 1], math.inf, p.v_max, t_m, p, arr.v_m0):
        return n - 1
    if edge is None:
        return None
    x_a, v_a = (x[0], v[0]) if n else (math.inf, p.v_max)
    if pair_releases(edge, p.v_max, x_a, v_a, t_m, p, arr.v_m0):
        return -1
    return None


def pair_releases(x_b, v_b, x_a, v_a, t_m: float, p: ModelParams, v_m0: float | None = None) -> bool:
    """Eqs. (9)-(11) for one pair with x_b < 0: a wide gap whose a reaches x = 0 before m
    could (t_m = T_m, Eq. 10c) and whose b after, with the margins of Eq. (11). A virtual
    a at x_a = +inf (no vehicle ahead) satisfies the a side; ``v_m0`` defaults to the
    paper's a_max T_m."""
    h, d, t_v = p.h, p.D, p.t_v
    if not x_a >= x_b + 2.0 * (h * v_b + d):  # Eq. (9): gaps between platoons
        return False
    if not (v_a > 0.0 and v_b > 0.0):  # a vehicle at rest never reaches x = 0 (t = inf)
        return False
    if v_m0 is None:
        v_m0 = _entry_target(t_m, p)
    t_a, t_b = -x_a / v_a, -x_b / v_b
    return (
        t_a < t_m < t_b
        and t_m > t_a + d / v_a + (h + t_v) * v_m0 / v_a - t_v  # Eq. (11a)
        and t_m < t_b - d / v_b - h - t_v + t_v * v_m0 / v_b  # Eq. (11b)
    )


def open_lane_releases(edge: float, hold_x: float, p: ModelParams, arrival: Arrival | None = None) -> bool:
    """Whether an empty AV lane whose upstream end is at x = ``edge`` releases m (the
    virtual pair of decision 21); False means a site that sees too little of the AV lane
    upstream never releases onto an empty lane."""
    arr = _arrival(hold_x, p, arrival)
    return pair_releases(edge, p.v_max, math.inf, p.v_max, arr.t_m, p, arr.v_m0)


def release_window(v_max: float, p: ModelParams, arrival: Arrival) -> float:
    """x* such that no pair whose a is upstream of it (x_a < x*) can release now, at any
    speed up to ``v_max``: T_a < T_m (Eq. 10) needs x_a > -v_a T_m, and Eq. (11a)
    x_a > -v_a (T_m - D/v_a - (h + T_v) v_m0 / v_a + T_v); both bounds only fall with v_a."""
    t_m, v_m0, v = arrival.t_m, arrival.v_m0, v_max
    return max(-v * t_m, -v * (t_m - p.D / v - (p.h + p.t_v) * v_m0 / v + p.t_v))


def release_lookahead(
    x, v_max: float, hold_x: float, p: ModelParams, margin: float = 0.01, leave_out=(), edge: float | None = None,
    arrival: Arrival | None = None, open_ahead: bool | None = None,
) -> float:  # fmt: skip
    """How far a line-up cruising at v_max can advance before Eqs. (8)-(11) could release.

    ``x`` is sorted as for :func:`release_pair`, every vehicle at exactly v_max. Returns a
    distance d such that, while every vehicle advances by less than d (all at v_max, the
    line-up unchanged), :func:`release_pair` finds no pair; 0 if a pair qualifies now or
    within ``margin`` [m] (which absorbs rounding), inf if no pair can ever qualify.

    At constant speed a pair's spacing is fixed, its b side of Eqs. (10)-(11) (t_m < t_b,
    Eq. 11b) only worsens as b advances, and its a side (t_a < t_m, Eq. 11a) holds once x_a
    passes one threshold; so only pairs with a wide gap and their b side open count, each by
    its distance to that threshold. Pairs (by the index of b) in ``leave_out`` are not
    considered (their vehicles do not cruise: the caller evaluates them itself).

    With ``edge`` (the open lane of :func:`release_pair`): the virtual b stands still at
    ``edge``, so its pair's spacing grows and Eq. (9) opens once x_a passes edge + the wide
    gap; its b side never changes. The pair of the last vehicle and a virtual a has its a
    side open and its b side only worsening: it releases now or never.
    """
    n = len(x)
    n_b = 0
    while n_b < n and x[n_b] < 0.0:
        n_b += 1
    n_b = min(n_b, n - 1)
    arr = _arrival(hold_x, p, arrival)
    t_m, v_m0 = arr.t_m, arr.v_m0
    h, d, t_v, v = p.h, p.D, p.t_v, v_max
    x_star = release_window(v, p, arr)  # a side of (10), (11a)
    wide = 2.0 * (h * v + d)

    def b_side_open(x_b: float) -> bool:
        t_b = -x_b / v
        return t_m < t_b and t_m < t_b - d / v - h - t_v + t_v * v_m0 / v

    best = math.inf
    for i in range(n_b):
        if i in leave_out:
            continue
        x_b, x_a = x[i], x[i + 1]
        if x_a < x_b + wide - margin:  # Eq. (9) fails, and keeps failing
            continue
        if not b_side_open(x_b):  # b side closed for good
            continue
        ahead = x_star - x_a - margin
        if ahead <= 0.0:
            return 0.0
        best = min(best, ahead)
    if open_ahead is None:
        open_ahead = edge is not None
    if open_ahead and n and x[n - 1] < 0.0 and n - 1 not in leave_out and b_side_open(x[n - 1]):
        return 0.0  # the last vehicle and the virtual a ahead of it release now
    if edge is not None and n and -1 not in leave_out and b_side_open(edge):
        ahead = max(x_star, edge + wide) - x[0] - margin
        if ahead <= 0.0:
            return 0.0
        best = min(best, ahead)
    return best


def approach_demand(v_m, v_m0: float, p: ModelParams):
    """Eq. (12): a_m^d = min{k (v_m0 - v_m), a_max} while x_g < x_m < 0."""
    if isinstance(v_m, float):
        return min(p.k * (v_m0 - v_m), p.a_max)
    return np.minimum(p.k * (v_m0 - v_m), p.a_max)


def _linear_flow(u: float, a: float, t: float, k: float, tau: float) -> tuple[float, float]:
    """Exact solution after time t of u' = a, tau a' + a = -k u (u = v - v_m0).

    The matrix exponential of A = [[0, 1], [-k/tau, -1/tau]] in closed form:
    e^(At) = e^(mu t) [c(t) I + s(t) (A - mu I)], mu = -1/(2 tau), w^2 = mu^2 - k/tau,
    c = cosh(w t), s = sinh(w t)/w (their trigonometric or polynomial forms where w^2 <= 0).
    For tau = 0 the lag vanishes: a = -k u and u decays as e^(-k t).
    """
    if tau <= 0.0:
        u_t = u * math.exp(-k * t)
        return u_t, -k * u_t
    mu = -0.5 / tau
    w2 = mu * mu - k / tau
    if w2 > 0.0:
        w = math.sqrt(w2)
        c, s = math.cosh(w * t), math.sinh(w * t) / w
    elif w2 < 0.0:
        w = math.sqrt(-w2)
        c, s = math.cos(w * t), math.sin(w * t) / w
    else:
        c, s = 1.0, t
    e = math.exp(mu * t)
    u_t = e * (c * u + s * (-mu * u + a))
    a_t = e * (c * a + s * (-k / tau * u + (-1.0 / tau - mu) * a))
    return u_t, a_t


def _held_flow(v: float, a: float, a_des: float, t: float, tau: float) -> tuple[float, float]:
    """Exact solution after time t of v' = a, tau a' + a = a_des (a_des constant)."""
    decay, gain = lag_factors(t, tau)
    return v + a_des * t + (a - a_des) * gain, a_des + (a - a_des) * decay


def approach_flow(v: float, a: float, t: float, v_m0: float, p: ModelParams) -> tuple[float, float]:
    """Eq. (12) with the lag of Eq. (2), integrated exactly over a time t: ``(v, a)``.

    a^d = min{k (v_m0 - v), a_max} is continuous in v and piecewise linear: a_max while
    v <= v_m0 - a_max/k, linear above. Each piece is solved in closed form and the switch
    between them located by bisection (to 1e-12 s), so the result does not depend on how
    t is cut into steps. Eq. (3a)'s lower limit -d_max binds only above v_m0 + d_max/k and
    is a third, held, piece. Speeds are not limited here (see :func:`approach_step`).
    """
    k, tau = p.k, p.tau
    lo = v_m0 - p.a_max / k if k > 0 else math.inf  # below: a^d = a_max
    hi = v_m0 + p.d_max / k if k > 0 else math.inf  # above: a^d = -d_max

    def flow(v0, a0, dt, piece):
        if piece == "top":
            return _held_flow(v0, a0, p.a_max, dt, tau)
        if piece == "bottom":
            return _held_flow(v0, a0, -p.d_max, dt, tau)
        if k == 0.0:
            return _held_flow(v0, a0, 0.0, dt, tau)
        u, a1 = _linear_flow(v0 - v_m0, a0, dt, k, tau)
        return u + v_m0, a1

    def piece_of(v0, a0):
        if v0 < lo or (v0 == lo and a0 <= 0.0):
            return "top"
        if v0 > hi or (v0 == hi and a0 >= 0.0):
            return "bottom"
        return "linear"

    def inside(piece, v1):
        return (
            (piece == "top" and v1 <= lo) or (piece == "bottom" and v1 >= hi) or (piece == "linear" and lo <= v1 <= hi)
        )

    for _ in range(8):  # a piece boundary is crossed at most a few times in one step
        piece = piece_of(v, a)
        v1, a1 = flow(v, a, t, piece)
        if inside(piece, v1) or t <= 1e-12:
            return v1, a1
        lo_t, hi_t = 0.0, t  # the state leaves its piece between lo_t and hi_t
        while hi_t - lo_t > 1e-12:
            mid = 0.5 * (lo_t + hi_t)
            if inside(piece, flow(v, a, mid, piece)[0]):
                lo_t = mid
            else:
                hi_t = mid
        v, a = flow(v, a, hi_t, piece)
        v = lo if piece == "top" else hi if piece == "bottom" else (lo if v < lo else hi)
        t -= hi_t
    return flow(v, a, t, piece_of(v, a))


@dataclass(frozen=True)
class SpeedLimits:
    """Speed limits along a ramp's path, in the site's x (decision 20).

    ``pieces`` are (x_start, x_end, limit) of the ramp's lanes, junction internal lanes and
    acceleration lanes, in any order; a vehicle is subject to the limit of the lane its front
    is on. The *envelope* at x is the highest speed from which every limit ahead can be met
    braking at ``decel``: min over the lanes ahead of sqrt(limit^2 + 2 decel (x_start - x)),
    and the current lane's limit.
    """

    pieces: tuple[tuple[float, float, float], ...]
    decel: float

    def envelope(self, x: float, v_cap: float) -> float:
        v = v_cap
        for x0, x1, limit in self.pieces:
            if x1 <= x or limit >= v:
                continue
            v = min(v, limit if x0 <= x else math.sqrt(limit * limit + 2.0 * self.decel * (x0 - x)))
        return v

    def lowest(self, lo: float, hi: float) -> float:
        """The lowest limit on [lo, hi) (inf without one)."""
        return min((limit for x0, x1, limit in self.pieces if x1 > lo and x0 < hi), default=math.inf)


def limited_step(v: float, a: float, x: float, dt: float, v_free: float, a_free: float, limits: SpeedLimits,
                 p: ModelParams) -> tuple[float, float]:  # fmt: skip
    """Eq. (3b) with the lanes' limits: the step's speed ``v_free`` (state ``a_free``) is capped
    by the envelope at both ends of the step (the front may reach x + max(v, v_free) dt)."""
    cap = min(limits.envelope(x, p.v_max), limits.envelope(x + max(v, v_free) * dt, p.v_max))
    if v_free <= cap:
        return v_free, a_free
    return speed_limits(v_free, a_free, cap)


def limited_approach_step(v: float, a: float, x: float, dt: float, v_m0: float, p: ModelParams,
                          limits: SpeedLimits) -> tuple[float, float]:  # fmt: skip
    """One step of the approach on a ramp with speed limits (decision 20): Eq. (12) with the
    lag, integrated exactly, towards the lower of v_m0 and the envelope where m will be after
    its response time tau + 1/k, held over the step; then the envelope as a speed limit."""
    look = x + v * (p.tau + (1.0 / p.k if p.k > 0 else 0.0))
    target = min(v_m0, limits.envelope(look, p.v_max))
    v_free, a_free = approach_flow(v, a, dt, target, p)
    return limited_step(v, a, x, dt, v_free, a_free, limits, p)


def predict_arrival(hold_x: float, p: ModelParams, limits: SpeedLimits | None, dt: float = 0.01):
    """Time from release at x_g to x = 0, and the speed there, of the approach from rest
    (Eq. 12 with the lag; with ``limits`` the limited profile), by steps of ``dt`` with SUMO's
    ballistic positions, interpolated at x = 0."""
    v_m0 = _entry_target(hold_time(hold_x, p), p)
    x, v, a, t = hold_x, 0.0, 0.0, 0.0
    while x < 0.0:
        if limits is None:
            v_new, a_new = approach_step(v, a, dt, v_m0, p)
        else:
            v_new, a_new = limited_approach_step(v, a, x, dt, v_m0, p, limits)
        x_new = x + 0.5 * (v + v_new) * dt
        if x_new >= 0.0:
            u = (0.0 - x) / (x_new - x)
            return t + u * dt, v + u * (v_new - v)
        x, v, a, t = x_new, v_new, a_new, t + dt
        if t > 3600.0:
            raise ValueError(f"the approach from x_g = {hold_x} m never reaches x = 0 under the ramp's speed limits")
    return t, v


def limited_arrival(hold_x: float, p: ModelParams, limits: SpeedLimits) -> Arrival:
    """The release rule's prediction on a ramp whose limits bind (decision 20): the paper's
    T_m and v_m0 (Eqs. 10c, 11), shifted by what the limits change in the approach's time to
    x = 0 and its speed there, so that without binding limits it is exactly the paper's."""
    paper = Arrival.paper(hold_x, p)
    t_free, v_free = predict_arrival(hold_x, p, None)
    t_lim, v_lim = predict_arrival(hold_x, p, limits)
    return Arrival(paper.t_m + (t_lim - t_free), paper.v_m0 - (v_free - v_lim))


def ramp_limits_bind(hold_x: float, merge_length: float, p: ModelParams, limits: SpeedLimits) -> bool:
    """Whether the limits change anything: somewhere from x_g to L the envelope is below
    v_max (the region rules may drive m up to v_max), or the approach's target v_m0."""
    return limits.lowest(hold_x, merge_length) < p.v_max or any(
        limits.envelope(x, p.v_max) < min(p.v_max, _entry_target(hold_time(hold_x, p), p))
        for x in np.linspace(hold_x, 0.0, 301)
    )


def approach_step(v: float, a: float, dt: float, v_m0: float, p: ModelParams) -> tuple[float, float]:
    """One step of the approach (Eq. 12 with Eq. 2, exactly) under Eq. (3b): ``(v_new, a_new)``.

    The limits 0 <= v <= v_max act as in :func:`sumo_hov.model.acc.speed_limits`."""
    return speed_limits(*approach_flow(v, a, dt, v_m0, p), p.v_max)


def gap_verified(x_a, x_b, p: ModelParams):
    """Verification of Sec. 2: the gap between a and b is at least 2 h v_max + D.

    Written as spacing, x_a - x_b >= 2 (h v_max + D) (decision 1).
    """
    return x_a - x_b >= min_merge_spacing(p)


def eq14_demand(x_a, v_a, x_b, v_b, x_m, v_m, a_m, use_b: bool, p: ModelParams):
    """Eq. (14): demand of m when verification fails.

    ``use_b`` selects Eq. (14c) (position m ahead of b) instead of Eq. (14b) (follow a).
    With ``p.eq14_with_d`` the spacing includes D as in Eqs. (1), (4), (5) (decision 3).
    """
    d = p.D if p.eq14_with_d else 0.0
    if use_b:
        big_a = -(p.alpha / p.h * (x_m - x_b - d - p.h * v_b) + p.k * (v_m - v_b))
    else:
        big_a = p.alpha / p.h * (x_a - x_m - d - p.h * v_m) + p.k * (v_a - v_m)
    return min(max(-p.d_max, big_a - p.xi * a_m), p.a_max)


@dataclass(frozen=True)
class RegionDecision:
    """What the rules decide for m (and possibly b) at one decision tick in 0 < x_m < L."""

    m_demand: float
    """Desired acceleration of m [m/s^2]."""
    b_demand: float | None
    """Desired acceleration imposed on b (Eqs. 13, 16), or None to leave b to its ACC."""
    merge: bool
    """True when the gate of Eq. (4) and the 10 m gap allow the lane change now."""
    rule: str
    """Which equation decided: merge, eq5, eq5+eq13, eq14b, eq14c, eq15, eq16."""
    s_a: float
    s_b: float
    verified: bool


def region_decision(x_a, v_a, x_b, v_b, x_m, v_m, a_m, merge_length: float, p: ModelParams) -> RegionDecision:
    """Rules for an unmerged m inside the merge region (Eqs. 4, 5, 13-16; decisions 2, 4, 5).

    Order: (i) merge if the gap is verified, S_a >= 0, S_b >= 0 and x_a - x_m - D is at
    least ``merge_min_gap``; (ii) past L/2, Eq. (15) if S_a < 0, else Eq. (16) if
    S_b < 0 (Eq. 16 first where both are negative with ``midpoint_priority = "eq16"``);
    (iii) in a verified gap Eq. (5) for m, with Eq. (13) for b if S_b < 0; (iv) otherwise
    Eq. (14): (14c) if only S_b < 0, else (14b).
    """
    sa = float(s_a(x_a, v_a, x_m, v_m, p))
    sb = float(s_b(x_m, v_m, x_b, v_b, p))
    verified = bool(gap_verified(x_a, x_b, p))
    follow_a = float(follow_demand(x_a, v_a, x_m, v_m, a_m, p))

    def decide(m_demand, rule, b_demand=None, merge=False):
        return RegionDecision(float(m_demand), b_demand, merge, rule, sa, sb, verified)

    if verified and sa >= 0 and sb >= 0 and x_a - x_m - p.D >= p.merge_min_gap:
        return decide(follow_a, "merge", merge=True)
    if x_m >= 0.5 * merge_length:
        eq15_first = p.midpoint_priority == "eq15"
        if sa < 0 and (eq15_first or sb >= 0):
            return decide(-0.5 * p.d_max, "eq15")
        if sb < 0:
            return decide(0.0, "eq16", b_demand=-p.d_max)
    if verified:
        if sb < 0:
            return decide(follow_a, "eq5+eq13", b_demand=-p.d_max)
        return decide(follow_a, "eq5")
    use_b = sb < 0 <= sa
    m_demand = eq14_demand(x_a, v_a, x_b, v_b, x_m, v_m, a_m, use_b, p)
    return decide(m_demand, "eq14c" if use_b else "eq14b")


def appendix_a_trigger(x_m, v_m, x_b, v_b, p: ModelParams) -> bool:
    """Appendix A trigger: (x_m - x_b - D - h v_b) + (h k / alpha)(v_m - v_b) < 0.

    That is, b's linear ACC demand towards the merged m turns negative (decision 6).
    """
    return bool((x_m - x_b - p.D - p.h * v_b) + (p.h * p.k / p.alpha) * (v_m - v_b) < 0)


def appendix_a_release(x_m, v_m, x_b, v_b, p: ModelParams) -> bool:
    """Appendix A end of the d'_max braking of b (decision 6).

    Braking stops once alpha/h (x_m - x_b - D - h v_b) + k (v_m - v_b) > -d'_max and
    v_b < v_m + d'_max T; a b already no faster than m needs no more braking.
    """
    d_prime = p.brake_factor * p.d_max
    big_t = appendix_a_constants(p)["T"]
    demand = p.alpha / p.h * (x_m - x_b - p.D - p.h * v_b) + p.k * (v_m - v_b)
    return bool(v_b <= v_m or (demand > -d_prime and v_b < v_m + d_prime * big_t))


def appendix_a_watched(dv: float, p: ModelParams) -> bool:
    """Whether a merge whose follower b is faster than m by ``dv`` is watched by Appendix A.

    ``p.appendix_a``: "demand" watches every merge (the trigger then decides, decision 6);
    "a1" only those for which Eq. (A1) predicts a deceleration of b beyond d_max, the
    "acceptable level" the appendix speaks of; "off" none.
    """
    if p.appendix_a == "demand":
        return True
    return p.appendix_a == "a1" and appendix_a_max_decel(dv, p) > p.d_max
