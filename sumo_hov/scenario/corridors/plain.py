"""A test corridor's road as netconvert's plain XML (nodes, edges, connections), and its build.

Every edge carries an explicit ``length``, so netconvert's lane lengths are exactly the spec's;
the shapes only place the lanes (the package doc says where and why).
"""

from __future__ import annotations

import math
from pathlib import Path

from sumo_hov.scenario.corridors.layout import Edge, edge_y, general_indices, lane_y, mainline, outer_general, roles
from sumo_hov.scenario.corridors.spec import (
    AV_SPEED,
    EXIT_LENGTH,
    GENERAL_SPEED,
    LANE_WIDTH,
    NET_FILE,
    PLAIN_FILES,
    PLAIN_TAGS,
    CorridorSpec,
)
from sumo_hov.scenario.ids import AV_CLASS, GENERAL_CLASSES
from sumo_hov.sumo.netconvert import plain_element, run_netconvert, write_plain_files

Rows = tuple[str, str, str]
"""One node, one edge and one connection row: what each branch (ramp, entry, exit) adds."""


def _sine(dx: float, dy: float, n: int) -> list[tuple[float, float]]:
    """Quarter-sine bend from (-dx, dy) (horizontal there) to (0, 0), relative to its end."""
    return [(-dx + dx * i / n, dy * math.cos(i / n * math.pi / 2)) for i in range(n + 1)]


def _polyline_length(pts: list[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))


def _ramp_shape(x_end: float, y_end: float, length: float, sign: float, curved: bool) -> list[tuple[float, float]]:
    """Shape of a ramp of road length ``length`` ending at (x_end, y_end), coming from side ``sign``."""
    if not curved:
        dy = 0.1 * length
        return [(x_end - math.sqrt(length**2 - dy**2), y_end + sign * dy), (x_end, y_end)]
    dy, lo, hi = 0.35 * length, 0.0, length
    for _ in range(60):  # horizontal extent that gives the bend the road length
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _polyline_length(_sine(mid, dy, 16)) < length else (lo, mid)
    return [(x_end + x, y_end + sign * y) for x, y in _sine(lo, dy, 16)]


def _shape(pts: list[tuple[float, float]]) -> str:
    return " ".join(f"{x:.2f},{y:.2f}" for x, y in pts)


def _side_sign(spec: CorridorSpec) -> float:
    """+1 where the ramps come from the left of the mainline, -1 from the right."""
    return 1.0 if spec.side == "left" else -1.0


def _end_node(edge: Edge, nxt: Edge | None) -> str:
    """The node where a mainline edge ends (the package doc's sketch)."""
    if nxt is None:
        return "T"
    if edge.kind == "acc":
        return f"E{edge.site}"
    if edge.kind == "weave":
        return "X"
    return f"M{nxt.site}" if nxt.kind == "acc" else "J"


def _node_xs(edges: list[Edge]) -> dict[str, float]:
    """x of every mainline node, S first, upstream to downstream."""
    node_x, x = {"S": 0.0}, 0.0
    for edge, nxt in zip(edges, [*edges[1:], None], strict=True):
        x += edge.length
        node_x[_end_node(edge, nxt)] = x
    return node_x


def _lane_rows(spec: CorridorSpec, kind: str) -> str:
    """The ``<lane>`` rows of a mainline edge: permissions and speed limit by role (a weave
    section's general lanes admit AVs, which change there towards the exit)."""
    avs_too = spec.avs_on_general or kind == "weave"
    general_allow = GENERAL_CLASSES + (f" {AV_CLASS}" if avs_too else "")
    lanes = []
    for j, role in enumerate(roles(spec, kind)):
        allow, speed = (general_allow, GENERAL_SPEED) if role == "G" else (AV_CLASS, AV_SPEED)
        lanes.append(f'<lane index="{j}" allow="{allow}" speed="{speed:g}"/>')
    return "".join(lanes)


def _edge_row(spec: CorridorSpec, edge: Edge, start: str, end: str, x: float) -> str:
    """A mainline edge from node ``start`` to node ``end`` (at ``x``), straight along +x."""
    y = edge_y(spec, edge.kind)
    return (
        f'<edge id="{edge.id}" from="{start}" to="{end}" numLanes="{len(roles(spec, edge.kind))}" '
        f'length="{edge.length:.2f}" priority="3" shape="{_shape([(x - edge.length, y), (x, y)])}">'
        + _lane_rows(spec, edge.kind)
        + "</edge>"
    )


def _connection_rows(spec: CorridorSpec, edge: Edge, nxt: Edge) -> list[str]:
    """The AV lane and the general lanes run on from ``edge`` into ``nxt``."""
    pairs = [(roles(spec, edge.kind).index("AV"), roles(spec, nxt.kind).index("AV"))]
    pairs += list(zip(general_indices(spec, edge.kind), general_indices(spec, nxt.kind), strict=True))
    return [f'<connection from="{edge.id}" to="{nxt.id}" fromLane="{a}" toLane="{b}"/>' for a, b in pairs]


