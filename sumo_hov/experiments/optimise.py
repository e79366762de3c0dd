"""Choosing a parameter: a robust 1-D search on a seed-averaged metric, with common random
numbers across candidates (``sumo-hov optimise``; docs/OPTIMISE.md).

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

if TYPE_CHECKING:
    import numpy as np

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
    import numpy as np

    values = values[np.isfinite(values)]
    if len(values) == 0:
        return math.nan, math.nan
    if len(values) == 1:
        return float(values[0]), math.inf
    return float(values.mean()), _t95(len(values)) * float(values.std(ddof=1)) / math.sqrt(len(values))


def compare(values: dict[float, list[float]], maximise: bool = False, first_round: dict[float, int] | None = None):
    """The candidates' means, intervals and paired differences to the best; the best x."""
    import numpy as np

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
    import numpy as np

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
    if not lo < hi:
        raise ValueError(f"the range must have lo < hi, got [{lo}, {hi}]")
    if points < 3 or seeds < 2 or max_seeds < seeds or rounds < 1:
        raise ValueError("need points >= 3, seeds >= 2, max_seeds >= seeds and rounds >= 1")
    tol = tol if tol > 0 else (hi - lo) / 1000
    need: dict[float, int] = {x: seeds for x in _grid(lo, hi, points, integer)}
    values: dict[float, list[float]] = {}
    first: dict[float, int] = {}
    history = []
    n = seeds
    for r in range(1, rounds + 1):
        ask = {x: k for x, k in need.items() if len(values.get(x, [])) < k}
        if ask:
            got = evaluate(ask)
            for x in ask:
                values[x] = list(got[x])
                first.setdefault(x, r)
        best, cands = compare(values, maximise, first)
        xs = sorted(values)
        i = xs.index(best)
        # the best's neighbours, widened to every candidate not shown worse than it
        open_ = [c.x for c in cands if not c.resolved]
        left = min(xs[max(i - 1, 0)], *open_)
        right = max(xs[min(i + 1, len(xs) - 1)], *open_)
        resolved = [c for c in cands if c.resolved]
        history.append(f"round {r}: {len(values)} candidates, best {best:g} (n = {len(values[best])}), "
                       f"{len(resolved)} resolved as worse")  # fmt: skip
        if right - left <= 2 * tol or (integer and right - left <= 2):
            stopped = "the neighbours of the best are as close as the resolution allows"
            break
        if not resolved:
            if n >= max_seeds:
                stopped = f"no candidate differs from the best by more than the noise at {n} seeds"
                break
            n = min(2 * n, max_seeds)
            need = {x: n for x in values}
            continue
        if r == rounds:
            stopped = f"{rounds} rounds done"
            break
        n = min(2 * n, max_seeds)
        need = {x: n for x in [*_grid(left, right, points, integer), *(x for x in values if left <= x <= right)]}
    else:
        stopped = f"{rounds} rounds done"
    best, cands = compare(values, maximise, first)
    close = [c.x for c in cands if not c.resolved]
    return SearchResult(best, min(close), max(close), cands, r, stopped, maximise, history)


def frame(result: SearchResult, param: str, metric: str):
    """The search as a tidy table: one row per candidate."""
    import pandas as pd

    rows = []
    for c in result.candidates:
        rows.append({"param": param, "metric": metric, "x": c.x, "n": c.n, "mean": c.mean, "ci95": c.ci95,
                     "diff_to_best": c.diff, "diff_ci95": c.diff_ci95, "resolved_worse": c.resolved,
                     "first_round": c.round, "failed_runs": c.failed, "best": c.x == result.best,
                     "in_optimum_interval": result.lo <= c.x <= result.hi and not c.resolved})  # fmt: skip
    return pd.DataFrame(rows)


def markdown(table) -> str:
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


