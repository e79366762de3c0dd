"""Sweeps: a grid of scenario values x seeds, one process per run, restartable, tidy results.

A sweep file (TOML) names a base scenario, a grid and the seeds::

    figure = "fig3"                      # optional: which paper figure `plot` draws
    base = "paper_lplat5_nplat6.toml"    # relative to the sweep file; "default" = embedded
    seeds = 25                           # replicates per grid point
    base_seed = 2024                     # the seeds are derived from it (recorded per run)
    [set]                                # optional fixed overrides of the base
    duration = 20000.0
    [grid]                               # every combination is a point
    t_v = [0.0, 0.5, 1.0]
    [variants]                           # optional: named sets of overrides, each crossed
    default = {}                         # with the grid (a "variant" column in the tables)
    printed_eq14 = { eq14_with_d = false }
    [quick]                              # optional overrides for `reproduce --quick`
    seeds = 2
    duration = 1000.0

Every run writes one row file ``rows/<run_id>.json`` atomically when it ends (done or
failed), so a sweep that is killed and started again runs only the runs without a row.
The run id is a hash of the run's resolved scenario, so a changed sweep file never
reuses a row of another configuration. Each run is its own process (libsumo holds one
simulation per process): a local pool of child processes or, with Dask, tasks that
start the same child process on the workers.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sumo_hov.config import ConfigError, Scenario, load_scenario, resolve_key
from sumo_hov.registry import keys

ROWS = "rows"
RESULTS = "results.parquet"
SUMMARY = "summary.parquet"
SWEEP_COPY = "sweep.toml"
METRICS = keys("sweep")
"""Metrics kept as columns of the results table."""

SWEEP_KEYS = {"figure", "base", "seeds", "base_seed", "set", "grid", "variants", "quick", "timeout_s"}
VARIANT = "variant"
"""Column naming a run's variant in sweeps with a [variants] table."""
BULKY = ("tripinfo.xml", "hov.rou.xml", "collisions.xml")
"""Run files deleted after the metrics are read unless the sweep keeps files."""


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: base scenario, fixed values, grid, seeds."""

    name: str
    base: Scenario
    grid: dict[str, list[Any]]
    seeds: int = 1
    base_seed: int = 1
    figure: str = ""
    fixed: dict[str, Any] = field(default_factory=dict)
    quick: dict[str, Any] = field(default_factory=dict)
    timeout_s: float = 0.0
    """Per-run time limit [s]; 0 = 20 x the expected run time, at least 10 minutes."""
    source: str = ""
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Named sets of overrides, each crossed with the grid; empty: one unnamed variant."""

    def points(self) -> list[dict[str, Any]]:
        """Every combination of grid values, in file order."""
        keys = list(self.grid)
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*self.grid.values())]

    def labelled_points(self) -> list[tuple[str, dict[str, Any]]]:
        """(variant, values) of every run point: the grid crossed with the variants."""
        if not self.variants:
            return [("", point) for point in self.points()]
        return [(name, {**point, **over}) for point in self.points() for name, over in self.variants.items()]

    def table_keys(self) -> list[str]:
        """The columns that identify a point in the tables."""
        return list(self.grid) + ([VARIANT] if self.variants else [])

    def seed_list(self) -> list[int]:
        """The run seeds: derived from base_seed, the same for every point (common random numbers)."""
        return derive_seeds(self.base_seed, self.seeds)

    def with_quick(self) -> Sweep:
        """The sweep with its [quick] overrides (fewer seeds, shorter runs)."""
        quick = dict(self.quick)
        seeds = quick.pop("seeds", self.seeds)
        grid = {k: quick.pop(k) for k in list(quick) if k in self.grid}
        return dataclasses.replace(
            self, seeds=seeds, grid={**self.grid, **grid}, fixed={**self.fixed, **quick}, quick={}
        )

    def runs(self) -> list[RunSpec]:
        """Every (point, seed) run, with its resolved scenario and stable id."""
        out = []
        base = self.base.with_values(self.fixed)
        for p_index, (variant, point) in enumerate(self.labelled_points()):
            for s_index, seed in enumerate(self.seed_list()):
                scenario = base.with_values({**point, "run.seed": seed})
                out.append(RunSpec(run_id(scenario), p_index, s_index, seed, point, scenario, variant))
        return out