def _ramp(
    spec: CorridorSpec, edge_id: str, node: str, x_end: float, target: Edge, role: str, speed: float | None
) -> Rows:
    """A ramp ``edge_id`` joining lane ``role`` of ``target`` at ``node`` (x = ``x_end``): its
    lane ends on the centre line of the lane it joins."""
    j = roles(spec, target.kind).index(role)
    y_end = lane_y(spec, target.kind, j) + LANE_WIDTH / 2
    pts = _ramp_shape(x_end, y_end, spec.ramp_length, _side_sign(spec), spec.curved_ramps)
    extra = "" if speed is None else f' speed="{speed:g}"'
    return (
        f'<node id="{edge_id}_start" x="{pts[0][0]:.2f}" y="{pts[0][1]:.2f}"/>',
        f'<edge id="{edge_id}" from="{edge_id}_start" to="{node}" numLanes="1" speed="{AV_SPEED:g}" '
        f'length="{spec.ramp_length:.2f}" priority="1" allow="{AV_CLASS}" shape="{_shape(pts)}"/>',
        f'<connection from="{edge_id}" to="{target.id}" fromLane="0" toLane="{j}"{extra}/>',
    )


def _exit(spec: CorridorSpec, weave: Edge, x0: float) -> Rows:
    """The off-ramp leaving the weave section's outermost general lane at node X (x = ``x0``)."""
    j = outer_general(spec, weave.kind)
    y0 = lane_y(spec, weave.kind, j) + LANE_WIDTH / 2
    dy = 0.1 * EXIT_LENGTH
    x1, y1 = x0 + math.sqrt(EXIT_LENGTH**2 - dy**2), y0 - _side_sign(spec) * dy
    return (
        f'<node id="exit_end" x="{x1:.2f}" y="{y1:.2f}"/>',
        f'<edge id="exit_ramp" from="X" to="exit_end" numLanes="1" speed="{GENERAL_SPEED:g}" '
        f'length="{EXIT_LENGTH:.2f}" priority="1" allow="{GENERAL_CLASSES} {AV_CLASS}" '
        f'shape="{_shape([(x0, y0), (x1, y1)])}"/>',
        f'<connection from="{weave.id}" to="exit_ramp" fromLane="{j}" toLane="0"/>',
    )


def _branch(spec: CorridorSpec, edge: Edge, node_x: dict[str, float]) -> Rows | None:
    """The road that joins or leaves the mainline at ``edge``: a site's ramp, the direct-access
    ramp, the off-ramp; None for a plain edge."""
    if edge.kind == "acc":
        node = f"M{edge.site}"
        return _ramp(spec, f"ramp{edge.site}", node, node_x[node], edge, "ACC", spec.junction_speed)
    if edge.kind == "entry":
        return _ramp(spec, "entry_ramp", "J", node_x["J"], edge, "AV", None)
    if edge.kind == "weave":
        return _exit(spec, edge, node_x["X"])
    return None


def plain_rows(spec: CorridorSpec) -> tuple[list[str], list[str], list[str]]:
    """The rows of the nodes, edges and connections files: the mainline, then its branches."""
    edges = mainline(spec)
    node_x = _node_xs(edges)
    names = list(node_x)
    nodes = [f'<node id="{name}" x="{x:.2f}" y="0.00"/>' for name, x in node_x.items()]
    edge_rows = [_edge_row(spec, e, names[i], names[i + 1], node_x[names[i + 1]]) for i, e in enumerate(edges)]
    cons = [row for e, nxt in zip(edges, edges[1:], strict=False) for row in _connection_rows(spec, e, nxt)]
    for branch in filter(None, (_branch(spec, e, node_x) for e in edges)):
        for rows, row in zip((nodes, edge_rows, cons), branch, strict=True):
            rows.append(row)
    return nodes, edge_rows, cons


def build(folder: str | Path, spec: CorridorSpec) -> Path:
    """Write the plain XML (``corridor.nod/edg/con.xml``) into ``folder`` and build
    ``corridor.net.xml`` with netconvert (internal junction lanes on); return its path.

    netconvert's header comment (date, paths) is replaced, so a spec always gives the same bytes.
    """
    folder = Path(folder)
    tables = zip(PLAIN_TAGS, plain_rows(spec), strict=True)
    elements = [plain_element(tag, [f"    {row}" for row in rows]) for tag, rows in tables]
    write_plain_files(folder, PLAIN_FILES, elements)
    header = "<!-- built by sumo_hov.corridors with netconvert -->"
    return run_netconvert(folder, PLAIN_FILES, NET_FILE, header, internal_links=True)
