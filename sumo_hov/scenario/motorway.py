"""Motorways built the way an OSM import is: the plugin's test bed on real geometry.

netconvert's ``--ramps.guess`` turns plain on- and off-ramps into what every OSM import has: each
on-ramp joins an ``<edge>-AddedOnRampEdge`` whose extra right lane is a ~100 m acceleration lane
that ends; each off-ramp leaves from an ``<edge>-AddedOffRampEdge`` where the rightmost lane splits
at the junction into the exit's deceleration lane and the through lane. Edge IDs look like OSM's
(``-4711#0``, ``-4711#1``, ...), junctions have internal lanes. A second pass sets the permissions
a study would: the rightmost through lane is the AV lane (``custom1`` only: lane 0 of the plain
edges, lane 1 of the added ones), so its lane index changes from edge to edge; ramps, acceleration
and deceleration lanes are ``custom1`` only; the other lanes carry general traffic.

The demand: AVs on the AV lane (a share of them leaving by each off-ramp, which needs no lane
change), connected AVs on every on-ramp and general traffic, all as Poisson flows that SUMO draws
with its own seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from sumo_hov.model.params import ModelParams
from sumo_hov.scenario.demand import av_vtype
from sumo_hov.scenario.ids import AV_CLASS
from sumo_hov.sumo.netconvert import netconvert, plain_element, write_plain_files

NET_FILE, ROUTE_FILE, CONFIG_FILE = "motorway.net.xml", "motorway.rou.xml", "motorway.sumocfg"
PLAIN_FILES = ("motorway.nod.xml", "motorway.edg.xml")
RAW_FILE, PATCH_FILE = "motorway.raw.net.xml", "motorway.perm.edg.xml"
AV_TYPE, RAMP_TYPE, CAR_TYPE = "cav", "cav_ramp", "car"
MOTORWAY_SPEED = 36.11
"""[m/s] 130 km/h."""
RAMP_SPEED = 19.44
"""[m/s] 70 km/h, an ordinary ramp."""
LOOP_SPEED = 11.11
"""[m/s] 40 km/h, the loop ramp of a cloverleaf."""
HEADER = "<!-- built by sumo_hov.scenario.motorway with netconvert -->"


@dataclass(frozen=True)
class MotorwaySpec:
    """A motorway with on- and off-ramps at its junctions, upstream to downstream."""

    ramps: tuple[str, ...] = ("on", "off", "on", "off")
    """``on`` or ``off``, one per junction between two mainline sections."""
    on_speeds: tuple[float, ...] = ()
    """Speed limit of each on-ramp [m/s] (default :data:`RAMP_SPEED` for all)."""
    section_length: float = 1000.0
    lanes: int = 3
    ramp_length: float = 400.0
    way: str = "-4711"
    """The OSM way whose pieces are the mainline edges ``<way>#0``, ``<way>#1``, ..."""

    def __post_init__(self) -> None:
        if any(kind not in ("on", "off") for kind in self.ramps):
            raise ValueError(f"ramps: each is 'on' or 'off', got {self.ramps!r}")
        if self.on_speeds and len(self.on_speeds) != self.ramps.count("on"):
            raise ValueError("on_speeds: one speed per on-ramp")

    def section(self, i: int) -> str:
        return f"{self.way}#{i}"

    @property
    def sections(self) -> int:
        return len(self.ramps) + 1

    def on_ramps(self) -> list[tuple[int, str, float]]:
        """(junction, ramp edge, speed) of each on-ramp; junction j joins sections j-1 and j."""
        speeds = self.on_speeds or (RAMP_SPEED,) * self.ramps.count("on")
        joins = [j for j, kind in enumerate(self.ramps, start=1) if kind == "on"]
        return [(j, f"on{n}#0", speed) for n, (j, speed) in enumerate(zip(joins, speeds, strict=True))]

    def off_ramps(self) -> list[tuple[int, str]]:
        """(junction, ramp edge) of each off-ramp."""
        splits = [j for j, kind in enumerate(self.ramps, start=1) if kind == "off"]
        return [(j, f"off{n}#0") for n, j in enumerate(splits)]


