"""``sumo-hov keys``: every scenario key with its default, unit, range and meaning."""

from __future__ import annotations

import argparse

from sumo_hov.scenario.config import key_docs

HELP = "list every scenario key"
DESCRIPTION = "List every scenario key with its default, unit, range and meaning."


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options: the list is the same for everyone."""


def execute(args: argparse.Namespace) -> int:
    print(key_docs(), end="")
    return 0
