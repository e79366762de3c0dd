"""``sumo-hov sweep``: every grid point x seed of a sweep file, restartable; also the sweep
options and the sweep-and-plot step that ``reproduce`` runs per figure."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from sumo_hov.cli.exits import EXIT_FAILURE
from sumo_hov.cli.options import add_executor_options, check_executor, check_out, executor_kwargs, out_folder
from sumo_hov.model.params import ConfigError

if TYPE_CHECKING:
    from sumo_hov.experiments.sweep import Sweep

HELP = "run a grid of scenarios x seeds (restartable)"
DESCRIPTION = (
    "Run every grid point x seed of a sweep file, one process per run, on all local cores or on Dask; "
    "a killed sweep started again runs only the missing runs. Writes results.parquet and "
    "summary.parquet."
)


def add_sweep_options(parser: argparse.ArgumentParser) -> None:
    """The options of ``sweep`` and ``reproduce``: replicates, the executor, and what is written."""
    parser.add_argument("--seeds", type=int, help="replicates per point (overrides the file)")
    add_executor_options(parser, "output folder", flags=(
        ("--csv", "also write the tables as CSV"), ("--keep-files", "keep tripinfo and route files of every run"),
    ))  # fmt: skip


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("sweep", help="sweep TOML (see scenarios/fig3.toml)")
    add_sweep_options(parser)


def apply_sweep_overrides(sweep: Sweep, args: argparse.Namespace) -> Sweep:
    """The sweep with ``--seeds`` replicates per point, if given."""
    if args.seeds is not None:
        if args.seeds < 1:
            raise ConfigError(f"--seeds {args.seeds}: must be >= 1")
        sweep = dataclasses.replace(sweep, seeds=args.seeds)
    return sweep


def sweep_and_plot(sweep: Sweep, out: Path, args: argparse.Namespace) -> int:
    """Run the sweep into ``out`` (every input checked before anything is written), print its
    counts and, if ``args.plot``, its figures; exit 1 if a run failed. ``args.reuse`` are other
    sweep folders whose identical runs are taken over."""
    from sumo_hov.analysis.plots import plot_sweep_folder
    from sumo_hov.experiments.batch import run_sweep

    check_executor(args)
    check_out(out)
    counts = run_sweep(
        sweep, out, **executor_kwargs(args), keep_files=args.keep_files, csv=args.csv, progress=sys.stderr.isatty(),
        reuse=[folder for folder in getattr(args, "reuse", []) if (folder / "rows").is_dir()],
    )  # fmt: skip
    print(f"{sweep.name}: {counts['runs']} runs in {out} ({counts['ran']} run now, {counts['kept']} kept, "
          f"{counts['failed']} failed)")  # fmt: skip
    if getattr(args, "plot", True):
        for path in plot_sweep_folder(out):
            print(path)
    return 0 if counts["failed"] == 0 else EXIT_FAILURE


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.experiments.sweep import load_sweep

    sweep = apply_sweep_overrides(load_sweep(args.sweep), args)
    args.plot = False
    return sweep_and_plot(sweep, out_folder(args, Path("sweeps") / sweep.name), args)
