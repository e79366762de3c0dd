"""How a command ends: its exit code, and the one table that turns an error into a one-line message."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from sumo_hov.model.params import ConfigError

EXIT_USAGE = 2
EXIT_FAILURE = 1
EXIT_INVARIANTS = 3
"""``run --strict``: the run finished but broke a safety invariant."""
EXIT_INTERRUPTED = 130
"""Ctrl-C: the shell's code for SIGINT."""


def failing_stages() -> tuple[tuple[type[Exception], str], ...]:
    """Each stage's error with the words that name it (imported when a command runs, so that
    ``sumo-hov keys`` starts fast)."""
    from sumo_hov.experiments.executors import ClusterError
    from sumo_hov.experiments.optimise import SearchError
    from sumo_hov.files import OutputError
    from sumo_hov.scenario.network import NetconvertError
    from sumo_hov.sumo.session import SumoError

    return ((NetconvertError, "network stage failed"), (SumoError, "simulation stage failed"),
            (SearchError, "optimise failed"), (ClusterError, "cluster stage failed"),
            (OutputError, "writing the output failed"))  # fmt: skip


def exit_code(command: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """Run ``command(args)`` and return its exit code: bad input is one ``sumo-hov: error:`` line
    and exit 2, a failing stage one line naming the stage and exit 1."""
    stages = failing_stages()
    try:
        return command(args)
    except ConfigError as err:
        print(f"sumo-hov: error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except tuple(kind for kind, _ in stages) as err:
        stage = next(label for kind, label in stages if isinstance(err, kind))
        print(f"sumo-hov: {stage}: {err}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("sumo-hov: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
