"""sumo-hov: Davis's optimal merging into a dedicated AV lane, in SUMO.

Commands: run (one scenario), sweep (a grid x seeds, restartable), plot and report (a sweep
folder's figure and table), reproduce (the paper's Figs. 3-5, the step-length convergence
study, the ablation of readings), keys (every scenario key), networks (regenerate the
shipped networks), sites (the merge sites of your own network), show (the pictures of one
run), optimise (choose a parameter), compare (sumo-hov against SUMO's own merging on the same
demand). `sumo-hov COMMAND --help` describes each.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from sumo_hov.analysis.registry import METRICS
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario, key_docs, load_scenario, parse_assignment

EXIT_USAGE = 2
EXIT_FAILURE = 1
EXIT_INVARIANTS = 3
"""``run --strict``: the run finished but broke a safety invariant."""

TABLE = tuple((m.key, m.label, m.unit, m.fmt) for m in METRICS if m.cli)
"""The rows of the CLI table (sumo_hov.analysis.registry)."""


def format_table(result: dict) -> str:
    """A readable two-column table of a run's main metrics."""
    lines = []
    for key, label, unit, fmt in TABLE:
        value = result.get(key)
        text = "n/a" if value is None else format(value, fmt)
        lines.append(f"  {label:<40} {text:>12} {unit}")
    return "\n".join(lines)


def _scenario_from_args(args: argparse.Namespace) -> Scenario:
    scenario = load_scenario(args.scenario) if args.scenario else Scenario()
    values = dict(parse_assignment(item) for item in args.set)
    for key, name in (("run.seed", "seed"), ("run.duration", "duration"), ("run.backend", "backend")):
        if getattr(args, name, None) is not None:
            values[key] = getattr(args, name)
    if getattr(args, "gui", False):
        values["run.backend"] = "traci"
    return scenario.with_values(values)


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


def _check_out(path: Path) -> None:
    """Fail early if ``path`` cannot become an output folder: a file is created and removed in
    its nearest existing folder (trying, as root ignores modes); nothing is left or created."""
    import tempfile

    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"--out {path}: {probe} is not a directory")
    try:
        fd, test = tempfile.mkstemp(prefix=".sumo-hov-write-test", dir=probe)
        os.close(fd)
        os.unlink(test)
    except OSError as err:
        raise ConfigError(f"--out {path}: cannot write there ({err.strerror or err})") from None


def cmd_run(args: argparse.Namespace) -> int:
    from sumo_hov.experiments.runner import run_scenario

    scenario = _scenario_from_args(args)
    out = Path(args.out) if args.out else Path("runs") / time.strftime(f"run-%Y%m%d-%H%M%S-seed{scenario.run.seed}")
    _check_run_out(out)
    _check_out(out)
    bar = None
    if not args.json and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=scenario.run.duration, unit="sim s", desc="simulating", leave=False)
    try:
        result = run_scenario(scenario, out, gui=args.gui, on_step=(bar.update if bar else None), fcd=args.fcd)
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        run = scenario.run
        print(
            f"sumo-hov run: T_v = {scenario.model.t_v} s, v_max = {scenario.model.v_max} m/s, "
            f"L_plat = {scenario.demand.l_plat}, N_plat = {scenario.demand.n_plat}, "
            f"T_max = {run.duration:g} s, seed {run.seed}, {result['backend']}"
        )
        print(format_table(result))
        print(f"output: {out}")
    if args.strict and result["invariant_violations"]:
        print(f"sumo-hov: {result['invariant_violations']} safety invariant violation(s), see {out}", file=sys.stderr)
        return EXIT_INVARIANTS
    return 0


def cmd_keys(args: argparse.Namespace) -> int:
    print(key_docs(), end="")
    return 0


def cmd_networks(args: argparse.Namespace) -> int:
    from sumo_hov.scenario.network import regenerate

    for path in regenerate(Path(args.folder)):
        print(path)
    return 0


def _scenarios_dir() -> Path:
    """The shipped scenario and sweep files (package data: also in a wheel install)."""
    from importlib.resources import files

    folder = Path(str(files("sumo_hov") / "scenarios"))
    if not (folder / "fig3.toml").is_file():
        raise ConfigError(f"{folder}: the shipped scenarios are missing; reinstall sumo-hov")
    return folder


