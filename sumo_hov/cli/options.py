"""Options several commands share, declared once and read once: the scenario and its ``--set``
overrides (run, optimise, compare), a sweep folder (plot, report), the executor options of every
command that runs many runs (sweep, reproduce, optimise, compare) and the check of an output folder."""

from __future__ import annotations

import argparse
import dataclasses
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sumo_hov.model.params import ConfigError, ModelParams
from sumo_hov.scenario.config import Scenario, load_scenario, parse_assignment

JOBS_HELP = "parallel runs (default: all cores)"


def add_scenario_argument(parser: argparse.ArgumentParser) -> None:
    """The optional scenario file a command starts from."""
    parser.add_argument("scenario", nargs="?", help="scenario TOML (default: the embedded Fig. 3 setting)")


def add_set_option(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE``, repeatable: one scenario key overridden."""
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key")


def add_sweep_folder_argument(parser: argparse.ArgumentParser) -> None:
    """The folder of a finished sweep (plot, report)."""
    parser.add_argument("folder", help="a sweep's output folder")


def add_executor_options(
    parser: argparse.ArgumentParser, out_help: str, jobs_help: str = JOBS_HELP, flags: Sequence[tuple[str, str]] = ()
) -> None:
    """Where the runs of a command run (``--jobs``, ``--dask``, ``--dask-local``), where they go
    (``--out``) and whether failed runs run again (``--retry-failed``). ``flags`` are the
    command's own on/off options (name, help), listed before ``--retry-failed``."""
    parser.add_argument("--jobs", type=int, help=jobs_help)
    parser.add_argument("--out", help=out_help)
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--dask", metavar="ADDRESS", help="run on an existing dask.distributed scheduler")
    where.add_argument("--dask-local", action="store_true", help="start a local Dask cluster")
    for flag, text in flags:
        parser.add_argument(flag, action="store_true", help=text)
    parser.add_argument("--retry-failed", action="store_true", help="run failed runs again")


def check_whole_number(name: str, value: int, low: int) -> None:
    """``value`` of option ``name`` is at least ``low``."""
    if value < low:
        raise ConfigError(f"{name}: expected a whole number >= {low}, got {value}")


def check_dask(args: argparse.Namespace) -> None:
    """``--dask`` is an address Dask can connect to, and not given with ``--dask-local``."""
    if getattr(args, "dask", None):
        from sumo_hov.experiments.batch import check_dask_address

        check_dask_address(args.dask)
        if getattr(args, "dask_local", False):
            raise ConfigError("--dask and --dask-local exclude each other")


def check_executor(args: argparse.Namespace) -> None:
    """The executor options hold before anything is written: ``--jobs`` >= 1 and a usable ``--dask``."""
    if args.jobs is not None:
        check_whole_number("--jobs", args.jobs, 1)
    check_dask(args)


def executor_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The executor options as the keyword arguments of run_sweep and run_comparison."""
    return {"jobs": args.jobs, "dask": args.dask, "dask_local": args.dask_local, "retry_failed": args.retry_failed}


def scenario_values(args: argparse.Namespace) -> dict[str, Any]:
    """The ``--set`` overrides, then the options a command has for single keys (seed, duration, backend, gui)."""
    values = dict(parse_assignment(item) for item in args.set)
    for key, name in (("run.seed", "seed"), ("run.duration", "duration"), ("run.backend", "backend")):
        if getattr(args, name, None) is not None:
            values[key] = getattr(args, name)
    if getattr(args, "gui", False):
        values["run.backend"] = "traci"
    return values


def base_scenario(args: argparse.Namespace) -> Scenario:
    """The scenario file given, or the embedded Fig. 3 setting."""
    return load_scenario(args.scenario) if args.scenario else Scenario()


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario file (read first: its errors come first) with the command line's overrides."""
    return base_scenario(args).with_values(scenario_values(args))


def out_folder(args: argparse.Namespace, default: Path) -> Path:
    """``--out``, or the command's default folder."""
    return Path(args.out) if args.out else default


def check_out(path: Path) -> None:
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


def add_emissions_option(parser: argparse.ArgumentParser) -> None:
    """``--no-emissions``: without SUMO's emissions device (CO2, fuel and electricity per vType
    and vClass in result.json; it made SUMO 40-80% slower on the default scenario)."""
    parser.add_argument("--no-emissions", dest="emissions", action="store_false",
                        help="without SUMO's emissions device (no CO2, fuel, electricity; faster)")  # fmt: skip


def model_params(assignments: list[str]) -> ModelParams:
    """The model's parameters with the ``--set`` overrides; only [model] keys apply to a corridor."""
    from sumo_hov.scenario.config import resolve_key

    values = {}
    for item in assignments:
        key, value = parse_assignment(item)
        section, name = resolve_key(key)
        if section != "model":
            raise ConfigError(f"--set {key}: takes model keys only (the rest is your configuration's)")
        values[name] = value
    return dataclasses.replace(ModelParams(), **values)
