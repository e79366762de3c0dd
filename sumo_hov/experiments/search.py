"""A robust 1-D search on a seed-averaged metric, with common random numbers across
candidates (``sumo-hov optimise`` runs it on SUMO: :mod:`sumo_hov.experiments.optimise`;
docs/OPTIMISE.md).

The search (:func:`search`) is pure: it asks an ``evaluate`` callback for values of the
metric at candidates x and seed indices k, where seed k is the same demand for every x (the
sweep's seeds are shared by every grid point), so differences between candidates are paired
and far more precise than the values themselves.

Successive grid refinement:

1. Evaluate ``points`` candidates spread evenly over [lo, hi] with ``seeds`` seeds.
2. Find the best candidate by its mean. For each other candidate, take the paired
   difference to the best over their common seeds, with its 95% interval (Student's t).
   A candidate is *resolved* (worse than the best) when that interval lies wholly above 0.
3. Stop if the best's neighbours are closer than ``tol``, or if no candidate is resolved and
   the seeds are already ``max_seeds`` (the differences cannot be resolved), or after
   ``rounds`` rounds.
4. If no candidate is resolved, double the seeds of every candidate and repeat from step 2.
   Otherwise refine: place ``points`` candidates evenly between the best's two neighbours
   (widened to take in every candidate not resolved from the best, so no candidate is dropped
   before the data show it worse; those already there are reused), each with twice the seeds
   (at most ``max_seeds``), and repeat from step 2. The best is chosen among the candidates
   with the most seeds (means over the same demands).

The answer is the best candidate and the *interval of the optimum*: the range of the
evaluated candidates that are not resolved from the best (their differences are within
noise), with the metric's mean and 95% interval at each candidate.
"""

from __future__ import annotations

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
    resolved: bool
    """The difference's 95% interval lies wholly on the worse side: x is worse than the best."""
    round: int
    """The round in which x was first evaluated."""
    failed: int = 0
    """Seeds whose run gave no value (failed): left out of the mean, and of the choice of the best."""


@dataclass(frozen=True)
class SearchResult:
    best: float
    lo: float
    """Interval of the optimum: the smallest and largest candidate not resolved from the best."""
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


def _t95(n: int) -> float:
    from scipy import stats

    return float(stats.t.ppf(0.975, n - 1)) if n > 1 else math.inf


def _mean_ci(values: np.ndarray) -> tuple[float, float]:
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return math.nan, math.nan
    if len(values) == 1:
        return float(values[0]), math.inf
    return float(values.mean()), _t95(len(values)) * float(values.std(ddof=1)) / math.sqrt(len(values))


def compare(
    values: dict[float, list[float]], maximise: bool = False, first_round: dict[float, int] | None = None
) -> tuple[float, list[Candidate]]:
    """The candidates' means, intervals and paired differences to the best; the best x."""
    sign = -1.0 if maximise else 1.0
    arrays = {x: sign * np.asarray(v, dtype=float) for x, v in values.items()}
    means = {x: _mean_ci(a)[0] for x, a in arrays.items()}
    finite = [x for x in arrays if math.isfinite(means[x])]
    if not finite:
        raise SearchError("the metric is not finite at any candidate (every run failed or gave no value)")
    most = max(len(arrays[x]) for x in finite)  # means over the same seeds: the same demands
    top = [x for x in finite if len(arrays[x]) == most]
    common = np.all([np.isfinite(arrays[x]) for x in top], axis=0)  # seeds no top candidate failed
    if common.any():
        means_common = {x: float(arrays[x][common].mean()) for x in top}
        best = min(top, key=lambda x: (means_common[x], x))
    else:
        best = min(top, key=lambda x: (means[x], x))
    out = []
    for x, a in sorted(arrays.items()):
        mean, ci = _mean_ci(a)
        k = min(len(a), len(arrays[best]))
        d = a[:k] - arrays[best][:k]  # paired: seed i is the same demand at every x
        d = d[np.isfinite(d)]
        if x == best:
            diff, diff_ci, resolved = 0.0, 0.0, False
        else:
            diff, diff_ci = _mean_ci(d) if len(d) else (math.nan, math.nan)
            resolved = bool(len(d) > 1 and diff - diff_ci > 0) or not math.isfinite(mean)
        failed = int((~np.isfinite(a)).sum())
        first = (first_round or {}).get(x, 0)
        out.append(Candidate(x, len(a), sign * mean, ci, diff, diff_ci, resolved, first, failed))
    return best, out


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
        best, cands = compare(values, maximise, first)
        left, right = _bracket(sorted(values), best, cands)
        resolved = sum(c.resolved for c in cands)
        history.append(f"round {r}: {len(values)} candidates, best {best:g} (n = {len(values[best])}), "
                       f"{resolved} resolved as worse")  # fmt: skip
        if right - left <= 2 * tol or (integer and right - left <= 2):
            stopped = "the neighbours of the best are as close as the resolution allows"
            break
        if not resolved and n >= max_seeds:
            stopped = f"no candidate differs from the best by more than the noise at {n} seeds"
            break
        if resolved and r == rounds:
            break
        n = min(2 * n, max_seeds)  # step 4: more seeds everywhere, or a finer grid with more seeds
        need = {x: n for x in (_refined(values, left, right, points, integer) if resolved else values)}
    best, cands = compare(values, maximise, first)
    close = [c.x for c in cands if not c.resolved]
    return SearchResult(best, min(close), max(close), cands, r, stopped, maximise, history)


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
    """The best's two neighbours, widened to take in every candidate not shown worse than it."""
    i = xs.index(best)
    open_ = [c.x for c in cands if not c.resolved]
    return min(xs[max(i - 1, 0)], *open_), max(xs[min(i + 1, len(xs) - 1)], *open_)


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
                     "first_round": c.round, "failed_runs": c.failed, "best": c.x == result.best,
                     "in_optimum_interval": result.lo <= c.x <= result.hi and not c.resolved})  # fmt: skip
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    """The curve as a Markdown table: mean ± 95% CI and the paired difference to the best."""
    lines = ["| x | n | mean ± 95% CI | difference to the best ± 95% CI | |", "|---|---|---|---|---|"]
    for _, r in table.sort_values("x").iterrows():
        mark = "best" if r["best"] else "worse" if r["resolved_worse"] else "not resolved"
        diff = "" if r["best"] else f"{r['diff_to_best']:+.3g} ± {r['diff_ci95']:.2g}"
        lines.append(f"| {r['x']:g} | {int(r['n'])} | {r['mean']:.4g} ± {r['ci95']:.2g} | {diff} | {mark} |")
    return "\n".join(lines)


def summary_line(result: SearchResult, param: str, metric: str) -> str:
    b = result.best_candidate
    sense = "maximum" if result.maximise else "minimum"
    return (
        f"{metric} {sense} at {param} = {result.best:g} ({b.mean:.4g} ± {b.ci95:.2g}, n = {b.n}); "
        f"not resolved from it: {param} in [{result.lo:g}, {result.hi:g}]; {result.rounds} rounds, stopped: "
        f"{result.stopped}"
    )
