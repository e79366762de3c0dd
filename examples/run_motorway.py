"""The plugin on a motorway built the way an OSM import is (sumo_hov.scenario.motorway), headless.

    python examples/run_motorway.py [--duration 1500] [--on-speeds 19.44,11.11] [--seed 1] [--out motorway_run]

Builds the motorway (netconvert --ramps.guess: AddedOnRampEdge acceleration lanes, exits fed by
a lane split, IDs like -4711#0), finds its merge sites, attaches the controller at every one
(late merges: no vehicle is removed) and prints the AV lane's and each site's figures, SUMO's
collisions and teleports, the vehicle balance and whether every exiting AV left by its exit.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import libsumo

from sumo_hov.model.params import ModelParams
from sumo_hov.plugin import attach, find_sites
from sumo_hov.scenario import motorway as mw
from sumo_hov.sumo.netfile import load_net


def sumo_args(cfg: Path, folder: Path, seed: int) -> list[str]:
    """The user's configuration plus what the plugin needs (ballistic steps, physical collisions)."""
    return ["sumo", "-c", str(cfg), "--step-length", "0.1", "--step-method.ballistic", "true",
            "--collision.mingap-factor", "0", "--collision.action", "warn", "--time-to-teleport", "-1",
            "--no-step-log", "true", "--no-warnings", "true", "--seed", str(seed),
            "--collision-output", str(folder / "collisions.xml"),
            "--tripinfo-output", str(folder / "tripinfo.xml")]  # fmt: skip


def exits_taken(tripinfo: Path) -> tuple[int, int]:
    """(exiting AVs that arrived, of them those that arrived on their off-ramp)."""
    trips = [t for t in ET.parse(tripinfo).getroot() if t.get("id", "").startswith("av_off")]
    return len(trips), sum(t.get("arrivalLane", "").startswith("off") for t in trips)


def run(folder: Path, spec: mw.MotorwaySpec, duration: float, seed: int = 1) -> dict:
    """One run of the motorway under the plugin; its figures."""
    p = ModelParams(v_max=mw.MOTORWAY_SPEED)
    net = mw.build(folder, spec)
    cfg = mw.write_config(folder, spec, mw.MotorwayDemand(), p, duration)
    lanes = mw.av_lanes(spec)
    sites = [dataclasses.replace(s, ramp_types=(mw.RAMP_TYPE,)) for s in find_sites(load_net(net), lanes)]
    libsumo.start(sumo_args(cfg, folder, seed))
    balance = {"loaded": 0, "inserted": 0, "arrived": 0, "teleports": 0}
    try:
        ctrl = attach(libsumo, lanes, sites, params=p, av_types=(mw.AV_TYPE,))
        while libsumo.simulation.getTime() < duration:
            libsumo.simulationStep()
            ctrl.step()
            sim = libsumo.simulation
            balance["loaded"] += sim.getLoadedNumber()
            balance["inserted"] += sim.getDepartedNumber()
            balance["arrived"] += sim.getArrivedNumber()
            balance["teleports"] += sim.getStartingTeleportNumber()
        balance["running"] = libsumo.vehicle.getIDCount()
        balance["not_inserted"] = len(libsumo.simulation.getPendingVehicles())
    finally:
        libsumo.close()
    balance["removed"] = balance["inserted"] - balance["arrived"] - balance["running"]
    exiting, by_exit = exits_taken(folder / "tripinfo.xml")
    collisions = len(ET.parse(folder / "collisions.xml").getroot())
    return {"av_lane": ctrl.lane_metrics(duration), "sites": ctrl.site_metrics(duration), "balance": balance,
            "collisions": collisions, "exiting_avs_arrived": exiting, "left_by_their_exit": by_exit}  # fmt: skip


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
