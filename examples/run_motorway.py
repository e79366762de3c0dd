"""The plugin on a motorway built the way an OSM import is (sumo_hov.scenario.motorway), headless.

    python examples/run_motorway.py [--duration 1500] [--on-speeds 19.44,11.11] [--seed 1] [--out motorway_run]

Builds the motorway and its own .sumocfg (netconvert --ramps.guess: AddedOnRampEdge acceleration
lanes, exits fed by a lane split, IDs like -4711#0), runs it as ``sumo-hov corridor`` does (the
controller at every merge site found; late merges: no vehicle is removed) and prints the result:
the AV lane's and each site's figures, SUMO's collisions and teleports, the vehicle balance, the
delays per vType, and whether every exiting AV left by its exit.
"""

from __future__ import annotations

import argparse
import json
import xml.etree.ElementTree as ET
from pathlib import Path

from sumo_hov.experiments.corridor import CorridorRun, read_sumocfg, run_corridor
from sumo_hov.model.params import ModelParams
from sumo_hov.scenario import motorway as mw


def exits_taken(tripinfo: Path) -> tuple[int, int]:
    """(exiting AVs that arrived, of them those that arrived on their off-ramp)."""
    trips = [t for t in ET.parse(tripinfo).getroot() if t.get("id", "").startswith("av_off")]
    return len(trips), sum(t.get("arrivalLane", "").startswith("off") for t in trips)


def run(folder: Path, spec: mw.MotorwaySpec, duration: float, seed: int = 1) -> dict:
    """One run of the motorway's own .sumocfg under the plugin (``sumo-hov corridor``'s run); its
    result, with how the exiting AVs left."""
    p = ModelParams(v_max=mw.MOTORWAY_SPEED)
    mw.build(folder, spec)
    config = read_sumocfg(mw.write_config(folder, spec, mw.MotorwayDemand(), p, duration))
    lanes = mw.av_lanes(spec)
    corridor = CorridorRun(config, lambda net: lanes, (mw.AV_TYPE,), (mw.RAMP_TYPE,), p, seed=seed)
    result = run_corridor(corridor, folder / "run")
    exiting, by_exit = exits_taken(folder / "run" / "tripinfo.xml")
    return {**result, "exiting_avs_arrived": exiting, "left_by_their_exit": by_exit}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=1500.0)
    parser.add_argument("--ramps", default="on,off,on,off", help="on/off, one per junction, upstream first")
    parser.add_argument("--on-speeds", default="", help="speed limit of each on-ramp [m/s], comma-separated")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", default="motorway_run")
    args = parser.parse_args()
    speeds = tuple(float(v) for v in args.on_speeds.split(",") if v)
    spec = mw.MotorwaySpec(ramps=tuple(args.ramps.split(",")), on_speeds=speeds)
    print(json.dumps(run(Path(args.out), spec, args.duration, args.seed), indent=2))


if __name__ == "__main__":
    main()