def plain_xml(spec: MotorwaySpec) -> tuple[str, str]:
    """Nodes and edges of the motorway before netconvert guesses its ramps."""
    length, drop = spec.section_length, 0.12 * spec.ramp_length  # a shallow join, as real ramps have
    nodes = [f'    <node id="j{j}" x="{j * length:.2f}" y="0.00"/>' for j in range(spec.sections + 1)]
    edges = [f'    <edge id="{spec.section(i)}" from="j{i}" to="j{i + 1}" numLanes="{spec.lanes}" '
             f'speed="{MOTORWAY_SPEED}" priority="10"/>' for i in range(spec.sections)]  # fmt: skip
    for j, edge, speed in spec.on_ramps():
        nodes.append(f'    <node id="{edge}_start" x="{j * length - 0.8 * spec.ramp_length:.2f}" y="{-drop:.2f}"/>')
        edges.append(f'    <edge id="{edge}" from="{edge}_start" to="j{j}" numLanes="1" speed="{speed}" priority="5"/>')
    for j, edge in spec.off_ramps():
        nodes.append(f'    <node id="{edge}_end" x="{j * length + 0.8 * spec.ramp_length:.2f}" y="{-drop:.2f}"/>')
        edges.append(
            f'    <edge id="{edge}" from="j{j}" to="{edge}_end" numLanes="1" speed="{RAMP_SPEED}" priority="5"/>'
        )
    return plain_element("nodes", nodes), plain_element("edges", edges)


def mainline(spec: MotorwaySpec) -> list[tuple[str, int]]:
    """The mainline's edges upstream to downstream, each with its AV lane's index."""
    ons = {j for j, _, _ in spec.on_ramps()}
    offs = {j for j, _ in spec.off_ramps()}
    out = []
    for i in range(spec.sections):
        if i in ons:
            out.append((f"{spec.section(i)}-AddedOnRampEdge", 1))
        out.append((spec.section(i), 0))
        if i + 1 in offs:
            out.append((f"{spec.section(i)}-AddedOffRampEdge", 1))
    return out


def av_lanes(spec: MotorwaySpec) -> list[str]:
    """The lanes of the AV lane, upstream to downstream."""
    return [f"{edge}_{index}" for edge, index in mainline(spec)]


def permissions_xml(spec: MotorwaySpec) -> str:
    """The patch that makes the rightmost through lane the AV lane and the ramps AV-only."""
    ramps = [edge for _, edge, _ in spec.on_ramps()] + [edge for _, edge in spec.off_ramps()]
    return permissions_patch(mainline(spec), spec.lanes, ramps)


def permissions_patch(edges: Sequence[tuple[str, int]], through_lanes: int, ramps: Sequence[str]) -> str:
    """A netconvert edge patch: on each mainline edge (with its AV lane's index) the lanes up to
    the AV lane (an added acceleration or deceleration lane, the AV lane) admit only the AV class
    and the ``through_lanes - 1`` lanes left of it do not; the ``ramps`` admit only the AV class."""
    rows = []
    for edge, av_index in edges:
        lanes = [f'<lane index="{i}" allow="{AV_CLASS}"/>' for i in range(av_index + 1)]  # added lane, AV lane
        lanes += [f'<lane index="{i}" disallow="{AV_CLASS}"/>' for i in range(av_index + 1, av_index + through_lanes)]
        rows.append(f'    <edge id="{edge}">{"".join(lanes)}</edge>')
    rows += [f'    <edge id="{edge}" allow="{AV_CLASS}"/>' for edge in ramps]
    return plain_element("edges", rows)


def build(folder: str | Path, spec: MotorwaySpec) -> Path:
    """Build ``motorway.net.xml`` in ``folder``: netconvert with ``--ramps.guess`` on the plain
    XML, then the permissions patch; return the net's path."""
    folder = Path(folder)
    write_plain_files(folder, PLAIN_FILES, plain_xml(spec))
    nod, edg = PLAIN_FILES
    netconvert(folder, ["--node-files", nod, "--edge-files", edg, "--ramps.guess", "true"], RAW_FILE, HEADER)
    return apply_patch(folder, permissions_xml(spec), HEADER)


