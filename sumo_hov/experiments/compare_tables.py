"""The tables and the figure of ``sumo-hov compare``: every run's row, the tidy table of means,
95% intervals and paired differences per case and metric, its Markdown, and the bars.

The compared metrics, their labels and formats are the registry's
(:func:`sumo_hov.analysis.registry.compare_columns`); table and figure show the same numbers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sumo_hov.analysis.registry import compare_columns
from sumo_hov.analysis.tables import read_rows, write_frame
from sumo_hov.experiments.comparison import Comparison
from sumo_hov.files import write_text_atomic
from sumo_hov.model.params import ConfigError

if TYPE_CHECKING:
    import pandas as pd

RESULTS, TABLE, FIGURE = "results.parquet", "table.parquet", "compare"
COLUMNS = compare_columns()
"""The compared metrics: key, label, format of a mean over seeds (docs/BASELINES.md defines each)."""
GROUPS = {
    "main": ("", True),
    "totals": ("Totals over every vehicle due by T_max (censored by nothing; docs/BASELINES.md)", True),
    "balance": ("Vehicle balance at T_max (mean over the seeds): scheduled = arrived + running + removed + waiting",
                False),
}  # fmt: skip
"""The comparison's tables: title, whether its paired differences are shown."""
ALL_COLUMNS = tuple(column for group in GROUPS for column in compare_columns(group))
CHOSEN_ON = "trip_delay_s"
"""The metric the best T_v of the grid is chosen on."""
PANELS = (CHOSEN_ON, "a_tot", "d_tot", "merge_rate_per_s", "ramp_delay_s", "collisions")
"""The metrics of the figure's six panels."""
LOG_SCALE = {CHOSEN_ON: 0.01, "collisions": 1.0}
"""Panels on a symmetric log scale (sumo-hov's trip delay is ~0.01 s, SUMO's hundreds) and its linear range."""


def load_results(out: Path, specs: list[dict[str, Any]]) -> pd.DataFrame:
    """The rows of this comparison's runs, one per run (failed ones included)."""
    import pandas as pd

    ids = {s["row"]["run_id"] for s in specs}
    frame = pd.DataFrame([r for r in read_rows(out) if r["run_id"] in ids])
    order = {s["row"]["run_id"]: k for k, s in enumerate(specs)}
    frame["_order"] = frame["run_id"].map(order)
    return frame.sort_values("_order").drop(columns="_order").reset_index(drop=True)


def best_tv(results: pd.DataFrame, use_role: str) -> float:
    """T_v of the grid with the lowest mean trip delay over the runs of ``use_role`` (ties: the lower)."""
    hov = results[(results["kind"] == "hov") & (results["role"] == use_role) & (results["status"] == "done")]
    means = hov.groupby("t_v")[CHOSEN_ON].mean().sort_index().dropna()
    return float(means.idxmin()) if len(means) else math.nan


def interval(values: Iterable[float | None]) -> tuple[float, float, float, int]:
    """Mean, standard deviation, 95% t-interval half-width and count of finite values."""
    from scipy import stats

    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    n = v.size
    if n == 0:
        return math.nan, math.nan, math.nan, 0
    sd = float(v.std(ddof=1)) if n > 1 else math.nan
    half = float(stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)) if n > 1 else math.nan
    return float(v.mean()), sd, half, n


def summary_table(results: pd.DataFrame, reference: str) -> pd.DataFrame:
    """Tidy: one row per case and metric, with the mean, sd, 95% half-width over the evaluation
    seeds, and the paired difference to ``reference`` (same seed) with its 95% half-width."""
    import pandas as pd

    ev = results[(results["role"] == "evaluation") & (results["status"] == "done")]
    ref = ev[ev["case"] == reference].set_index("seed")
    rows = []
    for case, group in ev.groupby("case", sort=False):
        g = group.set_index("seed")
        for key, _, _ in ALL_COLUMNS:
            if key not in g:
                continue
            mean, sd, half, n = interval(pd.to_numeric(g[key], errors="coerce").tolist())
            paired = pd.to_numeric(g[key], errors="coerce") - pd.to_numeric(ref[key], errors="coerce")
            d_mean, _, d_half, d_n = interval(paired.dropna().tolist())
            rows.append({"case": case, "kind": g["kind"].iloc[0], "method": g["method"].iloc[0],
                         "t_v": g["t_v"].iloc[0], "metric": key, "n": n, "mean": mean, "sd": sd, "ci95": half,
                         "reference": reference, "diff_mean": d_mean, "diff_ci95": d_half,
                         "n_pairs": d_n})  # fmt: skip
    return pd.DataFrame(rows)


def cell(mean: float, half: float, fmt: str) -> str:
    if not math.isfinite(mean):
        return "n/a"
    return format(mean, fmt) + ("" if not math.isfinite(half) else f" ± {format(half, fmt)}")


