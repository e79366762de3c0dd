"""Your OSM corridor (docs/PLUGIN.md): a motorway imported from OpenStreetMap with netconvert, its
rightmost through lane made the AV lane, and a demand and a .sumocfg for ``sumo-hov corridor``.

    python examples/osm_corridor/build.py [--osm examples/osm_corridor/motorway.osm] [--out osm_run] [--end 600]

1. netconvert's OSM importer with the usual OSM options (``--ramps.guess``: each
   on-ramp gets an ``<edge>-AddedOnRampEdge`` with an acceleration lane, each off-ramp an
   ``<edge>-AddedOffRampEdge`` with a deceleration lane) writes ``motorway.raw.net.xml``.
2. An edge patch read off the imported network by the OSM types netconvert keeps: on every
   ``highway.motorway`` edge the rightmost of its three through lanes (lane 0 of a plain edge,
   lane 1 of an added one) and the added lane admit only ``custom1``, the other lanes do not;
   every ``highway.motorway_link`` admits only ``custom1``. netconvert's second pass applies it:
   ``motorway.net.xml``.
3. The demand by the edges the import gave (``sumo-hov sites`` lists them): AVs (vType ``cav``,
   vClass ``custom1``) on the AV lane, a share of them leaving by the off-ramp, connected AVs
   (``cav_ramp``) on each on-ramp, cars (``car``, vClass ``passenger``) on the other lanes, as
   Poisson flows; and ``motorway.sumocfg`` with an end time.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sumo_hov.model.params import ModelParams
from sumo_hov.scenario import motorway as mw
from sumo_hov.sumo.netconvert import netconvert, plain_element
from sumo_hov.sumo.netfile import load_net

OSM_FILE = Path(__file__).resolve().parent / "motorway.osm"
OSM_OPTIONS = ["--geometry.remove", "true", "--ramps.guess", "true", "--junctions.join", "true",
               "--tls.guess", "false", "--output.original-names", "true"]  # fmt: skip
"""The usual options of an OSM import (no traffic lights to guess on a motorway; each lane keeps
the OSM way it came from as its ``origId``)."""
HEADER = "<!-- built by examples/osm_corridor/build.py with netconvert from an OSM file -->"
THROUGH_LANES = 3
MOTORWAY, LINK = "highway.motorway", "highway.motorway_link"
ENTRY, EXIT = "-31001", "31002#2"
"""The mainline's first and last edges: way 31001 is drawn against its traffic (oneway=-1), and
netconvert splits way 31002 where the ramps meet it."""
ON_RAMPS, OFF_RAMPS = ("31101", "31103"), ("31102",)


def import_osm(folder: Path, osm: Path = OSM_FILE) -> Path:
    """netconvert's OSM import of ``osm`` into ``folder/motorway.raw.net.xml``; its path."""
    return netconvert(folder, ["--osm-files", str(Path(osm).resolve()), *OSM_OPTIONS], mw.RAW_FILE, HEADER)


def av_lane_patch(raw_net: Path) -> str:
    """The edge patch that makes the rightmost through lane of every motorway edge the AV lane
    and the ramps AV-only (an added lane is the edge's lane 0, so the AV lane is lane 1 there)."""
    edges = [edge for edge in load_net(raw_net).getEdges() if edge.getFunction() != "internal"]
    mainline = [(e.getID(), e.getLaneNumber() - THROUGH_LANES) for e in edges if e.getType() == MOTORWAY]
    ramps = [e.getID() for e in edges if e.getType() == LINK]
    return mw.permissions_patch(mainline, THROUGH_LANES, ramps)


def routes_xml(demand: mw.MotorwayDemand, p: ModelParams, end: float) -> str:
    """The vTypes and the Poisson flows, by the imported edges' IDs."""
    exiting = demand.av * demand.exit_share / len(OFF_RAMPS)
    rows = [*mw.vtypes(p), mw.flow("av", mw.AV_TYPE, ENTRY, EXIT, demand.av - exiting * len(OFF_RAMPS), end, "0")]
    rows += [mw.flow(f"av_{off}", mw.AV_TYPE, ENTRY, off, exiting, end, "0") for off in OFF_RAMPS]
    rows += [mw.flow(f"ramp_{on}", mw.RAMP_TYPE, on, EXIT, demand.ramp, end, "0") for on in ON_RAMPS]
    rows.append(mw.flow("car", mw.CAR_TYPE, ENTRY, EXIT, demand.general, end, "best"))
    return plain_element("routes", rows)


def build(folder: str | Path, osm: Path = OSM_FILE, end: float = 600.0) -> Path:
    """Import ``osm`` into ``folder``, make the AV lane, write the demand and ``motorway.sumocfg``
    (ending at ``end`` [s]); return the configuration's path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    raw = import_osm(folder, osm)
    mw.apply_patch(folder, av_lane_patch(raw), HEADER)
    p = ModelParams(v_max=mw.MOTORWAY_SPEED)  # the AVs' maxSpeed: 130 km/h, the motorway's limit
    return mw.write_sumocfg(folder, routes_xml(mw.MotorwayDemand(), p, end), end)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--osm", type=Path, default=OSM_FILE, help="the OSM file (default: the hand-made one here)")
    parser.add_argument("--out", type=Path, default=Path("osm_run"), help="output folder (default osm_run)")
    parser.add_argument("--end", type=float, default=600.0, help="the configuration's end time [s] (default 600)")
    args = parser.parse_args()
    print(build(args.out, args.osm, args.end))


if __name__ == "__main__":
    main()
