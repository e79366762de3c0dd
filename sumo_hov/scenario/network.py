"""The generated corridor: plain XML (nodes, edges, connections) -> netconvert -> .net.xml.

Layout, in the paper's coordinate x along the AV lane (x = 0 where the merge region
starts)::

    up     [-U, 0]       general lanes 0..G-1, AV lane G
    merge  [0, L]        general lanes, AV lane G, acceleration lane G+1 (the merge region)
    down   [L, L + Dn]   general lanes, AV lane G
    ramp   [x_g - e, 0]  one lane feeding the acceleration lane; hold point x_g on it

By default (``geometry.ramp_side = "left"``) the ramp joins on the left of the AV lane (the
AV lane is the leftmost mainline lane, as HOV lanes usually are). With ``"right"`` the lanes
are mirrored: the AV lane is lane 0 on ``up`` and ``down`` and lane 1 on ``merge``, the
acceleration lane lane 0, the general lanes left of the AV lane; the controller sees the same
site either way (its lanes by ID). The network is built without internal junction lanes, so a
vehicle's x is its lane position plus its edge's offset, exactly. Lane permissions
admit only the AV class on the AV lane, the ramp and the acceleration lane; the
general lanes admit every road class except AVs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from sumo_hov.control.geometry import MergeSite
from sumo_hov.scenario.config import Geometry
from sumo_hov.scenario.ids import AV_CLASS, DOWN, GENERAL_CLASSES, MERGE, RAMP, RAMP_ROUTE, RAMP_TYPE, UP
from sumo_hov.sumo.netconvert import (  # noqa: F401 - NetconvertError: build_network raises it, callers import it here
    NetconvertError,
    plain_element,
    run_netconvert,
    write_plain_files,
)

LANE_SPEED = 70.0
"""Speed limit of the AV lane and ramp [m/s]; the AVs' own v_max (vType maxSpeed) binds."""


@dataclass(frozen=True)
class NetworkSpec:
    """Edge IDs, lane indices and x offsets of the generated network."""

    geometry: Geometry

    @property
    def right(self) -> bool:
        """The ramp joins on the right of the AV lane (``geometry.ramp_side``)."""
        return self.geometry.ramp_side == "right"

    @property
    def av_lane(self) -> int:
        """Index of the AV lane on the edges ``up`` and ``down``."""
        return 0 if self.right else self.geometry.general_lanes

    @property
    def merge_av_lane(self) -> int:
        """Index of the AV lane on the edge ``merge`` (beside the acceleration lane)."""
        return 1 if self.right else self.geometry.general_lanes

    @property
    def accel_lane(self) -> int:
        """Index of the acceleration lane (merge region) on the merge edge."""
        return 0 if self.right else self.geometry.general_lanes + 1

    def lane_index(self, edge: str) -> int:
        """Index of the AV lane on a mainline edge."""
        return self.merge_av_lane if edge == MERGE else self.av_lane

    @property
    def ramp_length(self) -> float:
        """Length of the ramp edge [m]."""
        return -self.geometry.hold_x + self.geometry.ramp_extra

    @property
    def hold_pos(self) -> float:
        """Lane position of the hold point x_g on the ramp edge [m]."""
        return self.geometry.ramp_extra

    def edge_offsets(self) -> dict[str, float]:
        """x of each edge's start: x = lane position + offset."""
        g = self.geometry
        return {UP: -g.upstream_length, MERGE: 0.0, DOWN: g.merge_length, RAMP: -self.ramp_length}

    def edge_lengths(self) -> dict[str, float]:
        g = self.geometry
        return {UP: g.upstream_length, MERGE: g.merge_length, DOWN: g.downstream_length, RAMP: self.ramp_length}

    def mainline_length(self) -> float:
        """Route length of a mainline vehicle, from the start of ``up`` to the end of ``down``."""
        g = self.geometry
        return g.upstream_length + g.merge_length + g.downstream_length


def _fmt(value: float) -> str:
    return f"{value:.2f}"


def nodes_xml(spec: NetworkSpec) -> str:
    g = spec.geometry
    ramp_y = (3.2 * (g.general_lanes + 1) + 30.0) * (-1.0 if spec.right else 1.0)
    nodes = [
        ("main_start", -g.upstream_length, 0.0),
        ("merge_start", 0.0, 0.0),
        ("merge_end", g.merge_length, 0.0),
        ("main_end", g.merge_length + g.downstream_length, 0.0),
        ("ramp_start", -spec.ramp_length, ramp_y),
    ]
    rows = [f'    <node id="{n}" x="{_fmt(x)}" y="{_fmt(y)}" type="priority"/>' for n, x, y in nodes]
    return plain_element("nodes", rows)


