"""Tables of runs: one row file per run, a sweep's results (one row per run) and summary (mean,
sd and 95% confidence half-width per point), written atomically; the comparison and the
optimiser write their tables through :func:`write_frame` too."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sumo_hov.analysis.registry import keys
from sumo_hov.files import atomic_write, write_text_atomic

if TYPE_CHECKING:
    import pandas as pd

ROWS = "rows"
RESULTS = "results.parquet"
SUMMARY = "summary.parquet"
METRICS = keys("sweep")
"""Metrics kept as columns of the results table."""
CORRIDOR_METRICS = keys("corridor")
"""Further columns of a corridor sweep's results (sumo_hov.experiments.corridor_sweep)."""


def write_row(out: Path, row: dict[str, Any]) -> None:
    """One run's row file ``rows/<run_id>.json`` (NaN and inf as null), atomically."""
    folder = out / ROWS
    folder.mkdir(parents=True, exist_ok=True)
    write_text_atomic(folder / f"{row['run_id']}.json", json.dumps(clean_row(row), allow_nan=False) + "\n")


def clean_row(row: dict[str, Any]) -> dict[str, Any]:
    """The row with NaN and inf as None, so that it is valid JSON."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def read_rows(out: Path) -> list[dict[str, Any]]:
    """Every row file of ``out``, in the order of their names."""
    return [json.loads(p.read_text(encoding="utf-8")) for p in sorted((Path(out) / ROWS).glob("*.json"))]


def load_rows(out: Path) -> pd.DataFrame:
    """Every row file of ``out`` as a table."""
    import pandas as pd

    return pd.DataFrame(read_rows(out))


def write_tables(out: Path, run_ids: set[str], point_keys: list[str], csv: bool = False) -> pd.DataFrame:
    """Write results (one row per run) and summary (mean, 95% CI per point) atomically."""
    results = load_rows(out)
    results = results[results["run_id"].isin(run_ids)].sort_values(["point", "seed_index"]).reset_index(drop=True)
    summary = summarise(results, point_keys)
    for frame, name in ((results, RESULTS), (summary, SUMMARY)):
        write_frame(frame, out / name, csv=csv)
    return results


def write_frame(frame: pd.DataFrame, path: Path, csv: bool = True) -> None:
    """``frame`` as Parquet at ``path`` and, with ``csv``, as CSV beside it, each atomically."""
    atomic_write(path, frame.to_parquet)
    if csv:
        atomic_write(path.with_suffix(".csv"), lambda p: frame.to_csv(p, index=False))


def summarise(results: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Mean, standard deviation, count and 95% confidence half-width per grid point."""
    import pandas as pd
    from scipy import stats

    done = results[results["status"] == "done"]
    rows = []
    for values, group in done.groupby(keys, sort=True) if len(done) else ():
        values = values if isinstance(values, tuple) else (values,)
        row = dict(zip(keys, values, strict=True))
        row["n"] = len(group)
        for metric in (m for m in (*METRICS, *CORRIDOR_METRICS) if m in group):
            col = pd.to_numeric(group[metric], errors="coerce").dropna()
            n = len(col)
            mean = float(col.mean()) if n else math.nan
            sd = float(col.std(ddof=1)) if n > 1 else math.nan
            half = float(stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)) if n > 1 else math.nan
            row.update({f"{metric}": mean, f"{metric}_sd": sd, f"{metric}_ci95": half})
        rows.append(row)
    return pd.DataFrame(rows)


SWEEP_COPY = "sweep.toml"


PLAN = "plan.json"
"""Every run the sweep will have (id and point), written when it starts: `plot` and `report`
on a sweep that is still running or was stopped show what is done and list the rest."""