def _rows(table: pd.DataFrame, columns: tuple, paired: bool, skip: str = "", best_case: str = "") -> list[str]:
    """One Markdown table: a row per case, its means (or paired differences) ± 95% half-widths."""
    value, half = ("diff_mean", "diff_ci95") if paired else ("mean", "ci95")
    lines = ["| case | " + " | ".join(label for _, label, _ in columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for case, group in table.groupby("case", sort=False):
        if case == skip:
            continue
        g = group.set_index("metric")
        name = f"**{case}** (best)" if case == best_case else case
        cells = [cell(g.loc[k, value], g.loc[k, half], fmt) if k in g.index else "n/a" for k, _, fmt in columns]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


def versions(results: pd.DataFrame) -> str:
    """The SUMO versions that made the runs (every row records its own)."""
    found = sorted({str(v) for v in results.get("sumo_version", []) if isinstance(v, str) and v})
    return ", ".join(found) or "not recorded"


def markdown(table: pd.DataFrame, comparison: Comparison, best: float, reference: str, sumo: str = "") -> str:
    """The tables (mean ± 95% half-width) and the paired differences to the reference case."""
    best_case = f"hov_tv{best:g}"
    biased = "the same seeds (optimistic)" if not comparison.select_seeds else f"{comparison.select_seeds} other seeds"
    chosen = f"{best:g} s (`{best_case}`), chosen on {biased}" if math.isfinite(best) else "none (no run finished)"
    lines = [f"{comparison.seeds} seeds x {comparison.base.run.duration:g} s, SUMO {sumo or 'version not recorded'}; "
             f"mean ± 95% half-width (Student t) over the seeds; best T_v of the grid = {chosen}."]  # fmt: skip
    for group, (title, paired) in GROUPS.items():
        columns = compare_columns(group)
        lines += ["", *([f"**{title}**", ""] if title else []), *_rows(table, columns, False, best_case=best_case)]
        if paired:
            lines += ["", f"Paired differences to `{reference}` (same seeds; mean ± 95% half-width):", "",
                      *_rows(table, columns, True, skip=reference)]  # fmt: skip
    return "\n".join(lines) + "\n"


def plot(table: pd.DataFrame, out: Path, best: float) -> list[Path]:
    """Bars with 95% intervals of six metrics, one bar per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = {key: label for key, label, _ in COLUMNS}
    cases = list(dict.fromkeys(table["case"]))
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    for ax, key in zip(axes.flat, PANELS, strict=True):
        sub = table[table["metric"] == key].set_index("case").reindex(cases)
        colors = ["tab:gray" if k == "sumo" else ("tab:red" if c == f"hov_tv{best:g}" else "tab:blue")
                  for c, k in zip(cases, sub["kind"], strict=True)]  # fmt: skip
        ax.bar(range(len(cases)), sub["mean"].fillna(0.0), yerr=sub["ci95"].fillna(0.0), color=colors, capsize=3)
        ax.set_xticks(range(len(cases)), cases, rotation=60, ha="right", fontsize=8)
        ax.set_title(labels[key])
        if key in LOG_SCALE and (sub["mean"] > 0).any():
            ax.set_yscale("symlog", linthresh=LOG_SCALE[key])
            ax.set_title(f"{labels[key]} (log above {LOG_SCALE[key]:g})")
    fig.suptitle("SUMO's own merging (grey) and sumo-hov (blue; best T_v red): mean and 95% interval")
    paths = [out / f"{FIGURE}.png", out / f"{FIGURE}.svg"]
    for path in paths:
        fig.savefig(path, dpi=120)
    plt.close(fig)
    return paths


def write_outputs(
    comparison: Comparison, out: Path, specs: list[dict[str, Any]]
) -> tuple[pd.DataFrame, str, pd.DataFrame]:
    """results.parquet/.csv (one row per run), table.parquet/.csv (tidy), table.md, the figure."""
    results = load_results(out, specs)
    if results.empty or not (results["status"] == "done").any():
        raise ConfigError(f"{out}: no finished run to compare")
    reference = f"hov_tv{comparison.base.model.t_v:g}"
    best = best_tv(results, "selection" if comparison.select_seeds else "evaluation")
    table = summary_table(results, reference)
    table["best"] = table["case"] == f"hov_tv{best:g}"
    for frame, name in ((results, RESULTS), (table, TABLE)):
        write_frame(frame, out / name)
    text = markdown(table, comparison, best, reference, versions(results))
    write_text_atomic(out / "table.md", text)
    plot(table, out, best)
    kept = results[(results["role"] == "evaluation") & (results["seed_index"] == 0)] if comparison.keep_runs else None
    if kept is not None:
        lines = [f"{case}\t{out / 'runs' / rid}" for case, rid in zip(kept["case"], kept["run_id"], strict=True)]
        write_text_atomic(out / "kept_runs.tsv", "case\trun_folder\n" + "\n".join(lines) + "\n")
    return table, text, results
