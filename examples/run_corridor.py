"""Attach sumo-hov to a corridor it did not generate and run it headless with libsumo.

    python examples/run_corridor.py [--duration 900] [--side left|right] [--out corridor_run] [--fcd]

Builds the two-ramp corridor of ``corridor_net.py`` (curved ramps, internal junction lanes,
general traffic, its own IDs), starts SUMO through libsumo, attaches the controller as a
step listener, and prints the metrics of each merge site and of the AV lane. With ``--fcd``
it also writes the trajectories of both sites' windows, for ``sumo-hov show corridor_run``.
"""

import argparse
import json
from pathlib import Path

import corridor_net
import libsumo

from sumo_hov.analysis.trajectory_files import plugin_fcd_options, write_trajectories
from sumo_hov.plugin import attach


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=900.0)
    parser.add_argument("--side", choices=("left", "right"), default="left")
    parser.add_argument("--out", default="corridor_run")
    parser.add_argument("--fcd", action="store_true", help="write trajectories (docs/PICTURES.md)")
    args = parser.parse_args()
    folder = Path(args.out)
    corridor_net.build(folder, args.side)
    corridor_net.routes(folder, args.duration, side=args.side)
    av_lanes, sites = corridor_net.lane_ids(args.side)["av_lanes"], corridor_net.sites(args.side)
    fcd = plugin_fcd_options(folder, folder / "corridor.net.xml", av_lanes, sites) if args.fcd else []
    libsumo.start(["sumo", *corridor_net.sumo_args(folder, args.duration), *fcd])
    try:
        ctrl = attach(libsumo, av_lanes, sites, av_types=("cav",))
        if args.fcd:
            ctrl.record_trajectories()
        listener = libsumo.addStepListener(ctrl.step_listener())
        while libsumo.simulation.getTime() < args.duration:
            libsumo.simulationStep()
        libsumo.removeStepListener(listener)
        collisions = libsumo.simulation.getCollidingVehiclesNumber()
    finally:
        libsumo.close()
    if args.fcd:
        write_trajectories(folder, ctrl)  # with events.csv
    else:
        ctrl.write_events(folder / "events.csv")
    print(json.dumps({"sites": ctrl.site_metrics(args.duration), "av_lane": ctrl.lane_metrics(args.duration),
                      "colliding_vehicles_last_step": collisions}, indent=2))  # fmt: skip
    print(f"events: {folder / 'events.csv'}")


if __name__ == "__main__":
    main()
