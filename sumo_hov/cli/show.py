"""``sumo-hov show``: the pictures of one run (docs/PICTURES.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from sumo_hov.cli.options import out_folder
from sumo_hov.model.params import ConfigError

HELP = "draw the pictures of one run (run it with --fcd)"
DESCRIPTION = (
    "Draw a run folder's time-space diagram, one merge (speed and acceleration of a, b and m with S_a, "
    "S_b and the rule that acted) and the queue, per site, as PNG and SVG (docs/PICTURES.md). Exit codes: "
    "0 done, 2 a folder that is not a finished run folder or holds no trajectories (run it with --fcd)."
)


def add_arguments(show: argparse.ArgumentParser) -> None:
    show.add_argument("folder", help="a run folder written with sumo-hov run --fcd")
    show.add_argument("--merge", type=int, metavar="N",
                      help="the merge to draw: its number among the site's merges, from 0 (default: the largest "
                           "disturbance)")  # fmt: skip
    show.add_argument("--site", help="draw this site only (default: every site)")
    show.add_argument("--out", help="output folder (default: FOLDER/pictures)")


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.analysis.pictures import draw_run
    from sumo_hov.analysis.trajectories import NoTrajectoriesError

    folder = Path(args.folder)
    try:
        drawn = draw_run(folder, out_folder(args, folder / "pictures"), merge=args.merge, site=args.site)
    except NoTrajectoriesError as err:
        raise ConfigError(str(err)) from None
    for paths in drawn["files"].values():
        for path in paths:
            print(path)
    return 0
