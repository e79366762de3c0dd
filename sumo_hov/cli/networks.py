"""``sumo-hov networks``: regenerate the shipped networks."""

from __future__ import annotations

import argparse
from pathlib import Path

HELP = "regenerate the shipped networks"
DESCRIPTION = "Regenerate the plain-XML sources and built nets of the shipped geometry into FOLDER."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("folder", nargs="?", default="networks")


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.scenario.network import regenerate

    for path in regenerate(Path(args.folder)):
        print(path)
    return 0