def apply_patch(folder: Path, patch: str, header: str) -> Path:
    """Write ``patch`` (an edge patch) as ``motorway.perm.edg.xml`` and build ``motorway.net.xml``
    from ``motorway.raw.net.xml`` with it (netconvert's second pass); return the net's path."""
    write_plain_files(folder, (PATCH_FILE,), (patch,))
    return netconvert(folder, ["--sumo-net-file", RAW_FILE, "--edge-files", PATCH_FILE], NET_FILE, header)


@dataclass(frozen=True)
class MotorwayDemand:
    """Flows [veh/h], Poisson (SUMO's ``period="exp(...)"``), from t = 0 to the end."""

    av: float = 1200.0
    """AVs entering the AV lane upstream (through traffic and exiting AVs together)."""
    exit_share: float = 0.2
    """Share of those AVs that leave by an off-ramp, spread evenly over the off-ramps."""
    ramp: float = 150.0
    """Connected AVs entering by each on-ramp."""
    general: float = 2400.0
    """General traffic on the other lanes."""


def flow(fid: str, vtype: str, origin: str, dest: str, veh_per_h: float, end: float, lane: str) -> str:
    """A route file's Poisson ``<flow>`` from edge ``origin`` to edge ``dest``, at full speed."""
    return (f'    <flow id="{fid}" type="{vtype}" from="{origin}" to="{dest}" begin="0" end="{end:g}" '
            f'period="exp({veh_per_h / 3600.0:.6g})" departLane="{lane}" departSpeed="max"/>')  # fmt: skip


def vtypes(p: ModelParams) -> list[str]:
    """The vTypes: the AVs (``cav``) and ramp AVs (``cav_ramp``) of the AV class, the cars."""
    return [av_vtype(AV_TYPE, p, driver_attrs=False, speedDev="0", color="0,160,255"),  # automated: no speed spread
            av_vtype(RAMP_TYPE, p, driver_attrs=False, speedDev="0", color="255,140,0"),
            f'    <vType id="{CAR_TYPE}" vClass="passenger" color="180,180,180"/>']  # fmt: skip


def routes_xml(spec: MotorwaySpec, demand: MotorwayDemand, p: ModelParams, end: float) -> str:
    """The route file: the AV and car vTypes and one flow per origin and destination."""
    first, last = spec.section(0), spec.section(spec.sections - 1)
    offs = spec.off_ramps()
    through = demand.av * (1.0 - (demand.exit_share if offs else 0.0))
    rows = [*vtypes(p), flow("av", AV_TYPE, first, last, through, end, "0")]
    exiting = demand.av * demand.exit_share / max(len(offs), 1)
    rows += [flow(f"av_{edge.split('#')[0]}", AV_TYPE, first, edge, exiting, end, "0") for _, edge in offs]
    rows += [flow(f"ramp_{edge.split('#')[0]}", RAMP_TYPE, edge, last, demand.ramp, end, "0")
             for _, edge, _ in spec.on_ramps()]  # fmt: skip
    rows.append(flow("car", CAR_TYPE, first, last, demand.general, end, "best"))
    return plain_element("routes", sorted(rows, key=lambda row: "<flow" in row))


def write_config(folder: str | Path, spec: MotorwaySpec, demand: MotorwayDemand, p: ModelParams, end: float) -> Path:
    """The route file and a ``motorway.sumocfg`` naming the net and the routes (the user's own
    configuration, as a study would have it: none of the options the plugin needs)."""
    return write_sumocfg(folder, routes_xml(spec, demand, p, end), end)


def write_sumocfg(folder: str | Path, routes: str, end: float) -> Path:
    """Write ``routes`` as ``motorway.rou.xml`` and a ``motorway.sumocfg`` naming
    ``motorway.net.xml`` and it, ending at ``end``; return the configuration's path."""
    folder = Path(folder)
    write_plain_files(folder, (ROUTE_FILE,), (routes,))
    config = (f'<configuration>\n    <input>\n        <net-file value="{NET_FILE}"/>\n'
              f'        <route-files value="{ROUTE_FILE}"/>\n    </input>\n'
              f'    <time>\n        <end value="{end:g}"/>\n    </time>\n</configuration>\n')  # fmt: skip
    write_plain_files(folder, (CONFIG_FILE,), (config,))
    return folder / CONFIG_FILE
