"""``sumo-hov optimise``: the value of one numeric scenario key (e.g. T_v) that minimises (or
maximises) a seed-averaged sweep metric, optionally at every combination of other keys (a design
chart; docs/OPTIMISE.md)."""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from sumo_hov.cli.exits import EXIT_FAILURE
from sumo_hov.cli.options import (
    add_executor_options,
    add_scenario_argument,
    add_set_option,
    check_dask,
    check_out,
    check_whole_number,
    executor_kwargs,
    out_folder,
    scenario_from_args,
)
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario

if TYPE_CHECKING:
    from sumo_hov.experiments.optimise import SearchResult

HELP = "choose a parameter (e.g. T_v) that minimises a metric"
DESCRIPTION = (
    "Search a numeric scenario key over a range for the minimum (or --maximise) of a seed-averaged "
    "metric: successive grid refinement with common random numbers, more seeds near the optimum, "
    "stopping when the differences to the best cannot be resolved. Restartable (runs are reused), "
    "on the local cores or Dask. Prints the optimum with its interval and writes the curve it saw as "
    "a table and a figure (docs/OPTIMISE.md)."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_scenario_argument(parser)
    parser.add_argument("--param", required=True, help="the numeric scenario key to choose (e.g. t_v)")
    parser.add_argument("--range", nargs=2, type=float, required=True, metavar=("LO", "HI"), help="its range")
    parser.add_argument("--metric", default="t_ave_s", help="the sweep metric (default t_ave_s)")
    parser.add_argument("--maximise", action="store_true", help="maximise the metric (default: minimise)")
    add_set_option(parser)
    parser.add_argument("--duration", type=float, help="simulated time T_max [s] of every run")
    parser.add_argument("--points", type=int, default=5, help="candidates per round (default 5)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds per candidate in the first round (default 5)")
    parser.add_argument("--max-seeds", type=int, default=20, help="most seeds per candidate (default 20)")
    parser.add_argument("--rounds", type=int, default=4, help="most rounds of refinement (default 4)")
    parser.add_argument("--tol", type=float, default=0.0, help="resolution in the parameter (default: range/1000)")
    parser.add_argument("--base-seed", type=int, default=2024, help="the seeds are derived from it (default 2024)")
    add_executor_options(parser, "output folder (default: optimise/<param>-<metric>)")
    parser.add_argument("--over", action="append", default=[], metavar="KEY=V1,V2,...",
                        help="optimise at every combination of these values (a design chart); repeatable")  # fmt: skip


@dataclass(frozen=True)
class Parameter:
    """The scenario key being chosen and its range [lo, hi]."""

    key: str
    """Qualified, e.g. ``model.t_v``."""
    integer: bool
    """Whether the key takes whole numbers only."""
    lo: float
    hi: float


def _checked_parameter(scenario: Scenario, args: argparse.Namespace) -> Parameter:
    """``--param`` is a numeric key and ``--range`` two finite numbers LO < HI inside its allowed range."""
    from sumo_hov.experiments import optimise

    key, integer = optimise.numeric_key(scenario, args.param)
    lo, hi = args.range
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ConfigError(f"--range {lo:g} {hi:g}: expected two finite numbers LO < HI")
    for value in (lo, hi):
        scenario.with_values({key: int(value) if integer else value})  # ConfigError outside the key's range
    return Parameter(key, integer, lo, hi)


def _check_search_settings(args: argparse.Namespace) -> None:
    """The metric is a sweep metric, the search's counts and tolerance are usable, and so is ``--dask``."""
    from sumo_hov.analysis.tables import METRICS as SWEEP_METRICS

    if args.metric not in SWEEP_METRICS:
        raise ConfigError(f"--metric {args.metric[:60]!r}: one of {', '.join(SWEEP_METRICS)}")
    for name, value, low in (("--points", args.points, 3), ("--seeds", args.seeds, 2), ("--rounds", args.rounds, 1),
                             ("--max-seeds", args.max_seeds, args.seeds), ("--jobs", args.jobs or 1, 1)):  # fmt: skip
        check_whole_number(name, value, low)
    if not (math.isfinite(args.tol) and args.tol >= 0):
        raise ConfigError(f"--tol: expected a finite number >= 0, got {args.tol}")
    check_dask(args)


def _checked_combinations(scenario: Scenario, parameter: Parameter, over: list[str]) -> list[dict]:
    """The combinations of ``--over`` (``[{}]`` without it), every one valid before anything runs."""
    from sumo_hov.experiments import optimise

    combos = optimise.over_combinations(over)
    if parameter.key in combos[0]:
        raise ConfigError(f"--over: {parameter.key} is the parameter being optimised")
    for combo in combos:
        scenario.with_values(combo)
    return combos


def _log(line: str) -> None:
    """The search's progress goes to stderr: stdout holds its results."""
    print(line, file=sys.stderr)


def _optimise_at(
    combo: dict, scenario: Scenario, parameter: Parameter, out: Path, args: argparse.Namespace
) -> SearchResult | None:
    """The search at one combination into its own folder (``out`` itself without ``--over``):
    its files, summary and (alone) its table printed. A failed search of one combination of a
    chart is reported and gives None: the chart goes on."""
    from sumo_hov.experiments import optimise

    key, metric = parameter.key, args.metric
    name = optimise.combo_name(combo)
    folder = out / name if combo else out
    if combo:
        print(f"{name}:", file=sys.stderr)
    evaluate = optimise.sweep_evaluator(scenario.with_values(combo), key, metric, folder, args.base_seed,
                                        executor_kwargs(args), log=_log)  # fmt: skip
    try:
        result = optimise.search(evaluate, parameter.lo, parameter.hi, points=args.points, seeds=args.seeds,
                                 max_seeds=args.max_seeds, tol=args.tol, rounds=args.rounds, maximise=args.maximise,
                                 integer=parameter.integer)  # fmt: skip
    except optimise.SearchError as err:
        if not combo:
            raise
        print(f"sumo-hov: {name}: {err}", file=sys.stderr)
        return None
    for path in optimise.write(result, key, metric, folder):
        print(path)
    print((f"{name}: " if combo else "") + optimise.summary_line(result, key, metric))
    if not combo:
        print(optimise.markdown(optimise.frame(result, key, metric)))
    return result


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.experiments import optimise

    scenario = scenario_from_args(args)
    parameter = _checked_parameter(scenario, args)
    _check_search_settings(args)
    combos = _checked_combinations(scenario, parameter, args.over)
    out = out_folder(args, Path("optimise") / f"{parameter.key.split('.', 1)[1]}-{args.metric}")
    check_out(out)
    chart = [(combo, _optimise_at(combo, scenario, parameter, out, args)) for combo in combos]
    if args.over:
        for path in optimise.write_chart(chart, parameter.key, args.metric, out):
            print(path)
    return 0 if all(result is not None for _, result in chart) else EXIT_FAILURE
