"""``sumo-hov compare --ramp-demands``: the comparison at matched ramp demands, from light
traffic to beyond capacity (docs/BASELINES.md).

One comparison per ramp demand (its own folder ``ramp<veh_per_h>/``, restartable as any
comparison), every case on the same seeds at every demand, and one table across the demands:
per case and demand the total delay over every vehicle due by T_max (the mainline and the ramp,
waiting and unfinished vehicles included; :mod:`sumo_hov.experiments.delay_totals`), the
acceleration integrals as totals, the merges, the runs with a collision and the vehicles still
waiting at T_max, each a mean ± 95% half-width over the seeds.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sumo_hov.experiments.compare import run_comparison
from sumo_hov.experiments.compare_tables import cell, interval, versions
from sumo_hov.experiments.comparison import Comparison
from sumo_hov.files import write_text_atomic
from sumo_hov.model.params import ConfigError

if TYPE_CHECKING:
    import pandas as pd

COLUMNS = (
    ("total_delay_veh_s", "total delay [veh s]", ".0f"),
    ("main_delay_veh_s", "mainline [veh s]", ".0f"),
    ("ramp_delay_veh_s", "ramp [veh s]", ".0f"),
    ("merges", "merges", ".1f"),
    ("acc_sq", "Σθ(a)a²Δt [m²/s³]", ".0f"),
    ("dec_sq", "Σθ(−a)a²Δt [m²/s³]", ".0f"),
    ("ramp_waiting", "ramp waiting", ".1f"),
    ("main_waiting", "mainline waiting", ".1f"),
    ("collided", "runs with a collision", ".0f"),
)
"""The columns of the table across demands: key, label, format."""
FOLDER = "ramp{:g}"


def demand_comparisons(comparison: Comparison, demands: tuple[float, ...]) -> list[tuple[float, Comparison]]:
    """One comparison per ramp demand [veh/h], each a finite demand (0 would be the unlimited queue)."""
    if not demands or any(d <= 0 for d in demands):
        raise ConfigError(f"--ramp-demands: expected ramp demands > 0 veh/h, got {list(demands)}")
    return [(d, dataclasses.replace(comparison, base=comparison.base.with_values({"demand.ramp_veh_per_h": d})))
            for d in sorted(set(demands))]  # fmt: skip


def across(results: list[tuple[float, pd.DataFrame]]) -> pd.DataFrame:
    """Tidy: one row per demand, case and column (mean, 95% half-width, n) over the evaluation seeds."""
    import pandas as pd

    rows = []
    for demand, frame in results:
        ev = frame[(frame["role"] == "evaluation") & (frame["status"] == "done")].copy()
        ev["collided"] = (pd.to_numeric(ev["collisions"], errors="coerce") > 0).astype(int)
        for case, group in ev.groupby("case", sort=False):
            for key, _, _ in COLUMNS:
                values = pd.to_numeric(group[key], errors="coerce").tolist()
                mean, _, half, n = interval(values)
                if key == "collided":
                    mean, half = float(sum(values)), float("nan")
                rows.append({"ramp_veh_per_h": demand, "case": case, "metric": key, "mean": mean, "ci95": half, "n": n})
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, comparison: Comparison, sumo: str, best: dict[float, str]) -> str:
    """One table: a row per demand and case."""
    labels = " | ".join(label for _, label, _ in COLUMNS)
    chosen = f"{comparison.select_seeds} other seeds" if comparison.select_seeds else "the same seeds (optimistic)"
    lines = [f"{comparison.seeds} paired seeds x {comparison.base.run.duration:g} s per case and demand, SUMO {sumo}; "
             "mean ± 95% half-width (Student t) over the seeds; runs with a collision counted over the seeds; "
             f"**best**: the T_v of the grid with the lowest mean trip delay on {chosen}.",
             "", f"| ramp [veh/h] | case | {labels} |", "|---" * (len(COLUMNS) + 2) + "|"]  # fmt: skip
    for (demand, case), group in table.groupby(["ramp_veh_per_h", "case"], sort=False):
        g = group.set_index("metric")
        name = f"**{case}** (best)" if best.get(demand) == case else case
        cells = [cell(g.loc[k, "mean"], g.loc[k, "ci95"], fmt) for k, _, fmt in COLUMNS]
        lines.append(f"| {demand:g} | {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(table: pd.DataFrame, out: Path) -> list[Path]:
    """Total delay per hour of T_max against the ramp demand, one line per case (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    for ax, key in zip(axes, ("total_delay_veh_s", "merges"), strict=True):
        sub = table[table["metric"] == key]
        for case, group in sub.groupby("case", sort=False):
            style = "-o" if case.startswith("hov") else ("--s" if case.endswith("_otr") else ":^")
            ax.errorbar(group["ramp_veh_per_h"], group["mean"], yerr=group["ci95"].fillna(0.0), fmt=style,
                        capsize=3, label=case, markersize=4)  # fmt: skip
        ax.set_xlabel("ramp demand [veh/h]")
        ax.set_ylabel(dict((k, label) for k, label, _ in COLUMNS)[key])
        if key == "total_delay_veh_s":
            ax.set_yscale("log")
    axes[1].legend(fontsize=7, ncol=2)
    fig.suptitle("SUMO's own merging (dashed: overtaking on the right allowed) and sumo-hov at matched ramp demands")
    paths = [out / "demands.png", out / "demands.svg"]
    for path in paths:
        fig.savefig(path, dpi=120)
    plt.close(fig)
    return paths


def run_demands(comparison: Comparison, demands: tuple[float, ...], out: Path, **executor: Any) -> tuple[str, Any]:
    """Run the comparison at every demand into ``out/ramp<d>/``; write ``demands.csv``, ``.md``, the
    figure; return the Markdown and the tidy table."""
    out = Path(out)
    results, best = [], {}
    for demand, sub in demand_comparisons(comparison, demands):
        table, _, frame = run_comparison(sub, out / FOLDER.format(demand), **executor)
        chosen = table.loc[table["best"], "case"]
        best[demand] = chosen.iloc[0] if len(chosen) else ""
        results.append((demand, frame))
    table = across(results)
    import pandas as pd

    sumo = versions(pd.concat([frame for _, frame in results], ignore_index=True))
    text = markdown(table, comparison, sumo, best)
    table.to_csv(out / "demands.csv", index=False)
    write_text_atomic(out / "demands.md", text)
    plot(table, out)
    return text, table