def _sweep_and_plot(sweep, out: Path, args: argparse.Namespace) -> int:
    from sumo_hov.analysis.plots import plot_sweep_folder
    from sumo_hov.experiments.batch import check_dask_address, run_sweep

    if args.jobs is not None and args.jobs < 1:  # all input checked before anything is written
        raise ConfigError(f"--jobs: expected a whole number >= 1, got {args.jobs}")
    if getattr(args, "dask", None):
        check_dask_address(args.dask)
    if getattr(args, "dask", None) and getattr(args, "dask_local", False):
        raise ConfigError("--dask and --dask-local exclude each other")
    _check_out(out)
    counts = run_sweep(
        sweep, out, jobs=args.jobs, dask=args.dask, dask_local=args.dask_local, keep_files=args.keep_files,
        retry_failed=args.retry_failed, csv=args.csv, progress=sys.stderr.isatty(),
        reuse=[folder for folder in getattr(args, "reuse", []) if (folder / "rows").is_dir()],
    )  # fmt: skip
    print(f"{sweep.name}: {counts['runs']} runs in {out} ({counts['ran']} run now, {counts['kept']} kept, "
          f"{counts['failed']} failed)")  # fmt: skip
    if getattr(args, "plot", True):
        for path in plot_sweep_folder(out):
            print(path)
    return 0 if counts["failed"] == 0 else EXIT_FAILURE


def _apply_sweep_overrides(sweep, args: argparse.Namespace):
    import dataclasses

    if args.seeds is not None:
        if args.seeds < 1:
            raise ConfigError(f"--seeds {args.seeds}: must be >= 1")
        sweep = dataclasses.replace(sweep, seeds=args.seeds)
    return sweep


def cmd_sweep(args: argparse.Namespace) -> int:
    from sumo_hov.experiments.sweep import load_sweep

    sweep = _apply_sweep_overrides(load_sweep(args.sweep), args)
    out = Path(args.out) if args.out else Path("sweeps") / sweep.name
    args.plot = False
    return _sweep_and_plot(sweep, out, args)


def cmd_plot(args: argparse.Namespace) -> int:
    from sumo_hov.analysis.plots import load_sweep_folder, plot_sweep_folder

    folder = Path(args.folder)
    for path in plot_sweep_folder(folder):
        print(path)
    note = load_sweep_folder(folder).partial_note()
    if note:
        print(f"sumo-hov: {note}", file=sys.stderr)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from sumo_hov.analysis.plots import summary_markdown

    folder = Path(args.folder)
    print(summary_markdown(folder), end="")
    return 0


STUDIES = ("convergence", "ablation")
"""Paired studies of `reproduce`: a table of paired effects instead of a figure."""
FIGURES = ("fig3", "fig4", "fig5")
"""The paper's figures, whose sweeps take over each other's identical runs."""


def _write_study(name: str, out: Path) -> None:
    """The table of a paired study (studies.py) from a finished sweep folder: printed, and
    written as ``<name>.md`` and ``<name>.csv`` into the folder."""
    import pandas as pd

    from sumo_hov.analysis import studies
    from sumo_hov.analysis.tables import RESULTS

    results = pd.read_parquet(out / RESULTS)
    if name == "convergence":
        table, ok = studies.convergence_table(results)
        text = studies.convergence_markdown(table, ok)
    else:
        table = studies.ablation_table(results)
        text = studies.ablation_markdown(table)
    table.to_csv(out / f"{name}.csv", index=False)
    (out / f"{name}.md").write_text(text, encoding="utf-8")
    print(text, end="")


def cmd_reproduce(args: argparse.Namespace) -> int:
    from sumo_hov.experiments.sweep import load_sweep

    names = list(FIGURES) if args.figure == "all" else [args.figure]
    status = 0
    for name in names:
        sweep = load_sweep(_scenarios_dir() / f"{name}.toml")
        if args.quick:
            sweep = sweep.with_quick()
        sweep = _apply_sweep_overrides(sweep, args)
        base = Path(args.out) if args.out else Path("sweeps")
        folder = "{}-quick" if args.quick else "{}"
        out = base / folder.format(name)
        args.plot = name not in STUDIES
        # the figures share runs (Fig. 4 at v_max 38 m/s is Fig. 3 at T_v 0 and 2.5 s): run once
        args.reuse = [base / folder.format(other) for other in FIGURES if other != name] if name in FIGURES else []
        status = max(status, _sweep_and_plot(sweep, out, args))
        if name in STUDIES:
            _write_study(name, out)
    return status


