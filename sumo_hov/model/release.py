"""The paper's release rule as pure functions: T_m and v_m0 (Eqs. 10c, 11) and Eqs. (8)-(11).

m waits at x_g (``hold_x`` < 0) until a pair of AV-lane vehicles (b = i, a = i + 1, sorted by
increasing x) lets it go: b upstream of x = 0 (Eq. 8), a wide gap (Eq. 9), a reaching x = 0
before m could and b after (Eq. 10), with the margins of Eq. (11). Notation as in
:mod:`sumo_hov.model.gate`; the open lane's virtual pairs are decision 21 of ``docs/MODEL.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from sumo_hov.model.params import ModelParams
from sumo_hov.model.safety import entry_spacing


def hold_time(hold_x: float, p: ModelParams) -> float:
    """Eq. (10c): T_m, time from x_g to x = 0 at constant a_max."""
    return math.sqrt(-2.0 * hold_x / p.a_max)


def expected_entry_speed(hold_x: float, p: ModelParams) -> float:
    """v_m0 = a_max T_m, the expected speed of m at x = 0 (below Eq. 11), unless the
    scenario sets ``v_m0`` (decision 19)."""
    return _entry_target(hold_time(hold_x, p), p)


def _entry_target(t_m: float, p: ModelParams) -> float:
    return p.v_m0 if p.v_m0 > 0.0 else p.a_max * t_m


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


def _upstream_count(x) -> int:
    """Eq. (8): how many of the sorted ``x`` are upstream of x = 0 (only they can be a b)."""
    n, n_b = len(x), 0
    while n_b < n and x[n_b] < 0.0:
        n_b += 1
    return n_b


def a_side_open(t_a: float, v_a: float, t_m: float, v_m0: float, p: ModelParams) -> bool:
    """Eqs. (10), (11a): a, reaching x = 0 at ``t_a``, is there enough before m (T_m = ``t_m``)."""
    return t_a < t_m and t_m > t_a + p.D / v_a + (p.h + p.t_v) * v_m0 / v_a - p.t_v


def b_side_open(t_b: float, v_b: float, t_m: float, v_m0: float, p: ModelParams) -> bool:
    """Eqs. (10), (11b): b, reaching x = 0 at ``t_b``, is there enough after m (T_m = ``t_m``),
    and far enough for the AVs behind to absorb m's speed when m enters at v_m0 (decision 24)."""
    return (
        t_m < t_b
        and t_m < t_b - p.D / v_b - p.h - p.t_v + p.t_v * v_m0 / v_b
        and v_b * (t_b - t_m) >= entry_spacing(v_m0, v_b, p)
    )


def pair_releases(x_b, v_b, x_a, v_a, t_m: float, p: ModelParams, v_m0: float | None = None) -> bool:
    """Eqs. (9)-(11) for one pair with x_b < 0: a wide gap whose a reaches x = 0 before m
    could (t_m = T_m, Eq. 10c) and whose b after, with the margins of Eq. (11). A virtual
    a at x_a = +inf (no vehicle ahead) satisfies the a side; ``v_m0`` defaults to the
    paper's a_max T_m."""
    if not x_a >= x_b + 2.0 * (p.h * v_b + p.D):  # Eq. (9): gaps between platoons
        return False
    if not (v_a > 0.0 and v_b > 0.0):  # a vehicle at rest never reaches x = 0 (t = inf)
        return False
    if v_m0 is None:
        v_m0 = _entry_target(t_m, p)
    t_a, t_b = -x_a / v_a, -x_b / v_b
    return a_side_open(t_a, v_a, t_m, v_m0, p) and b_side_open(t_b, v_b, t_m, v_m0, p)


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
    n_b = _upstream_count(x)
    arr = _arrival(hold_x, p, arrival)
    t_m = arr.t_m
    for i in range(min(n_b, n - 1) - 1, -1, -1):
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
    arr = _arrival(hold_x, p, arrival)
    x_star = release_window(v_max, p, arr)  # a side of (10), (11a)
    wide = 2.0 * (p.h * v_max + p.D)
    b_open = _cruising_b_side(v_max, arr, p)
    best = _pairs_ahead(x, min(_upstream_count(x), n - 1), x_star, wide, b_open, margin, leave_out)
    if best == 0.0:
        return 0.0
    if open_ahead is None:
        open_ahead = edge is not None
    if open_ahead and n and x[n - 1] < 0.0 and n - 1 not in leave_out and b_open(x[n - 1]):
        return 0.0  # the last vehicle and the virtual a ahead of it release now
    if edge is not None and n and -1 not in leave_out and b_open(edge):
        ahead = max(x_star, edge + wide) - x[0] - margin
        if ahead <= 0.0:
            return 0.0
        best = min(best, ahead)
    return best


def _cruising_b_side(v: float, arrival: Arrival, p: ModelParams) -> Callable[[float], bool]:
    """:func:`b_side_open` of a b at x_b cruising at ``v``, as a function of x_b alone."""
    t_m, v_m0 = arrival.t_m, arrival.v_m0

    def open_at(x_b: float) -> bool:
        return b_side_open(-x_b / v, v, t_m, v_m0, p)

    return open_at


def _pairs_ahead(x, n_pairs: int, x_star: float, wide: float, b_open, margin: float, leave_out) -> float:
    """The lookahead of the first ``n_pairs`` pairs of real vehicles (see :func:`release_lookahead`)."""
    best = math.inf
    for i in range(n_pairs):
        if i in leave_out:
            continue
        x_b, x_a = x[i], x[i + 1]
        if x_a < x_b + wide - margin:  # Eq. (9) fails, and keeps failing
            continue
        if not b_open(x_b):  # b side closed for good
            continue
        ahead = x_star - x_a - margin
        if ahead <= 0.0:
            return 0.0
        best = min(best, ahead)
    return best
