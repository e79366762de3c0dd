"""The two-ramp corridor in sumo-gui, driven by sumo-hov over TraCI.

    python examples/corridor_gui.py [--duration 900] [--side left|right]

Same corridor as ``run_corridor.py``; SUMO runs as sumo-gui and the controller is attached
to the TraCI connection as a ``traci.StepListener``. Press play in the GUI (or pass
``--start``); AVs are blue, ramp AVs orange, general traffic grey.
"""

import argparse
from pathlib import Path

import corridor_net
import sumolib
import traci

from sumo_hov.plugin import attach


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=900.0)
    parser.add_argument("--side", choices=("left", "right"), default="left")
    parser.add_argument("--out", default="corridor_gui")
    parser.add_argument("--start", action="store_true", help="start the simulation without pressing play")
    args = parser.parse_args()
    folder = Path(args.out)
    corridor_net.build(folder, args.side)
    corridor_net.routes(folder, args.duration, side=args.side)
    extra = ["--quit-on-end", "true"] + (["--start", "true"] if args.start else [])
    traci.start([sumolib.checkBinary("sumo-gui"), *corridor_net.sumo_args(folder, args.duration), *extra])
    try:
        ctrl = attach(traci, corridor_net.lane_ids(args.side)["av_lanes"], corridor_net.sites(args.side),
                      av_types=("cav",))  # fmt: skip
        listener = traci.addStepListener(ctrl.step_listener())
        while traci.simulation.getTime() < args.duration:
            traci.simulationStep()
        traci.removeStepListener(listener)
    finally:
        traci.close()
    for name, metrics in ctrl.site_metrics(args.duration).items():
        print(name, metrics)


if __name__ == "__main__":
    main()
