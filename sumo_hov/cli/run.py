"""``sumo-hov run``: one scenario into a run folder, its main metrics printed as a table."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from sumo_hov.analysis.registry import METRICS
from sumo_hov.cli.exits import EXIT_INVARIANTS
from sumo_hov.cli.options import (
    add_emissions_option,
    add_scenario_argument,
    add_set_option,
    check_out,
    out_folder,
    scenario_from_args,
)
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario

HELP = "run one scenario"
DESCRIPTION = (
    "Run one scenario (default: the embedded Fig. 3 setting at T_v = 2.5 s) into an output folder and "
    "print its metrics. Exit codes: 0 done, 2 bad input, 1 a SUMO stage failed, 3 (--strict) a safety "
    "invariant was broken."
)

TABLE = tuple((m.key, m.label, m.unit, m.fmt) for m in METRICS if m.cli)
"""The rows of the CLI table (sumo_hov.analysis.registry)."""


def add_arguments(run: argparse.ArgumentParser) -> None:
    add_scenario_argument(run)
    add_set_option(run)
    run.add_argument("--seed", type=int, help="run seed (run.seed)")
    run.add_argument("--duration", type=float, help="simulated time T_max [s] (run.duration)")
    run.add_argument("--backend", choices=("libsumo", "traci"), help="SUMO interface (run.backend)")
    run.add_argument("--gui", action="store_true", help="watch the run in sumo-gui (uses TraCI)")
    run.add_argument("--out", help="output folder (default: runs/run-<time>-seed<N>)")
    run.add_argument("--json", action="store_true", help="print the result as one JSON object")
    run.add_argument("--strict", action="store_true", help="exit with code 3 if a safety invariant was violated")
    run.add_argument("--fcd", action="store_true",
                     help="write the trajectories of the merge area and ramp (docs/PICTURES.md)")  # fmt: skip
    add_emissions_option(run)


def format_table(result: dict) -> str:
    """A readable two-column table of a run's main metrics."""
    lines = []
    for key, label, unit, fmt in TABLE:
        value = result.get(key)
        text = "n/a" if value is None else format(value, fmt)
        lines.append(f"  {label:<40} {text:>12} {unit}")
    return "\n".join(lines)


def _check_run_out(path: Path) -> None:
    """``run --out`` never overwrites a file it did not create: a folder that holds a file a
    run writes must be a run folder of sumo-hov's (``result.json`` or ``INCOMPLETE`` there)."""
    from sumo_hov.files import RunFolder
    from sumo_hov.scenario.network import NET_FILE, PLAIN_FILES

    if not path.is_dir() or (path / RunFolder.RESULT).exists() or (path / RunFolder.INCOMPLETE).exists():
        return
    written = {"scenario.toml", "hov.gui.xml", NET_FILE, *PLAIN_FILES, RunFolder.ROUTES, RunFolder.CONFIG,
               RunFolder.TRIPINFO, RunFolder.COLLISIONS, RunFolder.EVENTS, RunFolder.FCD, RunFolder.TRACE,
               RunFolder.SITES, RunFolder.FCD_EDGES}  # fmt: skip
    clash = sorted(name for name in written if (path / name).exists())
    if clash:
        raise ConfigError(
            f"--out {path}: holds {', '.join(clash[:3])}{' ...' if len(clash) > 3 else ''}, which a run would "
            "overwrite and sumo-hov did not write (no result.json or INCOMPLETE there): choose another folder"
        )


def _simulate(scenario: Scenario, out: Path, args: argparse.Namespace) -> dict:
    """The run, with a progress bar in simulated seconds on a terminal (none with --json)."""
    from sumo_hov.experiments.runner import run_scenario

    bar = None
    if not args.json and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=scenario.run.duration, unit="sim s", desc="simulating", leave=False)
    try:
        return run_scenario(scenario, out, gui=args.gui, on_step=(bar.update if bar else None), fcd=args.fcd,
                            emissions=args.emissions)  # fmt: skip
    finally:
        if bar is not None:
            bar.close()


def _print_summary(scenario: Scenario, result: dict, out: Path) -> None:
    """The run's setting in one line, its metrics table and its folder."""
    run = scenario.run
    print(
        f"sumo-hov run: T_v = {scenario.model.t_v} s, v_max = {scenario.model.v_max} m/s, "
        f"L_plat = {scenario.demand.l_plat}, N_plat = {scenario.demand.n_plat}, "
        f"T_max = {run.duration:g} s, seed {run.seed}, {result['backend']}"
    )
    print(format_table(result))
    print(f"output: {out}")


def execute(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    out = out_folder(args, Path("runs") / time.strftime(f"run-%Y%m%d-%H%M%S-seed{scenario.run.seed}"))
    _check_run_out(out)
    check_out(out)
    result = _simulate(scenario, out, args)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print_summary(scenario, result, out)
    if args.strict and result["invariant_violations"]:
        print(f"sumo-hov: {result['invariant_violations']} safety invariant violation(s), see {out}", file=sys.stderr)
        return EXIT_INVARIANTS
    return 0