def _add_sweep_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, help="replicates per point (overrides the file)")
    parser.add_argument("--jobs", type=int, help="parallel runs (default: all cores)")
    parser.add_argument("--out", help="output folder")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--dask", metavar="ADDRESS", help="run on an existing dask.distributed scheduler")
    where.add_argument("--dask-local", action="store_true", help="start a local Dask cluster")
    parser.add_argument("--csv", action="store_true", help="also write the tables as CSV")
    parser.add_argument("--keep-files", action="store_true", help="keep tripinfo and route files of every run")
    parser.add_argument("--retry-failed", action="store_true", help="run failed runs again")


COMMANDS = {
    "run": ("run one scenario",
            "Run one scenario (default: the embedded Fig. 3 setting at T_v = 2.5 s) into an output folder and "
            "print its metrics. Exit codes: 0 done, 2 bad input, 1 a SUMO stage failed, 3 (--strict) a safety "
            "invariant was broken."),
    "sweep": ("run a grid of scenarios x seeds (restartable)",
              "Run every grid point x seed of a sweep file, one process per run, on all local cores or on Dask; "
              "a killed sweep started again runs only the missing runs. Writes results.parquet and "
              "summary.parquet."),
    "plot": ("draw a sweep folder's figure", "Draw the paper's figure (or a generic one) of a finished sweep folder."),
    "report": ("print a sweep's summary as a Markdown table", "Print the summary of a sweep folder as Markdown."),
    "reproduce": ("the paper's Figs. 3-5, the step-length convergence study, the ablation of readings",
                  "Sweep and plot one of the paper's figures (fig3, fig4, fig5, all) at the paper's protocol, or "
                  "run a paired study: convergence (step lengths 0.1, 0.05, 0.025 s) or ablation (each reading of "
                  "the paper against the defaults), printing its table. --quick runs a few short seeds."),
    "show": ("draw the pictures of one run (run it with --fcd)",
             "Draw a run folder's time-space diagram, one merge (speed and acceleration of a, b and m with S_a, "
             "S_b and the rule that acted) and the queue, per site, as PNG and SVG (docs/PICTURES.md). Exit codes: "
             "0 done, 2 a folder that is not a finished run folder or holds no trajectories (run it with --fcd)."),
    "keys": ("list every scenario key", "List every scenario key with its default, unit, range and meaning."),
    "networks": ("regenerate the shipped networks", "Regenerate the plain-XML sources and built nets of the "
                 "shipped geometry into FOLDER."),
    "sites": ("find the merge sites of a network",
              "Find every on-ramp that joins the AV lane of NET through an acceleration lane and print its "
              "resolved geometry (or, with --json, the SiteSpecs for sumo_hov.plugin.attach). Exit codes: 0 done, "
              "2 bad input (a missing file, an unknown lane, no sites found, a ramp too short for x_g)."),
    "optimise": ("choose a parameter (e.g. T_v) that minimises a metric",
                 "Search a numeric scenario key over a range for the minimum (or --maximise) of a seed-averaged "
                 "metric: successive grid refinement with common random numbers, more seeds near the optimum, "
                 "stopping when the differences to the best cannot be resolved. Restartable (runs are reused), "
                 "on the local cores or Dask. Prints the optimum with its interval and writes the curve it saw as "
                 "a table and a figure (docs/OPTIMISE.md)."),
    "compare": ("sumo-hov against SUMO's own merging on the same demand",
                "Run, on the same network and seeded demand, SUMO's own merging (AVs on SUMO's car-following "
                "models, ramp vehicles merged by SUMO's lane changer) and the paper's method at T_v = 0, at the "
                "scenario's T_v and on a short T_v grid; print one table with 95% intervals over paired seeds and "
                "write results, the tidy table and a figure (docs/BASELINES.md). Restartable. Exit codes: 0 done, "
                "2 bad input, 1 a run failed."),
}  # fmt: skip
"""Each command's one-line help and its --help description."""


def _add_run_options(run: argparse.ArgumentParser) -> None:
    run.add_argument("scenario", nargs="?", help="scenario TOML (default: the embedded Fig. 3 setting)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")
    run.add_argument("--seed", type=int, help="run seed (run.seed)")
    run.add_argument("--duration", type=float, help="simulated time T_max [s] (run.duration)")
    run.add_argument("--backend", choices=("libsumo", "traci"), help="SUMO interface (run.backend)")
    run.add_argument("--gui", action="store_true", help="watch the run in sumo-gui (uses TraCI)")
    run.add_argument("--out", help="output folder (default: runs/run-<time>-seed<N>)")
    run.add_argument("--json", action="store_true", help="print the result as one JSON object")
    run.add_argument("--strict", action="store_true", help="exit with code 3 if a safety invariant was violated")
    run.add_argument("--fcd", action="store_true",
                     help="write the trajectories of the merge area and ramp (docs/PICTURES.md)")  # fmt: skip


