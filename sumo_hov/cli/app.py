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
import sys
import warnings
from functools import partial

from sumo_hov.cli import compare, corridor, keys, networks, optimise, plot, report, reproduce, run, show, sites, sweep
from sumo_hov.cli.av_lane import join_id_values
from sumo_hov.cli.exits import exit_code
from sumo_hov.model.params import ConfigError
from sumo_hov.plugin import SiteWarning

SUBCOMMANDS = {"run": run, "sweep": sweep, "plot": plot, "report": report, "reproduce": reproduce,
               "show": show, "keys": keys, "networks": networks, "sites": sites, "corridor": corridor,
               "optimise": optimise, "compare": compare}  # fmt: skip
"""Each command's module (its HELP, DESCRIPTION, add_arguments and execute), in the order of --help."""

COMMANDS = {name: (module.HELP, module.DESCRIPTION) for name, module in SUBCOMMANDS.items()}
"""Each command's one-line help and its --help description."""


def build_parser() -> argparse.ArgumentParser:
    """``sumo-hov`` with one subcommand per entry of SUBCOMMANDS, each knowing its ``execute``."""
    from sumo_hov import __version__

    parser = argparse.ArgumentParser(
        prog="sumo-hov", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"sumo-hov {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module in SUBCOMMANDS.items():
        command = sub.add_parser(name, help=module.HELP, description=module.DESCRIPTION)
        module.add_arguments(command)
        command.set_defaults(func=module.execute)
    return parser


def _check_no_nul(args: argparse.Namespace) -> None:
    """No argument holds a NUL byte (no file name can; the OS would refuse it mid-command)."""
    for name, value in vars(args).items():
        for item in value if isinstance(value, list) else [value]:
            if isinstance(item, str) and "\0" in item:
                raise ConfigError(f"{name.replace('_', '-')}: {item[:60]!r} holds a NUL byte")


def _dispatch(args: argparse.Namespace) -> int:
    _check_no_nul(args)
    return args.func(args)


def _show_warning(show, message, category, filename, lineno, file=None, line=None) -> None:
    """A :class:`SiteWarning` as one line ``sumo-hov: warning: ...`` on stderr (what it says of the
    user's network, not where in sumo-hov it was raised); any other warning as ``show`` shows it."""
    if issubclass(category, SiteWarning):
        print(f"sumo-hov: warning: {message}", file=sys.stderr)
    else:
        show(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    """The ``sumo-hov`` command: parse ``argv`` (default: sys.argv), run the command, return its exit code."""
    argv = join_id_values(list(sys.argv[1:] if argv is None else argv))  # SUMO IDs beginning with '-'
    with warnings.catch_warnings():
        warnings.showwarning = partial(_show_warning, warnings.showwarning)
        return exit_code(_dispatch, build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