@dataclass(frozen=True)
class RunSpec:
    run_id: str
    point: int
    seed_index: int
    seed: int
    values: dict[str, Any]
    scenario: Scenario
    variant: str = ""


def derive_seeds(base_seed: int, n: int) -> list[int]:
    """n run seeds derived deterministically from base_seed (31-bit, distinct)."""
    state = np.random.SeedSequence(base_seed).generate_state(n + 8, dtype=np.uint32) >> 1
    seeds = list(dict.fromkeys(int(s) for s in state))[:n]
    return seeds


def run_id(scenario: Scenario) -> str:
    """A stable id of a run: the hash of its resolved scenario."""
    text = json.dumps(scenario.to_dict(), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _check_grid(grid: Any, where: str) -> dict[str, list[Any]]:
    if not isinstance(grid, dict) or not grid:
        raise ConfigError(f"{where}: [grid] must be a table with at least one key")
    for key, values in grid.items():
        try:
            resolve_key(key)
        except ConfigError as err:
            raise ConfigError(f"{where}: grid.{err}") from None
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}: grid.{key}: expected a non-empty list of values")
    return grid


def _check_variants(variants: Any, grid: dict[str, list[Any]], where: str) -> dict[str, dict[str, Any]]:
    if not isinstance(variants, dict) or not all(isinstance(v, dict) for v in variants.values()):
        raise ConfigError(f"{where}: [variants] must be a table of tables (name = {{ key = value }})")
    grid_keys = {resolve_key(k) for k in grid}
    for name, over in variants.items():
        for key in over:
            try:
                resolved = resolve_key(key)
            except ConfigError as err:
                raise ConfigError(f"{where}: variants.{name}.{err}") from None
            if resolved in grid_keys:
                raise ConfigError(f"{where}: variants.{name}.{key}: also a grid key")
    return variants


def _check_distinct(runs: list[RunSpec]) -> None:
    """Two points of a sweep must not be the same scenario (they would share a run folder)."""
    seen: dict[str, RunSpec] = {}
    for run in runs:
        other = seen.setdefault(run.run_id, run)
        if other is not run:

            def label(r: RunSpec) -> str:
                return ", ".join(f"{k} = {v!r}" for k, v in r.values.items()) + (f" ({r.variant})" if r.variant else "")

            raise ConfigError(f"points {label(other)} and {label(run)} are the same scenario")