def cmd_sites(args: argparse.Namespace) -> int:
    from sumo_hov.control.geometry import SiteError
    from sumo_hov.sumo.discovery import describe, find_sites, load_net, spec_to_dict

    try:
        net = load_net(args.net)
        specs = find_sites(net, args.av_lanes, hold_x=args.hold_x, ramp_types=args.ramp_types)
        if not specs:
            raise SiteError(f"no merge sites on the AV lane {' '.join(args.av_lanes)} of {args.net}")
        text = describe(specs, net, args.av_lanes)
    except (OSError, SiteError) as err:
        raise ConfigError(str(err)) from None
    if args.json:
        print(json.dumps({"net": str(args.net), "av_lanes": args.av_lanes,
                          "sites": [spec_to_dict(spec) for spec in specs]}, indent=2))  # fmt: skip
    else:
        print(text, end="")
    return 0


def cmd_optimise(args: argparse.Namespace) -> int:
    import math

    from sumo_hov.analysis.tables import METRICS as SWEEP_METRICS
    from sumo_hov.experiments import optimise
    from sumo_hov.experiments.batch import check_dask_address

    scenario = _scenario_from_args(args)
    key, integer = optimise.numeric_key(scenario, args.param)
    lo, hi = args.range
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ConfigError(f"--range {lo:g} {hi:g}: expected two finite numbers LO < HI")
    for value in (lo, hi):
        scenario.with_values({key: int(value) if integer else value})  # ConfigError outside the key's range
    if args.metric not in SWEEP_METRICS:
        raise ConfigError(f"--metric {args.metric[:60]!r}: one of {', '.join(SWEEP_METRICS)}")
    for name, value, low in (("--points", args.points, 3), ("--seeds", args.seeds, 2), ("--rounds", args.rounds, 1),
                             ("--max-seeds", args.max_seeds, args.seeds), ("--jobs", args.jobs or 1, 1)):  # fmt: skip
        if value < low:
            raise ConfigError(f"{name}: expected a whole number >= {low}, got {value}")
    if not (math.isfinite(args.tol) and args.tol >= 0):
        raise ConfigError(f"--tol: expected a finite number >= 0, got {args.tol}")
    if args.dask:
        check_dask_address(args.dask)
    combos = optimise.over_combinations(args.over)
    if key in combos[0]:
        raise ConfigError(f"--over: {key} is the parameter being optimised")
    for combo in combos:  # every combination valid before anything runs
        scenario.with_values(combo)
    out = Path(args.out) if args.out else Path("optimise") / f"{key.split('.', 1)[1]}-{args.metric}"
    _check_out(out)
    kwargs = {"jobs": args.jobs, "dask": args.dask, "dask_local": args.dask_local, "retry_failed": args.retry_failed}
    settings = {"points": args.points, "seeds": args.seeds, "max_seeds": args.max_seeds, "tol": args.tol,
                "rounds": args.rounds, "maximise": args.maximise, "integer": integer}  # fmt: skip
    chart = []
    for combo in combos:
        folder = out / optimise.combo_name(combo) if combo else out
        if combo:
            print(f"{optimise.combo_name(combo)}:", file=sys.stderr)
        evaluate = optimise.sweep_evaluator(scenario.with_values(combo), key, args.metric, folder, args.base_seed,
                                            kwargs, log=lambda line: print(line, file=sys.stderr))  # fmt: skip
        try:
            result = optimise.search(evaluate, lo, hi, **settings)
        except optimise.SearchError as err:
            if not combo:
                raise
            print(f"sumo-hov: {optimise.combo_name(combo)}: {err}", file=sys.stderr)  # the chart goes on
            chart.append((combo, None))
            continue
        for path in optimise.write(result, key, args.metric, folder):
            print(path)
        print((f"{optimise.combo_name(combo)}: " if combo else "") + optimise.summary_line(result, key, args.metric))
        if not combo:
            print(optimise.markdown(optimise.frame(result, key, args.metric)))
        chart.append((combo, result))
    if args.over:
        for path in optimise.write_chart(chart, key, args.metric, out):
            print(path)
    return 0 if all(result is not None for _, result in chart) else EXIT_FAILURE