def plot(result: SearchResult, param: str, metric: str, stem) -> list:
    """The curve the search saw: mean ± 95% CI per candidate, the interval of the optimum shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    xs = [c.x for c in result.candidates]
    ax.axvspan(result.lo, result.hi, color="tab:green", alpha=0.12, label="not resolved from the best")
    ax.errorbar(xs, [c.mean for c in result.candidates], yerr=[min(c.ci95, 1e300) for c in result.candidates],
                marker="o", capsize=3, linestyle="-", label=f"{metric}, mean ± 95% CI")  # fmt: skip
    b = result.best_candidate
    ax.plot([b.x], [b.mean], marker="*", markersize=14, color="tab:red", linestyle="none", label=f"best {b.x:g}")
    ax.set_xlabel(param)
    ax.set_ylabel(metric)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{metric}: {'max' if result.maximise else 'min'} over {param} ({len(xs)} candidates)", fontsize=9)
    return _save(fig, stem)


# --- on SUMO: each ask is a sweep into one folder --------------------------------------------
def numeric_key(scenario, key: str) -> tuple[str, bool]:
    """The qualified key of a numeric scenario parameter, and whether it is an integer."""
    from sumo_hov.model.params import ConfigError
    from sumo_hov.scenario.config import resolve_key

    section, name = resolve_key(key)
    if name == "seed":
        raise ConfigError(f"--param {key}: the seed is not a parameter to optimise (seeds are the replicates)")
    value = getattr(getattr(scenario, section), name)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"--param {key}: not a numeric key ({type(value).__name__}); see sumo-hov keys")
    return f"{section}.{name}", isinstance(value, int)


def sweep_evaluator(scenario, key: str, metric: str, out, base_seed: int, run_sweep_kwargs: dict, log=print):
    """An :data:`Evaluate` that runs each ask as a sweep (grid over ``key``, the sweep's shared
    seeds) into ``out``: a run already there is reused, so the search is restartable and a
    candidate asked for more seeds runs only the new ones. A failed run's value is NaN."""
    import json
    from pathlib import Path

    from sumo_hov.analysis.tables import ROWS
    from sumo_hov.experiments.batch import run_sweep
    from sumo_hov.experiments.sweep import Sweep

    out = Path(out)

    def evaluate(need: dict[float, int]) -> dict[float, list[float]]:
        got: dict[float, list[float]] = {}
        for n in sorted(set(need.values())):
            xs = sorted(x for x, k in need.items() if k == n)
            grid_values = [int(x) if float(x).is_integer() and isinstance(_field(scenario, key), int) else x
                           for x in xs]  # fmt: skip
            sweep = Sweep(
                name=f"optimise-{key}", base=scenario, grid={key: grid_values}, seeds=n, base_seed=base_seed,
                source=f"# written by sumo-hov optimise\nbase_seed = {base_seed}\nseeds = {n}\n[grid]\n"
                       f"{key.split('.', 1)[1]} = {grid_values!r}\n",
            )  # fmt: skip
            counts = run_sweep(sweep, out, progress=False, **run_sweep_kwargs)
            log(f"  {key} = {', '.join(f'{x:g}' for x in xs)}: {n} seeds ({counts['ran']} run now, "
                f"{counts['kept']} kept, {counts['failed']} failed)")  # fmt: skip
            for run in sweep.runs():
                path = out / ROWS / f"{run.run_id}.json"
                row = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
                value = row.get(metric) if row.get("status") == "done" else None
                x = xs[grid_values.index(run.values[key])]
                got.setdefault(x, [math.nan] * n)[run.seed_index] = math.nan if value is None else float(value)
        return got

    return evaluate


def _field(scenario, key: str):
    section, name = key.split(".", 1)
    return getattr(getattr(scenario, section), name)


def over_combinations(items: list[str]) -> list[dict]:
    """``["v_max=33,38", "l_plat=3,5"]`` -> every combination as {qualified key: value};
    ``[{}]`` without any."""
    import itertools

    from sumo_hov.model.params import ConfigError
    from sumo_hov.scenario.config import parse_assignment, resolve_key

    axes = []
    for item in items:
        key, _, text = item.partition("=")
        if not text:
            raise ConfigError(f"--over {item[:60]!r}: expected KEY=V1,V2,...")
        section, name = resolve_key(key.strip())
        values = [parse_assignment(f"{section}.{name}={v.strip()}")[1] for v in text.split(",") if v.strip()]
        if not values or len(set(map(repr, values))) != len(values):
            raise ConfigError(f"--over {item[:60]!r}: expected distinct values V1,V2,...")
        if any(f"{section}.{name}" == a[0] for a in axes):
            raise ConfigError(f"--over: {section}.{name} given twice")
        axes.append((f"{section}.{name}", values))
    return [dict(zip([a[0] for a in axes], combo, strict=True)) for combo in itertools.product(*[a[1] for a in axes])]