def load_sweep(path: str | Path) -> Sweep:
    """Load and validate a sweep file; every run's scenario is validated up front."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a sweep file") from None
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    unknown = set(data) - SWEEP_KEYS
    if unknown:
        raise ConfigError(
            f"{path}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(SWEEP_KEYS))})"
        )
    base_name = data.get("base", "default")
    if not isinstance(base_name, str):
        raise ConfigError(f'{path}: base: expected a file name or "default"')
    base = Scenario() if base_name == "default" else load_scenario(path.parent / base_name)
    seeds, base_seed = data.get("seeds", 1), data.get("base_seed", 1)
    for key, value in (("seeds", seeds), ("base_seed", base_seed)):
        if not isinstance(value, int) or isinstance(value, bool) or value < (1 if key == "seeds" else 0):
            raise ConfigError(f"{path}: {key}: expected a whole number >= {1 if key == 'seeds' else 0}, got {value!r}")
    timeout = data.get("timeout_s", 0.0)
    if not isinstance(timeout, int | float) or isinstance(timeout, bool) or timeout < 0:
        raise ConfigError(f"{path}: timeout_s: expected a number >= 0, got {timeout!r}")
    fixed = data.get("set", {})
    quick = data.get("quick", {})
    for name, table in (("set", fixed), ("quick", quick)):
        if not isinstance(table, dict):
            raise ConfigError(f"{path}: [{name}] must be a table")
    grid = _check_grid(data.get("grid"), str(path))
    variants = _check_variants(data.get("variants", {}), grid, str(path))
    figure = str(data.get("figure", ""))
    source = path.read_text(encoding="utf-8")
    sweep = Sweep(path.stem, base, grid, seeds, base_seed, figure, fixed, quick, float(timeout), source, variants)
    try:
        runs = sweep.runs()  # validates every combination
        _check_distinct(runs)
        if quick:
            quick_values = {k: v for k, v in quick.items() if k != "seeds" and k not in sweep.grid}
            sweep.base.with_values({**fixed, **quick_values})
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    return sweep


# --- one run in its own process ------------------------------------------------------------
def run_in_subprocess(spec: dict[str, Any], timeout_s: float) -> dict[str, Any]:
    """Run one sweep run in a fresh Python process; return its row (failed rows included)."""
    started = time.perf_counter()
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(spec, fh)
        spec_path = fh.name
    row_path = spec_path + ".row"
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "sumo_hov.worker", spec_path, row_path],
            capture_output=True, text=True, timeout=timeout_s,
        )  # fmt: skip
        if os.path.exists(row_path):
            with open(row_path, encoding="utf-8") as fh:
                return json.load(fh)
        error = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or [f"exit code {proc.returncode}"]
        return failed_row(spec, f"worker died: {error[0]}", time.perf_counter() - started)
    except subprocess.TimeoutExpired:
        return failed_row(spec, f"time limit of {timeout_s:.0f} s exceeded", time.perf_counter() - started)
    finally:
        for p in (spec_path, row_path):
            if os.path.exists(p):
                os.unlink(p)


def failed_row(spec: dict[str, Any], error: str, wall: float) -> dict[str, Any]:
    return {**spec["row"], "status": "failed", "error": error, "wall_time_s": wall}


def make_row(spec: dict[str, Any], result: dict[str, Any]) -> dict[str, Any]:
    row = dict(spec["row"])
    row.update({k: result.get(k) for k in METRICS})
    row.update(status="done", error="", wall_time_s=result.get("wall_time_s"), backend=result.get("backend"))
    return row


def _spec(run: RunSpec, out: Path, keep_files: bool) -> dict[str, Any]:
    params = {name: value for name, value in flat_params(run.scenario).items()}
    row = {"run_id": run.run_id, "point": run.point, "seed_index": run.seed_index, "seed": run.seed, **params}
    if run.variant:
        row[VARIANT] = run.variant
    return {
        "scenario": run.scenario.to_dict(),
        "out": str(out / "runs" / run.run_id),
        "keep_files": keep_files,
        "row": row,
    }


def flat_params(scenario: Scenario) -> dict[str, Any]:
    """Every scenario value under its bare key (all bare keys are unique)."""
    return {key.split(".", 1)[1]: value for key, value in scenario.flat().items()}


# --- executors ---------------------------------------------------------------------------
def _local_executor(jobs: int) -> Callable[[list[dict], float], Iterable[dict]]:
    from concurrent.futures import ThreadPoolExecutor, as_completed

    def execute(specs: list[dict], timeout_s: float) -> Iterable[dict]:
        # threads only wait for the child processes, one per run
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run_in_subprocess, spec, timeout_s) for spec in specs]
            try:
                for fut in as_completed(futures):
                    yield fut.result()
            finally:
                for fut in futures:
                    fut.cancel()

    return execute


def _dask_executor(address: str | None) -> Callable[[list[dict], float], Iterable[dict]]:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ConfigError('--dask needs Dask: pip install "sumo-hov[dask]"') from None

    def execute(specs: list[dict], timeout_s: float) -> Iterable[dict]:
        cluster = None
        if address is None:
            cluster = LocalCluster(n_workers=max(2, min(os.cpu_count() or 2, len(specs))), threads_per_worker=1,
                                   processes=True, dashboard_address=None)  # fmt: skip
        client = Client(cluster if cluster is not None else address)
        try:
            futures = [client.submit(run_in_subprocess, spec, timeout_s, pure=False) for spec in specs]
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    return execute


# --- the sweep -----------------------------------------------------------------------------
def pending(sweep: Sweep, out: Path, retry_failed: bool = False) -> tuple[list[RunSpec], int]:
    """The runs still to do, and how many are already recorded."""
    done = {p.stem: p for p in (out / ROWS).glob("*.json")} if (out / ROWS).exists() else {}
    todo, kept = [], 0
    for run in sweep.runs():
        row_file = done.get(run.run_id)
        if row_file is not None:
            status = json.loads(row_file.read_text(encoding="utf-8")).get("status")
            if status == "done" or not retry_failed:
                kept += 1
                continue
        todo.append(run)
    return todo, kept


def write_row(out: Path, row: dict[str, Any]) -> None:
    folder = out / ROWS
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".{row['run_id']}.json.tmp"
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}
    tmp.write_text(json.dumps(clean, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, folder / f"{row['run_id']}.json")


def expected_run_s(scenario: Scenario) -> float:
    """Rough wall time of one run on this kind of machine (for the default time limit)."""
    return 5.0 + scenario.run.duration * 0.01


def run_sweep(
    sweep: Sweep,
    out: Path,
    jobs: int | None = None,
    dask: str | None = None,
    dask_local: bool = False,
    keep_files: bool = False,
    retry_failed: bool = False,
    csv: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Run every missing run of ``sweep`` into ``out`` and write the tables; return counts."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / SWEEP_COPY).write_text(sweep.source or "", encoding="utf-8")
    todo, kept = pending(sweep, out, retry_failed)
    specs = [_spec(run, out, keep_files) for run in todo]
    timeout = sweep.timeout_s or max(600.0, 20 * expected_run_s(sweep.base.with_values(sweep.fixed)))
    execute = (
        _dask_executor(None)
        if dask_local
        else _dask_executor(dask)
        if dask
        else _local_executor(jobs or os.cpu_count() or 1)
    )
    bar = None
    if progress and specs:
        from tqdm import tqdm

        bar = tqdm(total=len(specs) + kept, initial=kept, unit="run", desc=sweep.name)
    failed = 0
    try:
        for row in execute(specs, timeout) if specs else ():
            write_row(out, row)
            failed += row["status"] != "done"
            if bar is not None:
                bar.set_postfix(failed=failed)
                bar.update()
    finally:
        if bar is not None:
            bar.close()
    results = write_tables(sweep, out, csv=csv)
    return {"runs": len(results), "ran": len(specs), "kept": kept, "failed": int((results["status"] != "done").sum())}


def load_rows(out: Path):
    import pandas as pd

    rows = [json.loads(p.read_text(encoding="utf-8")) for p in sorted((Path(out) / ROWS).glob("*.json"))]
    return pd.DataFrame(rows)


def write_tables(sweep: Sweep, out: Path, csv: bool = False):
    """Write results (one row per run) and summary (mean, 95% CI per point) atomically."""
    results = load_rows(out)
    ids = {run.run_id for run in sweep.runs()}
    results = results[results["run_id"].isin(ids)].sort_values(["point", "seed_index"]).reset_index(drop=True)
    summary = summarise(results, sweep.table_keys())
    for frame, name in ((results, RESULTS), (summary, SUMMARY)):
        _atomic(frame.to_parquet, out / name)
        if csv:
            _atomic(lambda p, f=frame: f.to_csv(p, index=False), out / name.replace(".parquet", ".csv"))
    return results


def _atomic(write: Callable[[Path], Any], path: Path) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def summarise(results, keys: list[str]):
    """Mean, standard deviation, count and 95% confidence half-width per grid point."""
    import pandas as pd
    from scipy import stats

    done = results[results["status"] == "done"]
    rows = []
    for values, group in done.groupby(keys, sort=True) if len(done) else ():
        values = values if isinstance(values, tuple) else (values,)
        row = dict(zip(keys, values, strict=True))
        row["n"] = len(group)
        for metric in (m for m in METRICS if m in group):
            col = pd.to_numeric(group[metric], errors="coerce").dropna()
            n = len(col)
            mean = float(col.mean()) if n else math.nan
            sd = float(col.std(ddof=1)) if n > 1 else math.nan
            half = float(stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)) if n > 1 else math.nan
            row.update({f"{metric}": mean, f"{metric}_sd": sd, f"{metric}_ci95": half})
        rows.append(row)
    return pd.DataFrame(rows)
