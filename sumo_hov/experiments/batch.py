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
import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sumo_hov.analysis.tables import (
    CORRIDOR_METRICS,
    METRICS,
    PLAN,
    RESULTS,
    ROWS,
    SUMMARY,
    SWEEP_COPY,
    load_rows,
    summarise,
    write_row,
    write_tables,
)
from sumo_hov.experiments.corridor_sweep import row_params
from sumo_hov.experiments.execute import check_dask_address, claimed, executor_for, expected_run_s, recorded, run_rows
from sumo_hov.experiments.executors import failed_row, run_in_subprocess
from sumo_hov.experiments.sweep import SWEEP_KEYS, VARIANT, RunSpec, Sweep, derive_seeds, load_sweep, run_id
from sumo_hov.files import OutputError, write_text_atomic
from sumo_hov.scenario.config import Scenario

__all__ = [
    "BULKY", "METRICS", "PLAN", "RESULTS", "ROWS", "SUMMARY", "SWEEP_COPY", "SWEEP_KEYS", "VARIANT", "RunSpec", "Sweep",
    "check_dask_address", "derive_seeds", "failed_row", "load_rows", "load_sweep", "make_row", "pending", "run_id",
    "run_in_subprocess", "run_sweep", "summarise", "write_row", "write_tables",
]  # fmt: skip

BULKY = ("tripinfo.xml", "hov.rou.xml", "collisions.xml")
"""Run files deleted after the metrics are read unless the sweep keeps files."""


def make_row(spec: dict[str, Any], result: dict[str, Any]) -> dict[str, Any]:
    """A finished run's row: its values, its metrics (a corridor's also its own columns)."""
    row = dict(spec["row"])
    row.update({k: result.get(k) for k in METRICS})
    if "corridor" in spec:
        row.update({k: result.get(k) for k in CORRIDOR_METRICS})
    row.update(status="done", error="", wall_time_s=result.get("wall_time_s"), backend=result.get("backend"))
    return row


def _spec(run: RunSpec, out: Path, keep_files: bool) -> dict[str, Any]:
    params = flat_params(run.scenario) if run.corridor is None else row_params(run.scenario)
    row = {"run_id": run.run_id, "point": run.point, "seed_index": run.seed_index, "seed": run.seed, **params}
    if run.variant:
        row[VARIANT] = run.variant
    spec = {"scenario": run.scenario.to_dict(), "out": str(out / "runs" / run.run_id), "keep_files": keep_files,
            "row": row}  # fmt: skip
    if run.corridor is not None:
        spec["corridor"] = dataclasses.asdict(run.corridor)
    return spec


def flat_params(scenario: Scenario) -> dict[str, Any]:
    """Every scenario value under its bare key (all bare keys are unique)."""
    return {key.split(".", 1)[1]: value for key, value in scenario.flat().items()}


def write_plan(sweep: Sweep, out: Path) -> None:
    """``plan.json``: the table keys, and each run's id and its values of them."""
    keys = sweep.table_keys()
    runs = []
    for run in sweep.runs():
        values = {**flat_params(run.scenario), VARIANT: run.variant}
        runs.append({"run_id": run.run_id, "seed_index": run.seed_index, **{k: values[k] for k in keys}})
    write_text_atomic(out / PLAN, json.dumps({"keys": keys, "seeds": sweep.seeds, "runs": runs}) + "\n")


# --- the sweep -----------------------------------------------------------------------------
def pending(sweep: Sweep, out: Path, retry_failed: bool = False) -> tuple[list[RunSpec], int]:
    """The runs still to do, and how many are already recorded."""
    runs = sweep.runs()
    done = recorded(out, [run.run_id for run in runs], retry_failed)
    todo = [run for run in runs if run.run_id not in done]
    return todo, len(runs) - len(todo)


def adopt_done(runs: list[RunSpec], out: Path, others: Sequence[Path], keep_files: bool) -> list[RunSpec]:
    """Take over the finished runs of other sweep folders that are the same runs (the same
    run id: the hash of the scenario's identity, seed included), so that a run two figures
    share is run once; returns the runs still to do. The adopted row is this sweep's row
    (its point and seed index) with the other run's metrics; its run folder is copied."""
    todo = []
    for run in runs:
        found = None
        for other in others:
            row_file = Path(other) / ROWS / f"{run.run_id}.json"
            if row_file.is_file():
                row = json.loads(row_file.read_text(encoding="utf-8"))
                if row.get("status") == "done" and row.get("run_id") == run.run_id:
                    found = other, row
                    break
        if found is None:
            todo.append(run)
            continue
        other, row = found
        folder, mine = Path(other) / "runs" / run.run_id, out / "runs" / run.run_id
        if folder.is_dir():
            if mine.exists():  # a failed run's folder, retried: replaced by the finished one
                shutil.rmtree(mine)
            shutil.copytree(folder, mine)
        write_row(out, make_row(_spec(run, out, keep_files), row))
    return todo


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
    reuse: Sequence[Path] = (),
) -> dict[str, Any]:
    """Run every missing run of ``sweep`` into ``out`` and write the tables; return counts.
    ``reuse``: other sweep folders whose finished runs are taken over where they are the
    same runs (:func:`adopt_done`), instead of running them again."""
    out = Path(out)
    execute = executor_for(jobs, dask, dask_local, default_jobs=os.cpu_count() or 1)
    with claimed(out):
        return _run_locked(sweep, out, execute, keep_files, retry_failed, csv, progress, reuse)


def _run_locked(sweep, out, execute, keep_files, retry_failed, csv, progress, reuse=()) -> dict[str, Any]:
    try:
        write_text_atomic(out / SWEEP_COPY, sweep.source or "")
        write_plan(sweep, out)
    except OSError as err:
        raise OutputError(f"cannot write {SWEEP_COPY} and {PLAN} into {out}: {err.strerror or err}") from None
    todo, kept = pending(sweep, out, retry_failed)
    if reuse:
        try:
            left = adopt_done(todo, out, reuse, keep_files)
        except OSError as err:
            raise OutputError(f"cannot take over the shared runs into {out}: {err.strerror or err}") from None
        kept, todo = kept + len(todo) - len(left), left
    specs = [_spec(run, out, keep_files) for run in todo]
    timeout = sweep.timeout_s or max(600.0, 20 * expected_run_s(sweep.base.with_values(sweep.fixed)))
    run_rows(out, specs, timeout, execute, kept=kept, desc=sweep.name, progress=progress)
    try:
        results = write_tables(out, {run.run_id for run in sweep.runs()}, sweep.table_keys(), csv=csv)
    except OSError as err:
        raise OutputError(f"cannot write the tables into {out}: {err.strerror or err}; every run's row is "
                          "kept in rows/, and a restart writes the tables") from None  # fmt: skip
    return {"runs": len(results), "ran": len(specs), "kept": kept, "failed": int((results["status"] != "done").sum())}
