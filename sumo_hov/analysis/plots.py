"""The paper's figures from a sweep's summary table, with 95% confidence intervals over seeds.

- Fig. 3 (x = T_v): (a) t_ave, (b) a_tot (blue) and d_tot (red), (c) merge rate.
- Figs. 4 and 5 (x = v_max, one series per T_v: 0 blue, 2.5 red): (a) t_ave,
  (b) a_tot (solid) and d_tot (dashed).
- Imperfect communication (``figure = "comms"``): t_ave, d_tot, smallest gap, collisions and
  failed merges against the delay, one series per loss and T_v.
- Any other sweep: the same panels against its first grid key, one series per value of
  its second grid key.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from sumo_hov.analysis.drawing import plt
from sumo_hov.analysis.registry import METRICS, plot_label
from sumo_hov.analysis.tables import PLAN, RESULTS, ROWS, SUMMARY, SWEEP_COPY, load_rows, summarise
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import flatten, resolve_key

SERIES_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown")


def _errorbar(ax, frame: pd.DataFrame, x: str, metric: str, **style) -> None:
    frame = frame.sort_values(x)
    ax.errorbar(frame[x], frame[metric], yerr=frame[f"{metric}_ci95"].fillna(0.0), capsize=3, marker="o", **style)


def _series(summary: pd.DataFrame, key: str | None):
    if key is None:
        yield None, summary
        return
    yield from summary.groupby(key, sort=True)


def plot_summary(
    summary: pd.DataFrame, grid_keys: list[str], folder: Path, figure: str = "", note: str = ""
) -> list[Path]:
    """Draw the figure of a sweep into ``folder`` as PNG and SVG; return the files."""
    x = "t_v" if figure == "fig3" else "v_max" if figure in ("fig4", "fig5") else grid_keys[0]
    others = [k for k in grid_keys if k != x]
    series = others[0] if others else None
    panels = [("t_ave_s",), ("a_tot", "d_tot")]
    if x == "t_v" or figure not in ("fig4", "fig5"):
        panels.append(("merge_rate_per_s",))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 4.0), squeeze=False)
    for ax, metrics, letter in zip(axes[0], panels, "abc", strict=False):
        for i, (value, group) in enumerate(_series(summary, series)):
            colour = SERIES_COLOURS[i % len(SERIES_COLOURS)]
            for metric in metrics:
                if len(metrics) == 2 and series is None:
                    colour = "tab:blue" if metric == "a_tot" else "tab:red"
                label = metric.replace("_s", "").replace("_per", "")
                if series is not None:
                    label = f"{label}, {series} = {_cell(value)}"
                linestyle = "--" if metric == "d_tot" and series is not None else "-"
                _errorbar(ax, group, x, metric, color=colour, linestyle=linestyle, label=label)
        ax.set_xlabel(plot_label(x))
        ax.set_ylabel(plot_label(metrics[0]))
        ax.set_title(f"({letter})")
        ax.grid(alpha=0.3)
        if len(metrics) > 1 or series is not None:
            ax.legend(fontsize=7)
    title = {"fig3": "Fig. 3", "fig4": "Fig. 4", "fig5": "Fig. 5"}.get(figure, "sweep")
    fig.suptitle(f"{title} — mean and 95% CI over seeds{note}", fontsize=10)
    fig.tight_layout()
    folder.mkdir(parents=True, exist_ok=True)
    stem = figure or "sweep"
    paths = [folder / f"{stem}.png", folder / f"{stem}.svg"]
    for path in paths:
        fig.savefig(path, dpi=130)
    plt.close(fig)
    return paths


@dataclass(frozen=True)
class SweepFolder:
    """What a sweep folder holds: the tables of its finished runs, its sweep file, the columns
    that identify a point, and the runs not (yet) done."""

    summary: pd.DataFrame
    results: pd.DataFrame
    sweep: dict
    keys: list[str]
    planned: int
    """Runs the sweep will have (0: unknown, a folder written before plan.json existed)."""
    missing: pd.DataFrame
    """Per point with runs not done: its keys, ``done`` and ``planned`` seeds."""

    def partial_note(self) -> str:
        """One line saying what is not done yet, or "" for a complete sweep."""
        if self.missing.empty:
            return ""
        done = int((self.results["status"] == "done").sum())
        points = []
        for _, row in self.missing.head(6).iterrows():
            where = ", ".join(f"{k}={_cell(row[k])}" for k in self.keys)
            points.append(f"{where or 'the point'}: {int(row['done'])} of {int(row['planned'])}")
        more = f" and {len(self.missing) - 6} more points" if len(self.missing) > 6 else ""
        return f"partial sweep: {done} of {self.planned} runs done; not done: {'; '.join(points)}{more}"


def _cell(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def load_sweep_folder(folder: Path) -> SweepFolder:
    """The tables and the sweep file of a sweep folder, finished or not; a ConfigError (exit
    2, one line) for a folder that is not one, is damaged, or has no finished run.

    A folder with ``plan.json`` is read from its row files (each run's, written when it ends),
    so a sweep that is still running or was stopped shows what is done; an older folder from
    its tables."""
    folder = Path(folder)
    if not (folder / SWEEP_COPY).is_file():
        raise ConfigError(f"{folder}: no {SWEEP_COPY} here (run sumo-hov sweep into it first)")
    try:
        sweep = tomllib.loads((folder / SWEEP_COPY).read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{folder / SWEEP_COPY}: damaged ({type(err).__name__})") from None
    if (folder / PLAN).is_file():
        summary, results, keys, planned, missing = _from_rows(folder, folder / PLAN, folder / ROWS)
    else:
        summary, results = _read_tables(folder, (SUMMARY, RESULTS))
        grid = sweep.get("grid", {})
        keys = []
        for key in flatten(grid) if isinstance(grid, dict) else {}:
            try:
                keys.append(resolve_key(key)[1])
            except ConfigError:
                keys.append(key)
        planned, missing = 0, pd.DataFrame()
    needed = {"status", *keys}
    if len(results) and not needed <= set(results):
        where = folder / (ROWS if (folder / PLAN).is_file() else RESULTS)
        lacking = ", ".join(sorted(needed - set(results))[:4])
        raise ConfigError(f"{where}: damaged (no {lacking}); run the sweep again to rewrite it")
    done = results[results["status"] == "done"] if "status" in results else results.iloc[:0]
    if done.empty or any(k not in summary for k in keys):
        raise ConfigError(f"{folder}: no finished run ({len(results)} failed or missing): nothing to show")
    return SweepFolder(summary, results, sweep, keys, planned, missing)


def _read_tables(folder: Path, names: tuple[str, ...]) -> list[pd.DataFrame]:
    tables = []
    for name in names:
        if not (folder / name).is_file():
            raise ConfigError(f"{folder}: no {name} here (run sumo-hov sweep into it first)")
        try:
            tables.append(pd.read_parquet(folder / name))
        except Exception as err:  # noqa: BLE001 - pyarrow raises several types for a damaged file
            raise ConfigError(
                f"{folder / name}: damaged ({type(err).__name__}); run the sweep again to rewrite it"
            ) from None
    return tables


def _from_rows(folder: Path, plan_file: Path, rows: Path):
    """Results and summary of the planned runs that have a row, and the points still missing."""
    try:
        plan = json.loads(plan_file.read_text(encoding="utf-8"))
        keys, runs = list(plan["keys"]), pd.DataFrame(plan["runs"])
        if runs.empty or not {"run_id", *keys} <= set(runs):
            raise ValueError("no runs")
    except (ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{plan_file}: damaged ({type(err).__name__})") from None
    try:
        results = load_rows(folder) if rows.is_dir() else pd.DataFrame()
    except (ValueError, UnicodeDecodeError) as err:
        raise ConfigError(f"{rows}: a damaged row file ({type(err).__name__})") from None
    if results.empty or "run_id" not in results:
        results = pd.DataFrame(columns=["run_id", "status", "point", "seed_index", *keys])
    results = results[results["run_id"].isin(set(runs["run_id"]))]
    if not {"status", "point", "seed_index", *keys} <= set(results):
        return pd.DataFrame(), results, keys, len(runs), runs.iloc[:0]  # refused by the caller
    results = results.sort_values(["point", "seed_index"]).reset_index(drop=True)
    summary = summarise(results, keys) if len(results) else pd.DataFrame()
    done_ids = set(results.loc[results["status"] == "done", "run_id"])
    runs["done"] = runs["run_id"].isin(done_ids)
    per_point = runs.groupby(keys, sort=True, dropna=False)["done"].agg(["sum", "size"]).reset_index()
    per_point = per_point.rename(columns={"sum": "done", "size": "planned"})
    missing = per_point[per_point["done"] < per_point["planned"]].reset_index(drop=True)
    return summary, results, keys, len(runs), missing


COMMS_PANELS = ("t_ave_s", "d_tot", "min_gap_m", "collisions", "failed_merges")


def plot_comms(summary: pd.DataFrame, folder: Path, note: str = "") -> list[Path]:
    """The imperfect-communication figure (scenarios/comms.toml): each panel a metric against
    comms.delay, one colour per comms.loss, solid T_v = 2.5 s and dashed T_v = 0."""
    fig, axes = plt.subplots(1, len(COMMS_PANELS), figsize=(3.6 * len(COMMS_PANELS), 3.6), squeeze=False)
    losses = sorted(summary["loss"].unique())
    for ax, metric in zip(axes[0], COMMS_PANELS, strict=True):
        for (t_v, loss), group in summary.groupby(["t_v", "loss"], sort=True):
            colour = SERIES_COLOURS[losses.index(loss) % len(SERIES_COLOURS)]
            _errorbar(ax, group, "delay", metric, color=colour, linestyle="-" if t_v > 0 else "--",
                      label=f"T_v {t_v:g} s, loss {loss:.0%}")  # fmt: skip
        ax.set_xlabel("delay [s]")
        ax.set_ylabel(plot_label(metric))
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=6)
    fig.suptitle(f"Imperfect communication — mean and 95% CI over seeds{note}", fontsize=10)
    fig.tight_layout()
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "comms.png", folder / "comms.svg"]
    for path in paths:
        fig.savefig(path, dpi=130)
    plt.close(fig)
    return paths


def plot_sweep_folder(folder: Path) -> list[Path]:
    """Draw the figure of the sweep results in ``folder`` (written by ``sumo-hov sweep``);
    of a partial sweep, what is done (the title says so; the rest is listed by the CLI)."""
    folder = Path(folder)
    sf = load_sweep_folder(folder)
    done = sf.results[sf.results["status"] == "done"]
    seeds = int(sf.summary["n"].max()) if len(sf.summary) else 0
    t_max = sorted(done["duration"].unique().tolist()) if len(done) and "duration" in done else []
    note = f"; {seeds} seeds x T_max {', '.join(f'{t:g}' for t in t_max)} s"
    if not sf.missing.empty:
        note += f"; PARTIAL: {len(done)} of {sf.planned} runs"
    if sf.sweep.get("figure") == "comms":
        return plot_comms(sf.summary, folder / "figures", note)
    return plot_summary(sf.summary, sf.keys, folder / "figures", sf.sweep.get("figure", ""), note)


REPORT_METRICS = tuple((m.key, m.short, ".1f" if m.fmt == "d" else m.fmt) for m in METRICS if m.report)
"""The report's columns (sumo_hov.analysis.registry); counts are means over seeds."""


def summary_markdown(folder: Path) -> str:
    """The summary of a sweep folder as a Markdown table: mean ± 95% CI per point."""
    sf = load_sweep_folder(Path(folder))
    summary, keys = sf.summary, sf.keys
    head = [*keys, "n", *(label for _, label, _ in REPORT_METRICS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, row in summary.sort_values(keys).iterrows():
        cells = [_cell(row[k]) for k in keys] + [f"{int(row['n'])}"]
        for metric, _, fmt in REPORT_METRICS:
            mean, half = row.get(metric), row.get(f"{metric}_ci95")
            text = "n/a" if pd.isna(mean) else format(mean, fmt)
            if not pd.isna(mean) and not pd.isna(half) and half > 0:
                text += f" ± {format(half, fmt)}"
            cells.append(text)
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Mean ± 95% half-width (Student t) over the seeds; counts are means per run."]
    note = sf.partial_note()
    return "\n".join(lines) + "\n" + (f"\n_{note}_\n" if note else "")
