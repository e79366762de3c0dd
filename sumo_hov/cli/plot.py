"""``sumo-hov plot``: the figure of a finished sweep folder."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sumo_hov.cli.options import add_sweep_folder_argument

HELP = "draw a sweep folder's figure"
DESCRIPTION = "Draw the paper's figure (or a generic one) of a finished sweep folder."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_sweep_folder_argument(parser)


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.analysis.plots import load_sweep_folder, plot_sweep_folder

    folder = Path(args.folder)
    for path in plot_sweep_folder(folder):
        print(path)
    note = load_sweep_folder(folder).partial_note()
    if note:
        print(f"sumo-hov: {note}", file=sys.stderr)
    return 0
