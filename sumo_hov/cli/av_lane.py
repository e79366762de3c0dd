"""The AV lane on the command line: its lanes (space- or comma-separated, or ``@FILE``), one of its
lanes to trace it from, or the vehicle class it alone admits; SUMO IDs beginning with ``-`` (every
OSM import has them) as typed."""

from __future__ import annotations

import argparse
from pathlib import Path

from sumo_hov.model.params import ConfigError

ID_OPTIONS = ("--av-lanes", "--av-lane-from")
"""Options whose values are SUMO IDs, which argparse would take for options where they begin with ``-``."""


def _is_option(token: str) -> bool:
    return token.startswith("--") or token == "-h"


def join_id_values(argv: list[str]) -> list[str]:
    """``argv`` with each ID option's values joined to it (``--av-lanes a -b c`` becomes
    ``--av-lanes=a,-b,c``; ``--av-lane-from -x`` becomes ``--av-lane-from=-x``)."""
    out, i = [], 0
    while i < len(argv):
        token, values = argv[i], []
        if token in ID_OPTIONS:
            while i + 1 + len(values) < len(argv) and not _is_option(argv[i + 1 + len(values)]):
                values.append(argv[i + 1 + len(values)])
                if token == "--av-lane-from":
                    break
        out.append(f"{token}={','.join(values)}" if values else token)
        i += 1 + len(values)
    return out


def add_av_lane_options(parser: argparse.ArgumentParser) -> None:
    """``--av-lanes`` or ``--av-lane-from``, and ``--av-class``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--av-lanes", nargs="+", metavar="LANE",
                       help="the normal lanes of the AV lane, upstream to downstream (space- or comma-separated, "
                            "or @FILE)")  # fmt: skip
    group.add_argument("--av-lane-from", metavar="LANE",
                       help="trace the AV lane downstream from this lane along the network's connections")  # fmt: skip
    parser.add_argument("--av-class", metavar="CLASS",
                        help="the vehicle class only the AV lane admits (alone: find the AV lane by it; "
                             "with --av-lane-from: the class to keep to, default custom1)")  # fmt: skip


def add_site_options(parser: argparse.ArgumentParser) -> None:
    """What finding the sites needs beside the AV lane: x_g and the ramp vehicles' vTypes."""
    parser.add_argument("--hold-x", type=float, default=-150.0, help="x_g [m] (< 0), default -150")
    parser.add_argument("--ramp-types", nargs="+", default=["ramp_av"], metavar="TYPE",
                        help="vTypes of the ramp vehicles (default ramp_av)")  # fmt: skip


def _listed(values: list[str]) -> list[str]:
    lanes = []
    for value in values:
        for item in value.split(","):
            if item.startswith("@"):
                try:
                    lanes += _listed(Path(item[1:]).read_text(encoding="utf-8").split())
                except OSError as err:
                    raise ConfigError(f"--av-lanes: cannot read {item[1:]}: {err.strerror}") from None
                except UnicodeDecodeError:
                    raise ConfigError(f"--av-lanes: {item[1:]} is not a text file of lane IDs") from None
            elif item:
                lanes.append(item)
    return lanes


def av_lanes_of(args: argparse.Namespace, net) -> list[str]:
    """The AV lane's lanes the options give, on the sumolib network ``net``."""
    from sumo_hov.experiments.corridor import av_lane_finder

    return av_lane_finder(_listed(args.av_lanes or []), args.av_lane_from or "", args.av_class or "")(net)
