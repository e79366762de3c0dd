"""``sumo-hov report``: the summary of a sweep folder as a Markdown table."""

from __future__ import annotations

import argparse
from pathlib import Path

from sumo_hov.cli.options import add_sweep_folder_argument

HELP = "print a sweep's summary as a Markdown table"
DESCRIPTION = "Print the summary of a sweep folder as Markdown."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_sweep_folder_argument(parser)


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.analysis.plots import summary_markdown

    print(summary_markdown(Path(args.folder)), end="")
    return 0