def _lanes(spec: NetworkSpec, extra: list[str]) -> list[str]:
    """An edge's lanes from its rightmost: the general lanes and the AV lane(s) on their side."""
    general = [f'allow="{GENERAL_CLASSES}"'] * spec.geometry.general_lanes
    return extra[::-1] + general if spec.right else general + extra


def edges_xml(spec: NetworkSpec) -> str:
    g = spec.geometry
    lengths = spec.edge_lengths()
    av = f'allow="{AV_CLASS}" speed="{_fmt(LANE_SPEED)}"'
    edges = {
        UP: ("main_start", "merge_start", _lanes(spec, [av])),
        MERGE: ("merge_start", "merge_end", _lanes(spec, [av, av])),
        DOWN: ("merge_end", "main_end", _lanes(spec, [av])),
        RAMP: ("ramp_start", "merge_start", [av]),
    }
    rows = []
    for edge_id, (src, dst, lanes) in edges.items():
        rows.append(
            f'    <edge id="{edge_id}" from="{src}" to="{dst}" numLanes="{len(lanes)}" '
            f'speed="{_fmt(g.general_speed)}" length="{_fmt(lengths[edge_id])}" priority="2">'
        )
        rows += [f'        <lane index="{i}" {attrs}/>' for i, attrs in enumerate(lanes)]
        rows.append("    </edge>")
    return plain_element("edges", rows)


def connections_xml(spec: NetworkSpec) -> str:
    rows, shift = [], 1 if spec.right else 0
    for i in range(spec.geometry.general_lanes + 1):
        rows.append(f'    <connection from="{UP}" to="{MERGE}" fromLane="{i}" toLane="{i + shift}"/>')
        rows.append(f'    <connection from="{MERGE}" to="{DOWN}" fromLane="{i + shift}" toLane="{i}"/>')
    rows.append(f'    <connection from="{RAMP}" to="{MERGE}" fromLane="0" toLane="{spec.accel_lane}"/>')
    return plain_element("connections", rows)


PLAIN_FILES = ("hov.nod.xml", "hov.edg.xml", "hov.con.xml")
NET_FILE = "hov.net.xml"


def write_plain_xml(spec: NetworkSpec, folder: Path) -> list[Path]:
    """Write the plain-XML sources of the network into ``folder``."""
    return write_plain_files(folder, PLAIN_FILES, (nodes_xml(spec), edges_xml(spec), connections_xml(spec)))


def build_network(spec: NetworkSpec, folder: Path) -> Path:
    """Write the plain XML and run netconvert; return the path of the built .net.xml.

    netconvert's header comment (date, absolute paths) is replaced by a fixed one, so
    that building the same spec twice gives byte-identical files.
    """
    folder = Path(folder)
    write_plain_xml(spec, folder)
    header = f"<!-- built by sumo-hov from {quoteattr(', '.join(PLAIN_FILES))[1:-1]} with netconvert -->"
    return run_netconvert(folder, PLAIN_FILES, NET_FILE, header, internal_links=False)


SHIPPED: dict[str, Geometry] = {"default": Geometry()}
"""Networks kept under ``networks/``: the geometry of every shipped scenario."""


def regenerate(folder: Path) -> list[Path]:
    """Rebuild every shipped network into ``folder/<name>/``; return the built nets."""
    return [build_network(NetworkSpec(geometry), Path(folder) / name) for name, geometry in SHIPPED.items()]


def merge_site(spec: NetworkSpec, name: str = "ramp") -> MergeSite:
    """The merge site of a network generated from ``spec`` (s = x there)."""
    offsets = spec.edge_offsets()
    accel = f"{MERGE}_{spec.accel_lane}"
    return MergeSite(
        name=name,
        av_lanes={f"{e}_{spec.lane_index(e)}": offsets[e] for e in (UP, MERGE, DOWN)},
        s0=0.0,
        ramp_lanes={f"{RAMP}_0": offsets[RAMP], accel: offsets[MERGE]},
        accel_lanes={accel: spec.merge_av_lane},
        merge_length=spec.geometry.merge_length,
        hold_x=spec.geometry.hold_x,
        hold_lane=f"{RAMP}_0",
        ramp_route=RAMP_ROUTE,
        ramp_types=(RAMP_TYPE,),
    )
