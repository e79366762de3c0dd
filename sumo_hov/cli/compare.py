"""``sumo-hov compare``: sumo-hov against SUMO's own merging on the same network and seeded
demand, one table with 95% intervals over paired seeds (docs/BASELINES.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from sumo_hov.cli.exits import EXIT_FAILURE
from sumo_hov.cli.options import (
    add_executor_options,
    add_scenario_argument,
    add_set_option,
    base_scenario,
    check_executor,
    check_out,
    executor_kwargs,
    out_folder,
    scenario_values,
)
from sumo_hov.model.params import ConfigError

if TYPE_CHECKING:
    from sumo_hov.experiments.compare import Comparison

HELP = "sumo-hov against SUMO's own merging on the same demand"
DESCRIPTION = (
    "Run, on the same network and seeded demand, SUMO's own merging (AVs on SUMO's car-following "
    "models, ramp vehicles merged by SUMO's lane changer) and the paper's method at T_v = 0, at the "
    "scenario's T_v and on a short T_v grid; print one table with 95% intervals over paired seeds and "
    "write results, the tidy table and a figure (docs/BASELINES.md). Restartable. Exit codes: 0 done, "
    "2 bad input, 1 a run failed."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scenario_argument(parser)
    add_set_option(parser)
    parser.add_argument("--seeds", type=int, default=5, help="paired seeds per case (default 5)")
    parser.add_argument("--base-seed", type=int, default=1, help="the seeds are derived from it (default 1)")
    parser.add_argument("--duration", type=float, help="simulated time T_max [s] (run.duration)")
    parser.add_argument("--tv-grid", metavar="LIST", help="T_v values of the grid [s] (default 0,1,2,2.5,3,4); "
                        "0 and the scenario's T_v are always run")  # fmt: skip
    parser.add_argument("--sumo", metavar="LIST", help="SUMO configurations (default sumo_krauss,sumo_acc,sumo_cacc; "
                        "also sumo_idm, sumo_cacc_sl2015)")  # fmt: skip
    parser.add_argument(
        "--select-seeds",
        type=int,
        default=0,
        metavar="K",
        help="choose the best T_v on K other seeds (default 0: on the same seeds, optimistic)",
    )
    parser.add_argument("--ramp-demands", metavar="LIST", help="compare at each of these ramp demands [veh/h] "
                        "(a folder ramp<d>/ each) and write demands.md/.csv/.png across them")  # fmt: skip
    parser.add_argument("--keep-runs", action="store_true", help="keep every file of the first seed's run of each case")
    parser.add_argument("--fcd", action="store_true", help="with --keep-runs: SUMO FCD of the ramp and merge edges")
    add_executor_options(parser, "output folder (default compare/)", jobs_help="parallel runs (default 1)")


def _comparison(args: argparse.Namespace) -> Comparison:
    """The comparison the options describe, every input checked before anything is written."""
    from sumo_hov.experiments.compare import DEFAULT_GRID, DEFAULT_SUMO, Comparison, parse_list

    values = scenario_values(args)  # --set is read before the scenario file, so its errors come first
    base = base_scenario(args).with_values(values)
    grid = parse_list(args.tv_grid, "--tv-grid") if args.tv_grid else DEFAULT_GRID
    sumo = parse_list(args.sumo, "--sumo", str) if args.sumo else DEFAULT_SUMO
    check_executor(args)
    if args.fcd and not args.keep_runs:
        raise ConfigError("--fcd writes FCD into the kept run folders: give --keep-runs too")
    return Comparison(base, args.seeds, args.base_seed, grid, sumo, args.select_seeds, args.keep_runs, args.fcd)


def _demands(comparison: Comparison, args: argparse.Namespace, out: Path) -> int:
    from sumo_hov.experiments.compare import parse_list
    from sumo_hov.experiments.compare_demands import demand_comparisons, run_demands

    demands = parse_list(args.ramp_demands, "--ramp-demands")
    demand_comparisons(comparison, demands)  # checked before anything runs
    check_out(out)
    text, _ = run_demands(comparison, demands, out, **executor_kwargs(args), progress=sys.stderr.isatty())
    print(text, end="")
    print(f"compare: {len(set(demands))} ramp demands in {out}; demands.md, demands.csv, demands.png")
    return 0


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.experiments.compare import run_comparison

    comparison = _comparison(args)
    out = out_folder(args, Path("compare"))
    if args.ramp_demands:
        return _demands(comparison, args, out)
    check_out(out)
    _, text, results = run_comparison(comparison, out, **executor_kwargs(args), progress=sys.stderr.isatty())
    print(text, end="")
    failed = int((results["status"] != "done").sum())
    print(f"compare: {len(results)} runs in {out} ({failed} failed); table.md, table.csv, compare.png")
    return 0 if failed == 0 else EXIT_FAILURE