def combo_name(combo: dict) -> str:
    """A folder name for one combination: ``v_max=33_l_plat=3``."""
    return "_".join(f"{k.split('.', 1)[1]}={v:.12g}" if isinstance(v, float) else f"{k.split('.', 1)[1]}={v}"
                    for k, v in combo.items())  # fmt: skip


def write(result: SearchResult, key: str, metric: str, folder) -> list:
    """The curve of one search as ``optimise_<metric>`` Parquet, CSV, PNG and SVG in ``folder``."""
    from sumo_hov.files import atomic_write

    table = frame(result, key, metric)
    stem = folder / f"optimise_{metric}"
    atomic_write(stem.with_suffix(".parquet"), table.to_parquet)
    atomic_write(stem.with_suffix(".csv"), lambda p: table.to_csv(p, index=False))
    return [stem.with_suffix(".parquet"), *plot(result, key, metric, stem)]


def chart_frame(chart: list[tuple[dict, SearchResult | None]], key: str, metric: str):
    """One row per combination: its values, the optimum, its interval and the metric there
    (NaN where the search failed: no run gave a value)."""
    import pandas as pd

    rows = []
    for combo, result in chart:
        if result is None:
            rows.append({**{k.split(".", 1)[1]: v for k, v in combo.items()}, "param": key, "metric": metric,
                         "best": math.nan, "lo": math.nan, "hi": math.nan, "mean": math.nan, "ci95": math.nan,
                         "n": 0, "rounds": 0, "stopped": "no run gave a value"})  # fmt: skip
            continue
        b = result.best_candidate
        rows.append({**{k.split(".", 1)[1]: v for k, v in combo.items()}, "param": key, "metric": metric,
                     "best": result.best, "lo": result.lo, "hi": result.hi, "mean": b.mean, "ci95": b.ci95,
                     "n": b.n, "rounds": result.rounds, "stopped": result.stopped})  # fmt: skip
    return pd.DataFrame(rows)


def write_chart(chart: list[tuple[dict, SearchResult | None]], key: str, metric: str, out) -> list:
    """The design chart as ``chart_<metric>`` Parquet, CSV, PNG and SVG (:func:`plot_chart`)."""
    from sumo_hov.files import atomic_write

    table = chart_frame(chart, key, metric)
    stem = out / f"chart_{metric}"
    atomic_write(stem.with_suffix(".parquet"), table.to_parquet)
    atomic_write(stem.with_suffix(".csv"), lambda p: table.to_csv(p, index=False))
    over = [k.split(".", 1)[1] for k in chart[0][0]]
    maximise = any(r is not None and r.maximise for _, r in chart)
    return [stem.with_suffix(".parquet"), *plot_chart(table, over, key, metric, stem, maximise)]


def plot_chart(table, over: list[str], key: str, metric: str, stem, maximise: bool = False) -> list:
    """The optimum of ``key`` (bars: the interval of the optimum) against the first --over key,
    one series per value of the second (dodged sideways so that equal optima stay visible)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, series = over[0], (over[1] if len(over) > 1 else None)
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    groups = list(table.groupby(series, sort=True)) if series else [(None, table)]
    span = float(table[x].max() - table[x].min()) or 1.0
    for k, (value, group) in enumerate(groups):
        group = group.sort_values(x)
        dodge = (k - (len(groups) - 1) / 2) * 0.02 * span
        yerr = [group["best"] - group["lo"], group["hi"] - group["best"]]
        ax.errorbar(group[x] + dodge, group["best"], yerr=yerr, marker="o", capsize=3,
                    label=f"{series} = {value:g}" if series else None)  # fmt: skip
    ax.set_xlabel(x)
    ax.set_ylabel(f"optimal {key.split('.', 1)[1]}")
    ax.set_title(f"{key.split('.', 1)[1]} {'maximising' if maximise else 'minimising'} {metric} "
                 "(bars: not resolved from the optimum)", fontsize=8)  # fmt: skip
    ax.grid(alpha=0.3)
    if series:
        ax.legend(fontsize=7)
    return _save(fig, stem)


def _save(fig, stem) -> list:
    """Write ``fig`` as ``stem``.png and .svg and close it; return the two paths."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    for path in paths:
        fig.savefig(path, dpi=130)
    plt.close(fig)
    return paths
