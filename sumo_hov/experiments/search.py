"""A robust 1-D search on a seed-averaged metric, with common random numbers across
candidates (``sumo-hov optimise`` runs it on SUMO: :mod:`sumo_hov.experiments.optimise`;
docs/OPTIMISE.md).

The search (:func:`search`) is pure: it asks an ``evaluate`` callback for values of the
metric at candidates x and seed indices k, where seed k is the same demand for every x (the
sweep's seeds are shared by every grid point), so differences between candidates are paired
and far more precise than the values themselves.

Successive grid refinement:

1. Evaluate ``points`` candidates spread evenly over [lo, hi] with ``seeds`` seeds.
2. Compare every pair of candidates by their paired difference over the seeds both have, with
   a two-sided Student's t interval at the error ``ALPHA / (rounds * pairs)``: Bonferroni over
   the pairs of this round and over the ``rounds`` rounds, so that every interval of every
   round holds at once with probability at least 1 - ``ALPHA`` (95%). A candidate is
   *resolved* (worse) when some other candidate is better by more than its interval.
3. Stop if the interval of the optimum (below) is narrower than ``2 tol``, or if no candidate
   is resolved and the seeds are already ``max_seeds`` (the differences cannot be resolved),
   or after ``rounds`` rounds.
4. If no candidate is resolved, double the seeds of every candidate and repeat from step 2.
   Otherwise refine: place ``points`` candidates evenly over the interval of the optimum (those
   already there are reused, so no candidate is dropped before the data show it worse), each
   with twice the seeds (at most ``max_seeds``), and repeat from step 2.

The best candidate is the one with the best mean among those with the most seeds (means over
the same demands). The *interval of the optimum* runs from the candidate just below the lowest
one not resolved to the one just above the highest (the range's ends at most): if the metric
has one optimum in the range (it falls, then rises), the optimum lies in it whenever the
candidates not resolved include the best candidate, so with probability at least 95%.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

Evaluate = Callable[[dict[float, int]], dict[float, list[float]]]
"""``{x: n_seeds}`` -> ``{x: [value at seed 0, 1, ..., n_seeds - 1]}`` (values may be NaN)."""


class SearchError(RuntimeError):
    """The search cannot go on: no run gave a finite value of the metric (exit 1)."""


@dataclass(frozen=True)
class Candidate:
    x: float
    n: int
    mean: float
    ci95: float
    diff: float
    """Mean paired difference to the best (in the metric's sense: > 0 is worse) [metric units]."""
    diff_ci95: float
    """Half-width of the difference's simultaneous 95% interval (every pair, every round)."""
    resolved: bool
    """Some candidate is better than x by more than their interval (``worse_by`` > 0), or x has no
    value at all: x is not the optimum. The best is never resolved."""
    round: int
    """The round in which x was first evaluated."""
    failed: int = 0
    """Seeds whose run gave no value (failed): left out of the mean, and of the choice of the best."""
    worse_by: float = math.nan
    """The simultaneous 95% lower bound on how much worse x is than the best of the other
    candidates (> 0: resolved; -inf without two common seeds with any) [metric units]."""


@dataclass(frozen=True)
class SearchResult:
    best: float
    lo: float
    """Interval of the optimum: from the candidate below the lowest one not resolved to the one
    above the highest (the range's ends at most)."""
    hi: float
    candidates: list[Candidate]
    rounds: int
    stopped: str
    """Why the search stopped."""
    maximise: bool = False
    history: list[str] = field(default_factory=list)

    @property
    def best_candidate(self) -> Candidate:
        return next(c for c in self.candidates if c.x == self.best)


ALPHA = 0.05
"""The familywise error rate of the search's claims "x is worse than x'", over every pair of
candidates and every round (docs/OPTIMISE.md)."""


@functools.cache
def t_quantile(p: float, df: int) -> float:
    """Student's t quantile at probability ``p`` with ``df`` >= 1 degrees of freedom."""
    from scipy import stats

    return float(stats.t.ppf(p, df))


def _t_quantiles(p: float, df: np.ndarray) -> np.ndarray:
    """:func:`t_quantile` of each of ``df`` (few distinct values: the candidates' seed counts)."""
    distinct, where = np.unique(df, return_inverse=True)
    return np.array([t_quantile(p, int(k)) for k in distinct])[where].reshape(df.shape)


def _padded(arrays: list[np.ndarray]) -> np.ndarray:
    """The candidates' values as rows, NaN beyond a candidate's seeds."""
    a = np.full((len(arrays), max(len(v) for v in arrays)), np.nan)
    for i, v in enumerate(arrays):
        a[i, : len(v)] = v
    return a


def _mean_half(d: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Along the last axis: the mean of the finite values, the half-width of its two-sided
    interval at error ``level`` (Student's t; inf below two values) and their number."""
    ok = np.isfinite(d)
    n = ok.sum(axis=-1)
    d = np.where(ok, d, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = d.sum(axis=-1) / n
        var = (np.where(ok, d - mean[..., None], 0.0) ** 2).sum(axis=-1) / (n - 1)
        half = _t_quantiles(1 - level / 2, np.maximum(n - 1, 1)) * np.sqrt(var / n)
    return mean, np.where(n < 2, np.inf, half), n


def paired(arrays: list[np.ndarray], level: float) -> tuple[np.ndarray, np.ndarray]:
    """Every pair's mean paired difference (row minus column) over the seeds both have a value
    for, and the half-width of its two-sided interval at error ``level`` (inf below two seeds)."""
    a = _padded(arrays)
    mean, half, _ = _mean_half(a[:, None, :] - a[None, :, :], level)  # seed k: the same demand at every x
    return mean, half


def pair_error(candidates: int, looks: int) -> float:
    """The two-sided error of each pair's interval: ``ALPHA`` split over the pairs of one look
    and over the ``looks`` looks the search may take (Bonferroni), so that every interval of
    every look holds at once with probability at least 1 - ``ALPHA``."""
    return ALPHA / looks / max(candidates * (candidates - 1) // 2, 1)


def compare(
    values: dict[float, list[float]],
    maximise: bool = False,
    first_round: dict[float, int] | None = None,
    looks: int = 1,
) -> tuple[float, list[Candidate]]:
    """The candidates' means, intervals and paired differences to the best; the best x. A
    candidate is resolved when another is better by more than their interval, at the error
    :func:`pair_error` for the candidates with a value and ``looks`` looks."""
    sign = -1.0 if maximise else 1.0
    xs = sorted(values)
    arrays = [sign * np.asarray(values[x], dtype=float) for x in xs]
    means, cis, _ = _mean_half(_padded(arrays), 0.05)
    finite = [i for i in range(len(xs)) if math.isfinite(means[i])]
    if not finite:
        raise SearchError("the metric is not finite at any candidate (every run failed or gave no value)")
    b = _best(arrays, means, finite)
    diff, half = paired(arrays, pair_error(len(finite), looks))
    lower = np.where(np.isfinite(half), diff - half, -np.inf)
    np.fill_diagonal(lower, -np.inf)
    worse_by = lower.max(axis=1)  # lower bound on mu_x - min over the others of mu_x'
    out = []
    for i, x in enumerate(xs):
        resolved = i != b and (bool(worse_by[i] > 0) or i not in finite)
        d, d_half = (0.0, 0.0) if i == b else (float(diff[i, b]), float(half[i, b]))
        out.append(Candidate(x, len(arrays[i]), sign * float(means[i]), float(cis[i]), d, d_half, resolved,
                             (first_round or {}).get(x, 0), int((~np.isfinite(arrays[i])).sum()),
                             float(worse_by[i])))  # fmt: skip
    return xs[b], out


def _best(arrays: list[np.ndarray], means: np.ndarray, finite: list[int]) -> int:
    """The candidate with the best mean among those with the most seeds (means over the same
    demands), over the seeds none of them failed."""
    most = max(len(arrays[i]) for i in finite)
    top = [i for i in finite if len(arrays[i]) == most]
    common = np.all([np.isfinite(arrays[i]) for i in top], axis=0)  # seeds no top candidate failed
    if common.any():
        return min(top, key=lambda i: (float(arrays[i][common].mean()), i))
    return min(top, key=lambda i: (means[i], i))


def _grid(lo: float, hi: float, points: int, integer: bool) -> list[float]:
    xs = np.linspace(lo, hi, points)
    if integer:
        return sorted({float(round(x)) for x in xs})
    return [float(round(x, 9)) for x in xs]


def search(
    evaluate: Evaluate,
    lo: float,
    hi: float,
    points: int = 5,
    seeds: int = 5,
    max_seeds: int = 40,
    tol: float = 0.0,
    rounds: int = 5,
    maximise: bool = False,
    integer: bool = False,
) -> SearchResult:
    """Successive grid refinement with common random numbers (see the module doc)."""
    _check_settings(lo, hi, points, seeds, max_seeds, rounds)
    tol = tol if tol > 0 else (hi - lo) / 1000
    need: dict[float, int] = {x: seeds for x in _grid(lo, hi, points, integer)}
    values: dict[float, list[float]] = {}
    first: dict[float, int] = {}
    history: list[str] = []
    n, stopped = seeds, f"{rounds} rounds done"
    for r in range(1, rounds + 1):
        _evaluate_missing(evaluate, need, values, first, r)
        best, cands = compare(values, maximise, first, rounds)
        left, right = _bracket(sorted(values), best, cands)
        resolved = sum(c.resolved for c in cands)
        history.append(f"round {r}: {len(values)} candidates, best {best:g} (n = {len(values[best])}), "
                       f"{resolved} resolved as worse")  # fmt: skip
        if right - left <= 2 * tol or (integer and right - left <= 2):
            stopped = "the interval of the optimum is as narrow as the resolution allows"
            break
        if not resolved and n >= max_seeds:
            stopped = f"no candidate differs from the best by more than the noise at {n} seeds"
            break
        if resolved and r == rounds:
            break
        n = min(2 * n, max_seeds)  # step 4: more seeds everywhere, or a finer grid with more seeds
        need = {x: n for x in (_refined(values, left, right, points, integer) if resolved else values)}
    return SearchResult(best, left, right, cands, r, stopped, maximise, history)  # the last look's claims


def _check_settings(lo: float, hi: float, points: int, seeds: int, max_seeds: int, rounds: int) -> None:
    if not lo < hi:
        raise ValueError(f"the range must have lo < hi, got [{lo}, {hi}]")
    if points < 3 or seeds < 2 or max_seeds < seeds or rounds < 1:
        raise ValueError("need points >= 3, seeds >= 2, max_seeds >= seeds and rounds >= 1")


def _evaluate_missing(
    evaluate: Evaluate, need: dict[float, int], values: dict[float, list[float]], first: dict[float, int], r: int
) -> None:
    """Ask for the seeds ``need`` gives a candidate beyond those it has; round ``r`` is the
    first of a candidate evaluated now for the first time."""
    ask = {x: k for x, k in need.items() if len(values.get(x, [])) < k}
    if ask:
        got = evaluate(ask)
        for x in ask:
            values[x] = list(got[x])
            first.setdefault(x, r)


def _bracket(xs: list[float], best: float, cands: list[Candidate]) -> tuple[float, float]:
    """The interval of the optimum: from the candidate below the lowest one not resolved as
    worse to the candidate above the highest (the best among them; the range's ends at most)."""
    open_ = [best, *(c.x for c in cands if not c.resolved)]
    i, j = xs.index(min(open_)), xs.index(max(open_))
    return xs[max(i - 1, 0)], xs[min(j + 1, len(xs) - 1)]


def _refined(values: dict[float, list[float]], left: float, right: float, points: int, integer: bool) -> list[float]:
    """``points`` candidates spread over [left, right], and those already evaluated there."""
    return [*_grid(left, right, points, integer), *(x for x in values if left <= x <= right)]


def frame(result: SearchResult, param: str, metric: str) -> pd.DataFrame:
    """The search as a tidy table: one row per candidate."""
    import pandas as pd

    rows = []
    for c in result.candidates:
        rows.append({"param": param, "metric": metric, "x": c.x, "n": c.n, "mean": c.mean, "ci95": c.ci95,
                     "diff_to_best": c.diff, "diff_ci95": c.diff_ci95, "resolved_worse": c.resolved,
                     "worse_by_at_least": c.worse_by, "first_round": c.round, "failed_runs": c.failed,
                     "best": c.x == result.best, "in_optimum_interval": result.lo <= c.x <= result.hi})  # fmt: skip
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The curve as a Markdown table: mean ± 95% CI, the paired difference to the best with its
    simultaneous interval, and how much worse than the best other a resolved candidate is at least."""
    lines = ["| x | n | mean ± 95% CI | difference to the best ± simultaneous 95% | |", "|---|---|---|---|---|"]
    for _, r in table.sort_values("x").iterrows():
        mark = "best" if r["best"] else "not resolved"
        if r["resolved_worse"]:
            by = r["worse_by_at_least"]
            mark = f"worse by ≥ {by:.2g}" if by > 0 else "worse (no value)"
        diff = "" if r["best"] else f"{r['diff_to_best']:+.3g} ± {r['diff_ci95']:.2g}"
        lines.append(f"| {r['x']:g} | {int(r['n'])} | {r['mean']:.4g} ± {r['ci95']:.2g} | {diff} | {mark} |")
    return "\n".join(lines)


def summary_line(result: SearchResult, param: str, metric: str) -> str:
    b = result.best_candidate
    sense = "maximum" if result.maximise else "minimum"
    open_ = sum(not c.resolved for c in result.candidates)
    return (
        f"{metric} {sense} at {param} = {result.best:g} ({b.mean:.4g} ± {b.ci95:.2g}, n = {b.n}); "
        f"interval of the optimum: {param} in [{result.lo:g}, {result.hi:g}] ({open_} candidates not resolved); "
        f"{result.rounds} rounds, stopped: {result.stopped}"
    )
