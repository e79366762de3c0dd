"""``sumo-hov reproduce``: the paper's Figs. 3-5 at its protocol, and the paired studies
(step-length convergence, ablation of readings) from the shipped sweep files."""

from __future__ import annotations

import argparse
from pathlib import Path

from sumo_hov.cli import sweep as sweep_command
from sumo_hov.cli.options import out_folder
from sumo_hov.model.params import ConfigError

HELP = "the paper's Figs. 3-5, the step-length convergence study, the ablation of readings"
DESCRIPTION = (
    "Sweep and plot one of the paper's figures (fig3, fig4, fig5, all) at the paper's protocol, or "
    "run a paired study: convergence (step lengths 0.1, 0.05, 0.025 s) or ablation (each reading of "
    "the paper against the defaults), printing its table. --quick runs a few short seeds."
)

STUDIES = ("convergence", "ablation")
"""Paired studies of `reproduce`: a table of paired effects instead of a figure."""
FIGURES = ("fig3", "fig4", "fig5")
"""The paper's figures, whose sweeps take over each other's identical runs."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("figure", choices=(*FIGURES, "all", *STUDIES))
    parser.add_argument("--quick", action="store_true", help="a few seeds, short runs (minutes)")
    sweep_command.add_sweep_options(parser)


def _scenarios_dir() -> Path:
    """The shipped scenario and sweep files (package data: also in a wheel install)."""
    from importlib.resources import files

    folder = Path(str(files("sumo_hov") / "scenarios"))
    if not (folder / "fig3.toml").is_file():
        raise ConfigError(f"{folder}: the shipped scenarios are missing; reinstall sumo-hov")
    return folder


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


def _reproduce_one(name: str, args: argparse.Namespace) -> int:
    """One figure or study: its shipped sweep (``--quick``: the short one) into its own folder."""
    from sumo_hov.experiments.sweep import load_sweep

    sweep = load_sweep(_scenarios_dir() / f"{name}.toml")
    if args.quick:
        sweep = sweep.with_quick()
    sweep = sweep_command.apply_sweep_overrides(sweep, args)
    base = out_folder(args, Path("sweeps"))
    folder = "{}-quick" if args.quick else "{}"
    out = base / folder.format(name)
    args.plot = name not in STUDIES
    # the figures share runs (Fig. 4 at v_max 38 m/s is Fig. 3 at T_v 0 and 2.5 s): run once
    args.reuse = [base / folder.format(other) for other in FIGURES if other != name] if name in FIGURES else []
    status = sweep_command.sweep_and_plot(sweep, out, args)
    if name in STUDIES:
        _write_study(name, out)
    return status


def execute(args: argparse.Namespace) -> int:
    names = list(FIGURES) if args.figure == "all" else [args.figure]
    return max(_reproduce_one(name, args) for name in names)