def _add_optimise_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", help="scenario TOML (default: the embedded Fig. 3 setting)")
    parser.add_argument("--param", required=True, help="the numeric scenario key to choose (e.g. t_v)")
    parser.add_argument("--range", nargs=2, type=float, required=True, metavar=("LO", "HI"), help="its range")
    parser.add_argument("--metric", default="t_ave_s", help="the sweep metric (default t_ave_s)")
    parser.add_argument("--maximise", action="store_true", help="maximise the metric (default: minimise)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")
    parser.add_argument("--duration", type=float, help="simulated time T_max [s] of every run")
    parser.add_argument("--points", type=int, default=5, help="candidates per round (default 5)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds per candidate in the first round (default 5)")
    parser.add_argument("--max-seeds", type=int, default=20, help="most seeds per candidate (default 20)")
    parser.add_argument("--rounds", type=int, default=4, help="most rounds of refinement (default 4)")
    parser.add_argument("--tol", type=float, default=0.0, help="resolution in the parameter (default: range/1000)")
    parser.add_argument("--base-seed", type=int, default=2024, help="the seeds are derived from it (default 2024)")
    parser.add_argument("--jobs", type=int, help="parallel runs (default: all cores)")
    parser.add_argument("--out", help="output folder (default: optimise/<param>-<metric>)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--dask", metavar="ADDRESS", help="run on an existing dask.distributed scheduler")
    where.add_argument("--dask-local", action="store_true", help="start a local Dask cluster")
    parser.add_argument("--retry-failed", action="store_true", help="run failed runs again")
    parser.add_argument("--over", action="append", default=[], metavar="KEY=V1,V2,...",
                        help="optimise at every combination of these values (a design chart); repeatable")  # fmt: skip


def cmd_compare(args: argparse.Namespace) -> int:
    from sumo_hov.experiments.batch import check_dask_address
    from sumo_hov.experiments.compare import DEFAULT_GRID, DEFAULT_SUMO, Comparison, parse_list, run_comparison

    values = dict(parse_assignment(item) for item in args.set)
    if args.duration is not None:
        values["run.duration"] = args.duration
    base = (load_scenario(args.scenario) if args.scenario else Scenario()).with_values(values)
    grid = parse_list(args.tv_grid, "--tv-grid") if args.tv_grid else DEFAULT_GRID
    sumo = parse_list(args.sumo, "--sumo", str) if args.sumo else DEFAULT_SUMO
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"--jobs: expected a whole number >= 1, got {args.jobs}")
    if args.dask:
        check_dask_address(args.dask)
    if args.fcd and not args.keep_runs:
        raise ConfigError("--fcd writes FCD into the kept run folders: give --keep-runs too")
    comparison = Comparison(base, args.seeds, args.base_seed, grid, sumo, args.select_seeds, args.keep_runs, args.fcd)
    out = Path(args.out) if args.out else Path("compare")
    _check_out(out)
    _, text, results = run_comparison(comparison, out, jobs=args.jobs, dask=args.dask, dask_local=args.dask_local,
                                      retry_failed=args.retry_failed, progress=sys.stderr.isatty())  # fmt: skip
    print(text, end="")
    failed = int((results["status"] != "done").sum())
    print(f"compare: {len(results)} runs in {out} ({failed} failed); table.md, table.csv, compare.png")
    return 0 if failed == 0 else EXIT_FAILURE


def _add_compare_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", help="scenario TOML (default: the embedded Fig. 3 setting)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")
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
    parser.add_argument("--keep-runs", action="store_true", help="keep every file of the first seed's run of each case")
    parser.add_argument("--fcd", action="store_true", help="with --keep-runs: SUMO FCD of the ramp and merge edges")
    parser.add_argument("--jobs", type=int, help="parallel runs (default 1)")
    parser.add_argument("--out", help="output folder (default compare/)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--dask", metavar="ADDRESS", help="run on an existing dask.distributed scheduler")
    where.add_argument("--dask-local", action="store_true", help="start a local Dask cluster")
    parser.add_argument("--retry-failed", action="store_true", help="run failed runs again")


