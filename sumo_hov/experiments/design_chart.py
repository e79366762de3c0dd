"""The outputs of ``sumo-hov optimise``: the curve one search saw (``optimise_<metric>``) and
the design chart of the optima over ``--over`` combinations (``chart_<metric>``), each as
Parquet, CSV, PNG and SVG."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from sumo_hov.analysis.tables import write_frame
from sumo_hov.experiments.search import SearchResult, frame

if TYPE_CHECKING:
    import pandas as pd


def plot(result: SearchResult, param: str, metric: str, stem: Path) -> list[Path]:
    """The curve the search saw: mean ± 95% CI per candidate, the interval of the optimum shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    xs = [c.x for c in result.candidates]
    ax.axvspan(result.lo, result.hi, color="tab:green", alpha=0.12, label="interval of the optimum (95%)")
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


def write(result: SearchResult, key: str, metric: str, folder: Path) -> list[Path]:
    """The curve of one search as ``optimise_<metric>`` Parquet, CSV, PNG and SVG in ``folder``."""
    stem = folder / f"optimise_{metric}"
    write_frame(frame(result, key, metric), stem.with_suffix(".parquet"))
    return [stem.with_suffix(".parquet"), *plot(result, key, metric, stem)]


def chart_frame(chart: list[tuple[dict, SearchResult | None]], key: str, metric: str) -> pd.DataFrame:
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


def write_chart(chart: list[tuple[dict, SearchResult | None]], key: str, metric: str, out: Path) -> list[Path]:
    """The design chart as ``chart_<metric>`` Parquet, CSV, PNG and SVG (:func:`plot_chart`)."""
    table = chart_frame(chart, key, metric)
    stem = out / f"chart_{metric}"
    write_frame(table, stem.with_suffix(".parquet"))
    over = [k.split(".", 1)[1] for k in chart[0][0]]
    maximise = any(r is not None and r.maximise for _, r in chart)
    return [stem.with_suffix(".parquet"), *plot_chart(table, over, key, metric, stem, maximise)]


def plot_chart(
    table: pd.DataFrame, over: list[str], key: str, metric: str, stem: Path, maximise: bool = False
) -> list[Path]:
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
                 "(bars: the interval of the optimum, 95%)", fontsize=8)  # fmt: skip
    ax.grid(alpha=0.3)
    if series:
        ax.legend(fontsize=7)
    return _save(fig, stem)


def _save(fig, stem: Path) -> list[Path]:
    """Write ``fig`` as ``stem``.png and .svg and close it; return the two paths."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    for path in paths:
        fig.savefig(path, dpi=130)
    plt.close(fig)
    return paths
