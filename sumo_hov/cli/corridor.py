"""``sumo-hov corridor``: your own .sumocfg under the controller, attached at every merge site found."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from sumo_hov.cli.av_lane import add_av_lane_options, add_site_options, av_lanes_of
from sumo_hov.cli.options import add_emissions_option, add_set_option, check_out, model_params, out_folder
from sumo_hov.model.params import ConfigError

HELP = "run your own .sumocfg with the controller at every site"
DESCRIPTION = (
    "Run a SUMO configuration sumo-hov did not write (your network, routes, additional files and options) "
    "with the controller attached at every on-ramp that joins the AV lane, and write a run folder: "
    "result.json (the AV lane's and each site's figures, the sites, the options added or changed, the "
    "vehicle balance, trip delays, CO2, fuel and electricity per vType and vClass), events.csv and SUMO's "
    "outputs. Exit codes: 0 done, 2 bad input (a missing or malformed .sumocfg or file it names, an AV "
    "lane that does not exist, no site found, a vType not loaded), 1 SUMO failed."
)


def add_arguments(corridor: argparse.ArgumentParser) -> None:
    corridor.add_argument("sumocfg", help="your SUMO configuration (.sumocfg)")
    add_av_lane_options(corridor)
    corridor.add_argument("--av-types", nargs="+", default=["av"], metavar="TYPE",
                          help="vTypes of the mainline AVs (default av)")  # fmt: skip
    add_site_options(corridor)
    add_set_option(corridor)
    corridor.add_argument("--duration", type=float, help="simulated time [s] (default: the configuration's end)")
    corridor.add_argument("--seed", type=int, default=1, help="SUMO's seed (default 1)")
    corridor.add_argument("--gui", action="store_true", help="watch it in sumo-gui (uses TraCI)")
    corridor.add_argument("--fcd", action="store_true",
                          help="write the sites' trajectories for sumo-hov show (docs/PICTURES.md)")  # fmt: skip
    add_emissions_option(corridor)
    corridor.add_argument("--out", help="output folder (default: runs/corridor-<time>-seed<N>)")
    corridor.add_argument("--json", action="store_true", help="print the result as one JSON object")


def execute(args: argparse.Namespace) -> int:
    from sumo_hov.control.geometry import SiteError
    from sumo_hov.experiments.corridor import CorridorRun, read_sumocfg, run_corridor

    params = model_params(args.set)
    config = read_sumocfg(args.sumocfg)
    out = out_folder(args, Path("runs") / f"corridor-{time.strftime('%Y%m%d-%H%M%S')}-seed{args.seed}")
    check_out(out)
    run = CorridorRun(config, lambda net: av_lanes_of(args, net), tuple(args.av_types), tuple(args.ramp_types),
                      params, args.hold_x, args.duration, args.seed, args.emissions, args.fcd)  # fmt: skip
    try:
        result = run_corridor(run, out, gui=args.gui)
    except SiteError as err:
        raise ConfigError(str(err)) from None
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        lane, balance = result["av_lane"], result["balance"]
        print(f"{out}: {lane['merges']} merges at {len(result['sites'])} sites, {result['collisions']} collisions, "
              f"smallest gap {lane['min_gap_m']:.2f} m, vehicles inserted {balance['inserted']}, arrived "
              f"{balance['arrived']}, running {balance['running']}, removed {balance['removed']}")  # fmt: skip
    return 0