def _add_sites_options(sites: argparse.ArgumentParser) -> None:
    sites.add_argument("net", help="the network (.net.xml)")
    sites.add_argument("--av-lanes", nargs="+", required=True, metavar="LANE",
                       help="the normal lanes of the AV lane, upstream to downstream")  # fmt: skip
    sites.add_argument("--hold-x", type=float, default=-150.0, help="x_g [m] (< 0), default -150")
    sites.add_argument("--ramp-types", nargs="+", default=["ramp_av"], metavar="TYPE",
                       help="vTypes of the ramp vehicles (default ramp_av)")  # fmt: skip
    sites.add_argument("--json", action="store_true", help="print the SiteSpecs as one JSON object")


def cmd_show(args: argparse.Namespace) -> int:
    from sumo_hov.analysis.pictures import draw_run
    from sumo_hov.analysis.trajectories import NoTrajectoriesError

    folder = Path(args.folder)
    out = Path(args.out) if args.out else folder / "pictures"
    try:
        drawn = draw_run(folder, out, merge=args.merge, site=args.site)
    except NoTrajectoriesError as err:
        raise ConfigError(str(err)) from None
    for paths in drawn["files"].values():
        for path in paths:
            print(path)
    return 0


def _add_show_options(show: argparse.ArgumentParser) -> None:
    show.add_argument("folder", help="a run folder written with sumo-hov run --fcd")
    show.add_argument("--merge", type=int, metavar="N",
                      help="the merge to draw: its number among the site's merges, from 0 (default: the largest "
                           "disturbance)")  # fmt: skip
    show.add_argument("--site", help="draw this site only (default: every site)")
    show.add_argument("--out", help="output folder (default: FOLDER/pictures)")


def build_parser() -> argparse.ArgumentParser:
    from sumo_hov import __version__

    parser = argparse.ArgumentParser(
        prog="sumo-hov", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"sumo-hov {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    cmd = {name: sub.add_parser(name, help=short, description=long) for name, (short, long) in COMMANDS.items()}
    _add_run_options(cmd["run"])
    cmd["sweep"].add_argument("sweep", help="sweep TOML (see scenarios/fig3.toml)")
    _add_sweep_options(cmd["sweep"])
    for name in ("plot", "report"):
        cmd[name].add_argument("folder", help="a sweep's output folder")
    cmd["reproduce"].add_argument("figure", choices=(*FIGURES, "all", *STUDIES))
    cmd["reproduce"].add_argument("--quick", action="store_true", help="a few seeds, short runs (minutes)")
    _add_sweep_options(cmd["reproduce"])
    cmd["networks"].add_argument("folder", nargs="?", default="networks")
    _add_sites_options(cmd["sites"])
    _add_optimise_options(cmd["optimise"])
    _add_show_options(cmd["show"])
    _add_compare_options(cmd["compare"])
    handlers = {"run": cmd_run, "sweep": cmd_sweep, "plot": cmd_plot, "report": cmd_report,
                "reproduce": cmd_reproduce, "keys": cmd_keys, "networks": cmd_networks, "sites": cmd_sites,
                "optimise": cmd_optimise, "show": cmd_show, "compare": cmd_compare}  # fmt: skip
    for name, func in handlers.items():
        cmd[name].set_defaults(func=func)
    return parser


def _check_no_nul(args: argparse.Namespace) -> None:
    """No argument holds a NUL byte (no file name can; the OS would refuse it mid-command)."""
    for name, value in vars(args).items():
        for item in value if isinstance(value, list) else [value]:
            if isinstance(item, str) and "\0" in item:
                raise ConfigError(f"{name.replace('_', '-')}: {item[:60]!r} holds a NUL byte")


def main(argv: list[str] | None = None) -> int:
    from sumo_hov.experiments.executors import ClusterError
    from sumo_hov.experiments.optimise import SearchError
    from sumo_hov.files import OutputError
    from sumo_hov.scenario.network import NetconvertError
    from sumo_hov.sumo.session import SumoError

    stages = ((NetconvertError, "network stage failed"), (SumoError, "simulation stage failed"),
              (SearchError, "optimise failed"), (ClusterError, "cluster stage failed"),
              (OutputError, "writing the output failed"))  # fmt: skip
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        _check_no_nul(args)
        return args.func(args)
    except ConfigError as err:
        print(f"sumo-hov: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except tuple(kind for kind, _ in stages) as err:  # a stage failed: one line naming it
        stage = next(label for kind, label in stages if isinstance(err, kind))
        print(f"sumo-hov: {stage}: {err}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("sumo-hov: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
