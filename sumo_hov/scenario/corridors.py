"""Purpose-built SUMO corridors for testing and benchmarking the plugin (docs/PLUGIN.md).

A straight freeway along +x with a dedicated AV lane and K on-ramps (sites ``r0``, ``r1``, ...),
built with netconvert from plain XML, with junction internal lanes, like
``examples/corridor_net.py``::

    S ─up─ M0 ─acc0─ E0 ─mid0─ M1 ─acc1─ E1 ─ ... ─ M{K-1} ─acc{K-1}─ E{K-1} ─down─ T
           ↑ ramp0          ↑ ramp1                ↑ ramp{K-1}

Each site's ramp ``ramp{k}`` (one lane) joins the acceleration lane of its own mainline edge
``acc{k}``, which lies beside the AV lane and ends with that edge (a dead end: the merge is a
lane change). Lane 0 is the rightmost lane. ``side="left"``: general lanes ``0..G-1``, AV lane
``G``, acceleration lane ``G+1`` (ramps join on the left, as HOV lanes usually are);
``side="right"`` mirrors it: acceleration lane 0, AV lane 0 (1 on ``acc{k}``), general lanes above.

Options split an edge of the corridor (its length is shared equally between the pieces):

- ``exit_after_site=k``: the edge after ``acc{k}`` starts with ``exit_weave``, whose general lanes
  also admit AVs, ending at node ``X`` where ``exit_ramp`` leaves from the outermost general lane.
- ``av_entry_before_site=k``: the edge before ``acc{k}`` ends with ``entry_main``, starting at node
  ``J`` where ``entry_ramp`` (not a site) connects straight into the AV lane (a minor link: it
  yields to the AV lane).

Every edge carries an explicit ``length``, so netconvert's lane lengths are exactly the spec's
(``accel_length``, ``ramp_length``, ...); the junction internal lanes come on top of them.
On the left, the acceleration edges' shapes are shifted one lane to the left, so the other
lanes run straight through every junction (3.2 m internal lanes at M{k}, 8 m at E{k} where the
acceleration lane drops). Each ramp's lane ends on the centre line of the lane it joins.

Lane speeds: 45 m/s on the AV lane, the acceleration lanes and the ramps (above the model's
v_max), 33.33 m/s on the general lanes. netconvert gives the internal lane of a ramp junction
the two lanes' speed (45 m/s) unless the turn is tight (``--junctions.limit-turn-speed``, 5.5
m/s^2 lateral): a straight ramp (5.7 deg, internal lane 3.2 m) keeps 45 m/s; a curved ramp
(``curved_ramps``: a quarter-sine bend of lateral extent 0.35 ramp_length, reaching the
junction at about 31 deg, like those of examples/corridor_net.py) turns the last 31 deg inside
the junction (internal lane 3.8 m) and gets 9.0 m/s, whatever its length (8.99 m/s at 250 m).
``junction_speed`` overrides either (:func:`junction_lanes` finds the lane). The entry and
exit junctions J and X, where two lanes meet at 5.7 deg, get 40 m internal lanes at the lanes'
speeds (9.3 m and 13.8 m/s for the entry with ``curved_ramps``).

    from sumo_hov import corridors
    spec = corridors.CorridorSpec(ramps=4)
    corridors.build(folder, spec)
    corridors.write_routes(folder, spec, duration=600.0)
    libsumo.start(["sumo", *corridors.sumo_args(folder, 600.0)])
    ctrl = attach(libsumo, corridors.lane_ids(spec)["av_lanes"], corridors.site_specs(spec), av_types=("cav",))
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sumo_hov.model.kinematics import equilibrium_spacing
from sumo_hov.model.params import ModelParams
from sumo_hov.scenario.config import Demand
from sumo_hov.scenario.demand import av_vtype, insertion, platoon_schedule, poisson_arrivals
from sumo_hov.scenario.ids import AV_CLASS, GENERAL_CLASSES
from sumo_hov.sumo.netconvert import plain_element, run_netconvert, write_plain_files

__all__ = [
    "CorridorSpec",
    "build",
    "lane_ids",
    "site_specs",
    "junction_lanes",
    "write_routes",
    "sumo_args",
    "NET_FILE",
    "ROUTE_FILE",
]

NET_FILE = "corridor.net.xml"
ROUTE_FILE = "corridor.rou.xml"
PLAIN_FILES = ("corridor.nod.xml", "corridor.edg.xml", "corridor.con.xml")
PLAIN_TAGS = ("nodes", "edges", "connections")
AV_SPEED = 45.0
"""Speed limit of the AV lane, the acceleration lanes and the ramps [m/s] (above v_max)."""
GENERAL_SPEED = 33.33
"""Speed limit of the general lanes [m/s]."""
EXIT_LENGTH = 300.0
"""Length of the off-ramp edge [m]."""
LANE_WIDTH = 3.2
GENERAL_AV_DEPART_POS = 100.0
"""Where AVs departing on a general lane start on ``up`` [m]: downstream of the first metres of
the AV lane, where the mainline AVs are placed without insertion checks (a general AV
changing onto the AV lane there would overlap them)."""
AV_TYPE, RAMP_TYPE, HDV_TYPE = "cav", "cav_ramp", "hdv"


@dataclass(frozen=True)
class CorridorSpec:
    """A straight corridor with a dedicated AV lane and ``ramps`` on-ramps (see module doc)."""

    ramps: int = 1
    """K on-ramps, each merging into the AV lane via an acceleration lane beside it."""
    ramp_spacing: float = 2500.0
    """Distance between consecutive merge starts along the normal lanes [m] (> accel_length); the
    junctions' internal lanes add to the road distance (11 m per site, 40 m per entry or exit)."""
    upstream: float = 1500.0
    """AV lane before the first site's acceleration lane [m]."""
    downstream: float = 1000.0
    """Mainline after the last acceleration lane ends [m]."""
    accel_length: float = 500.0
    """Length of each acceleration lane (its own mainline edge ``acc{k}``) [m]."""
    ramp_length: float = 400.0
    """Length of each ramp edge [m]; the hold point (x_g = -150 m by default) must lie on it."""
    junction_speed: float | None = None
    """Speed limit of the internal lane where a ramp joins its acceleration lane [m/s]
    (netconvert ``<connection speed=...>``); None: netconvert's own."""
    curved_ramps: bool = False
    """Ramps bend into the mainline (a quarter-sine curve reaching the junction at about 31 deg;
    netconvert then limits its internal lane to 9.0 m/s) instead of a straight line at 5.7 deg."""
    general_lanes: int = 1
    """General lanes beside the AV lane (0 only without general traffic and exit)."""
    side: str = "left"
    """``left``: AV lane leftmost, ramps join on the left; ``right``: mirrored."""
    avs_on_general: bool = False
    """The general lanes also admit the AV class (AVs may drive there and change onto the AV lane)."""
    exit_after_site: int | None = None
    """An off-ramp leaving the general lanes after this site's acceleration edge."""
    av_entry_before_site: int | None = None
    """A direct-access ramp (not a site) connecting straight into the AV lane upstream of this site."""

    def __post_init__(self) -> None:
        def bad(msg: str) -> None:
            raise ValueError(f"CorridorSpec: {msg}")

        if self.ramps < 1:
            bad(f"ramps must be >= 1, got {self.ramps}")
        for name in ("upstream", "downstream", "accel_length", "ramp_length"):
            if not getattr(self, name) > 0:
                bad(f"{name} must be > 0, got {getattr(self, name)}")
        if self.ramps > 1 and not self.ramp_spacing > self.accel_length:
            bad(f"ramp_spacing {self.ramp_spacing} must exceed accel_length {self.accel_length}")
        if self.junction_speed is not None and not self.junction_speed > 0:
            bad(f"junction_speed must be > 0 or None, got {self.junction_speed}")
        if self.side not in ("left", "right"):
            bad(f"side must be 'left' or 'right', got {self.side!r}")
        if self.general_lanes < 0:
            bad(f"general_lanes must be >= 0, got {self.general_lanes}")
        for name in ("exit_after_site", "av_entry_before_site"):
            k = getattr(self, name)
            if k is not None and not 0 <= k < self.ramps:
                bad(f"{name} must be a site index in [0, {self.ramps - 1}], got {k}")
        if self.exit_after_site is not None and self.general_lanes < 1:
            bad("an exit leaves from the general lanes: general_lanes must be >= 1")

    @property
    def sites(self) -> list[str]:
        """Site names, upstream to downstream."""
        return [f"r{k}" for k in range(self.ramps)]


@dataclass(frozen=True)
class _Edge:
    id: str
    kind: str  # plain | acc | weave | entry
    site: int | None
    length: float


def _split(length: float, name: str, exit_: bool, entry: bool) -> list[_Edge]:
    """A stretch between sites: [exit_weave] name [entry_main], sharing its length equally
    (in whole centimetres, as the plain XML writes them, with the rest on the last piece)."""
    parts = [("exit_weave", "weave")] * exit_ + [(name, "plain")] + [("entry_main", "entry")] * entry
    piece = round(length / len(parts), 2)
    lengths = [piece] * (len(parts) - 1) + [round(length - piece * (len(parts) - 1), 2)]
    return [_Edge(i, kind, None, size) for (i, kind), size in zip(parts, lengths, strict=True)]


def _mainline(spec: CorridorSpec) -> list[_Edge]:
    k_last = spec.ramps - 1
    edges = _split(spec.upstream, "up", False, spec.av_entry_before_site == 0)
    for k in range(spec.ramps):
        edges.append(_Edge(f"acc{k}", "acc", k, spec.accel_length))
        if k < k_last:
            free = spec.ramp_spacing - spec.accel_length
            edges += _split(free, f"mid{k}", spec.exit_after_site == k, spec.av_entry_before_site == k + 1)
    edges += _split(spec.downstream, "down", spec.exit_after_site == k_last, False)
    return edges


def _roles(spec: CorridorSpec, kind: str) -> list[str]:
    """Lane roles from lane 0 (rightmost): G general, AV, ACC acceleration lane."""
    lanes = ["G"] * spec.general_lanes + ["AV"] + (["ACC"] if kind == "acc" else [])
    return lanes if spec.side == "left" else lanes[::-1]


def _lane(edge: _Edge, spec: CorridorSpec, role: str) -> str:
    return f"{edge.id}_{_roles(spec, edge.kind).index(role)}"


def _general(spec: CorridorSpec, kind: str) -> list[int]:
    return [i for i, r in enumerate(_roles(spec, kind)) if r == "G"]


def _outer_general(spec: CorridorSpec, kind: str) -> int:
    """Index of the general lane farthest from the AV lane (where the exit leaves)."""
    general = _general(spec, kind)
    return general[0] if spec.side == "left" else general[-1]


def lane_ids(spec: CorridorSpec) -> dict:
    """The corridor's IDs.

    ``mainline``: edge IDs upstream to downstream; ``av_lanes``: the normal lanes of the AV lane
    upstream to downstream; ``general``: every general lane; per site (``r0``, ``r1``, ...):
    ``ramp`` (ramp lane and acceleration lane: a SiteSpec's ramp_lanes), ``accel``, ``node`` (the
    junction where the ramp joins); ``exit`` (if any): ``lane`` of the off-ramp, ``from`` the
    weave lane it leaves from, ``weave`` the weave section's general lanes (they admit AVs);
    ``entry`` (if any): ``lane`` of the direct-access ramp and ``to`` the AV lane it enters.
    """
    edges = _mainline(spec)
    ids: dict = {
        "mainline": [e.id for e in edges],
        "av_lanes": [_lane(e, spec, "AV") for e in edges],
        "general": [f"{e.id}_{i}" for e in edges for i in _general(spec, e.kind)],
    }
    for e in edges:
        if e.kind == "acc":
            acc = _lane(e, spec, "ACC")
            ids[f"r{e.site}"] = {"ramp": [f"ramp{e.site}_0", acc], "accel": [acc], "node": f"M{e.site}"}
        elif e.kind == "weave":
            ids["exit"] = {
                "lane": "exit_ramp_0",
                "from": f"{e.id}_{_outer_general(spec, e.kind)}",
                "weave": [f"{e.id}_{i}" for i in _general(spec, e.kind)],
                "node": "X",
            }
        elif e.kind == "entry":
            ids["entry"] = {"lane": "entry_ramp_0", "to": _lane(e, spec, "AV"), "node": "J"}
    return ids


def site_specs(
    spec: CorridorSpec,
    merge_length: float | None = None,
    hold_x: float = -150.0,
    ramp_types: Sequence[str] = (RAMP_TYPE,),
) -> list:
    """One ``sumo_hov.plugin.SiteSpec`` per on-ramp, in the corridor's IDs.

    x = 0 is the start of the acceleration lane, on the AV lane beside it (``acc{k}``'s AV
    lane, position 0). ``merge_length`` defaults to the whole acceleration lane: the built
    lane is exactly ``accel_length`` long (the edges carry explicit lengths), and the
    controller removes an unmerged vehicle before it would pass L, as in the generated
    scenario whose merge region is its whole merge edge. ``hold_x`` is measured along the
    ramp from the start of the acceleration lane, through the junction's internal lane.
    """
    from sumo_hov.sumo.sites import SiteSpec

    length = spec.accel_length if merge_length is None else merge_length
    if not 0 < length <= spec.accel_length:
        raise ValueError(f"merge_length must lie in (0, {spec.accel_length}], got {length}")
    if not -spec.ramp_length < hold_x < 0:
        raise ValueError(f"hold_x must lie in (-{spec.ramp_length}, 0) (on the ramp), got {hold_x}")
    ids = lane_ids(spec)
    av = dict(zip(ids["mainline"], ids["av_lanes"], strict=True))
    return [
        SiteSpec(
            name,
            ramp_lanes=list(ids[name]["ramp"]),
            accel_lanes=list(ids[name]["accel"]),
            merge_start=(av[f"acc{k}"], 0.0),
            merge_length=length,
            hold_x=hold_x,
            ramp_types=tuple(ramp_types),
        )
        for k, name in enumerate(spec.sites)
    ]


def junction_lanes(api, spec: CorridorSpec) -> dict[str, list[str]]:
    """Per site, the internal lane(s) from its ramp into its acceleration lane (running ``api``)."""
    from sumo_hov.sumo.queries import NetworkQueries

    q = NetworkQueries.of(api)
    ids = lane_ids(spec)
    return {name: q.internal_lanes(ids[name]["ramp"][0], ids[name]["accel"][0]) or [] for name in spec.sites}


# --- geometry ------------------------------------------------------------------------------


def _edge_y(spec: CorridorSpec, kind: str) -> float:
    """y of a mainline edge's shape, its left border (netconvert spreads the lanes to its right).

    On the left, an acceleration edge's shape is one lane width to the left, so that its
    other lanes continue those of the edges before and after it in a straight line."""
    return LANE_WIDTH if spec.side == "left" and kind == "acc" else 0.0


def _lane_y(spec: CorridorSpec, kind: str, index: int) -> float:
    """Lateral centre of lane ``index`` of a mainline edge."""
    n = len(_roles(spec, kind))
    return _edge_y(spec, kind) - (LANE_WIDTH / 2 + LANE_WIDTH * (n - 1 - index))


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


def _plain_xml(spec: CorridorSpec) -> tuple[list[str], list[str], list[str]]:
    edges = _mainline(spec)
    sign = 1.0 if spec.side == "left" else -1.0
    general_allow = GENERAL_CLASSES + (f" {AV_CLASS}" if spec.avs_on_general else "")
    nodes, edge_rows, cons = ['<node id="S" x="0.00" y="0.00"/>'], [], []
    x, start = 0.0, "S"
    node_x = {"S": 0.0}
    for i, e in enumerate(edges):
        nxt = edges[i + 1] if i + 1 < len(edges) else None
        if nxt is None:
            end = "T"
        elif e.kind == "acc":
            end = f"E{e.site}"
        elif e.kind == "weave":
            end = "X"
        elif nxt.kind == "acc":
            end = f"M{nxt.site}"
        else:
            end = "J"
        x += e.length
        node_x[end] = x
        nodes.append(f'<node id="{end}" x="{x:.2f}" y="0.00"/>')
        lanes = []
        for j, role in enumerate(_roles(spec, e.kind)):
            allow = general_allow + (f" {AV_CLASS}" if e.kind == "weave" and not spec.avs_on_general else "")
            allow, speed = (allow, GENERAL_SPEED) if role == "G" else (AV_CLASS, AV_SPEED)
            lanes.append(f'<lane index="{j}" allow="{allow}" speed="{speed:g}"/>')
        y = _edge_y(spec, e.kind)
        edge_rows.append(
            f'<edge id="{e.id}" from="{start}" to="{end}" numLanes="{len(lanes)}" length="{e.length:.2f}" '
            f'priority="3" shape="{_shape([(x - e.length, y), (x, y)])}">' + "".join(lanes) + "</edge>"
        )
        if nxt is not None:
            pairs = [(_roles(spec, e.kind).index("AV"), _roles(spec, nxt.kind).index("AV"))]
            pairs += list(zip(_general(spec, e.kind), _general(spec, nxt.kind), strict=True))
            cons += [f'<connection from="{e.id}" to="{nxt.id}" fromLane="{a}" toLane="{b}"/>' for a, b in pairs]
        start = end

    def ramp(edge_id: str, node: str, target: _Edge, role: str, speed: float | None) -> str:
        j = _roles(spec, target.kind).index(role)
        y_end = _lane_y(spec, target.kind, j) + LANE_WIDTH / 2  # its lane ends on the centre of lane j
        pts = _ramp_shape(node_x[node], y_end, spec.ramp_length, sign, spec.curved_ramps)
        nodes.append(f'<node id="{edge_id}_start" x="{pts[0][0]:.2f}" y="{pts[0][1]:.2f}"/>')
        edge_rows.append(
            f'<edge id="{edge_id}" from="{edge_id}_start" to="{node}" numLanes="1" speed="{AV_SPEED:g}" '
            f'length="{spec.ramp_length:.2f}" priority="1" allow="{AV_CLASS}" shape="{_shape(pts)}"/>'
        )
        extra = "" if speed is None else f' speed="{speed:g}"'
        return f'<connection from="{edge_id}" to="{target.id}" fromLane="0" toLane="{j}"{extra}/>'

    for e in edges:
        if e.kind == "acc":
            cons.append(ramp(f"ramp{e.site}", f"M{e.site}", e, "ACC", spec.junction_speed))
        elif e.kind == "entry":
            cons.append(ramp("entry_ramp", "J", e, "AV", None))
        elif e.kind == "weave":
            j = _outer_general(spec, e.kind)
            x0, y0 = node_x["X"], _lane_y(spec, e.kind, j) + LANE_WIDTH / 2
            dy = 0.1 * EXIT_LENGTH
            x1, y1 = x0 + math.sqrt(EXIT_LENGTH**2 - dy**2), y0 - sign * dy
            nodes.append(f'<node id="exit_end" x="{x1:.2f}" y="{y1:.2f}"/>')
            edge_rows.append(
                f'<edge id="exit_ramp" from="X" to="exit_end" numLanes="1" speed="{GENERAL_SPEED:g}" '
                f'length="{EXIT_LENGTH:.2f}" priority="1" allow="{GENERAL_CLASSES} {AV_CLASS}" '
                f'shape="{_shape([(x0, y0), (x1, y1)])}"/>'
            )
            cons.append(f'<connection from="{e.id}" to="exit_ramp" fromLane="{j}" toLane="0"/>')
    return nodes, edge_rows, cons


def build(folder: str | Path, spec: CorridorSpec) -> Path:
    """Write the plain XML (``corridor.nod/edg/con.xml``) into ``folder`` and build
    ``corridor.net.xml`` with netconvert (internal junction lanes on); return its path.

    netconvert's header comment (date, paths) is replaced, so a spec always gives the same bytes.
    """
    folder = Path(folder)
    tables = zip(PLAIN_TAGS, _plain_xml(spec), strict=True)
    elements = [plain_element(tag, [f"    {row}" for row in rows]) for tag, rows in tables]
    write_plain_files(folder, PLAIN_FILES, elements)
    header = "<!-- built by sumo_hov.corridors with netconvert -->"
    return run_netconvert(folder, PLAIN_FILES, NET_FILE, header, internal_links=True)


# --- demand --------------------------------------------------------------------------------

_STREAM = {"mainline": 0, "av": 1, "exit": 2, "general": 3, "general_av": 4, "entry": 5, "ramp": 100}
"""Spawn keys of the random streams; ``mainline`` is that of ``sumo_hov.scenario.demand.streams``."""


def _rng(seed: int, stream: str, k: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_STREAM[stream] + k,)))


def _poisson(duration: float, veh_h: float, rng: np.random.Generator, min_gap_s: float = 0.0) -> np.ndarray:
    """Arrival times in [0, duration) at ``veh_h`` [veh/h], each gap at least ``min_gap_s``."""
    if veh_h <= 0:
        return np.empty(0)
    mean = 3600.0 / veh_h
    if min_gap_s >= mean:
        raise ValueError(f"{veh_h} veh/h needs gaps below the minimum headway {min_gap_s:.3f} s")
    return poisson_arrivals(duration, mean, rng, min_gap_s)


def write_routes(
    folder: str | Path,
    spec: CorridorSpec,
    duration: float,
    seed: int = 1,
    av_demand: str | float = "platoons",
    ramp_veh_h: float | Sequence[float] = 150.0,
    general_veh_h: float = 1500.0,
    exit_av_share: float = 0.0,
    entry_av_veh_h: float = 0.0,
    general_av_veh_h: float = 0.0,
    step_length: float = 0.1,
    params: ModelParams | None = None,
    platoons: Demand | None = None,
) -> Path:
    """Write ``corridor.rou.xml``: every vehicle explicit, departures sorted, all drawn from
    numpy generators seeded by ``seed`` (the same arguments give the same file).

    - Mainline AVs (vType ``cav``) on the AV lane of ``up`` at v_max, placed exactly
      (``sumo_hov.scenario.demand.insertion``, ``insertionChecks="none"``): ``av_demand="platoons"``
      gives the paper's platoons (Eqs. 17-18, ``platoons``: a ``Demand``, default its
      defaults); a number gives single AVs at that rate [veh/h] (Poisson, each gap at
      least the platoon headway (h v_max + D) / v_max; 0: an empty AV lane).
      ``exit_av_share`` of them are routed to the exit.
    - Ramp vehicles (``cav_ramp``) on each ramp: Poisson at ``ramp_veh_h`` [veh/h] (one number
      or one per ramp), ``departSpeed="15"`` so they can stop at x_g.
    - General traffic (``hdv``, passenger): Poisson at ``general_veh_h`` [veh/h], best general lane.
    - ``entry_av_veh_h``: AVs (``cav``) entering by the direct-access ramp (needs av_entry_before_site).
    - ``general_av_veh_h``: AVs (``cav``) departing on a general lane, 100 m into ``up``
      (needs avs_on_general); they end on the AV lane (``arrivalLane``), so SUMO changes them
      onto it. Mainline and entry AVs end on the AV lane too.

    ``step_length`` must be the run's (the exact placement of the mainline AVs depends on it).
    """

    p = params or ModelParams()
    folder = Path(folder)
    edges = _mainline(spec)
    k_count = spec.ramps
    ramp_rates = [float(ramp_veh_h)] * k_count if isinstance(ramp_veh_h, int | float) else list(ramp_veh_h)
    if len(ramp_rates) != k_count:
        raise ValueError(f"ramp_veh_h: {k_count} rates needed, got {len(ramp_rates)}")
    if exit_av_share > 0 and spec.exit_after_site is None:
        raise ValueError("exit_av_share > 0 needs exit_after_site")
    if not 0 <= exit_av_share <= 1:
        raise ValueError(f"exit_av_share must lie in [0, 1], got {exit_av_share}")
    if entry_av_veh_h > 0 and spec.av_entry_before_site is None:
        raise ValueError("entry_av_veh_h > 0 needs av_entry_before_site")
    if general_av_veh_h > 0 and not spec.avs_on_general:
        raise ValueError("general_av_veh_h > 0 needs avs_on_general")
    if (general_veh_h > 0 or general_av_veh_h > 0) and spec.general_lanes < 1:
        raise ValueError("general traffic needs general_lanes >= 1")

    main = " ".join(e.id for e in edges)
    up, last = edges[0], edges[-1]
    av_up, av_last = _roles(spec, up.kind).index("AV"), _roles(spec, last.kind).index("AV")
    routes = {"main": main}
    if spec.exit_after_site is not None:
        cut = [e.id for e in edges].index("exit_weave") + 1
        routes["main_exit"] = " ".join([e.id for e in edges[:cut]] + ["exit_ramp"])
    for k in range(k_count):
        first = [e.id for e in edges].index(f"acc{k}")
        routes[f"r{k}"] = " ".join([f"ramp{k}"] + [e.id for e in edges[first:]])
    if spec.av_entry_before_site is not None:
        first = [e.id for e in edges].index("entry_main")
        routes["entry"] = " ".join(["entry_ramp"] + [e.id for e in edges[first:]])

    head = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<routes>",
        av_vtype(AV_TYPE, p, driver_attrs=False, color="0,160,255"),
        av_vtype(RAMP_TYPE, p, driver_attrs=False, color="255,140,0"),
        f'    <vType id="{HDV_TYPE}" vClass="passenger" color="180,180,180"/>',
        *(f'    <route id="{name}" edges="{e}"/>' for name, e in routes.items()),
    ]
    vehicles: list[tuple[float, int, str]] = []  # (depart, group, xml)
    end_on_av = f' arrivalLane="{av_last}"'

    # mainline AVs
    if av_demand == "platoons":
        times = platoon_schedule(duration, platoons or Demand(), p, _rng(seed, "mainline")).times
    elif isinstance(av_demand, int | float) and not isinstance(av_demand, bool):
        times = _poisson(duration, float(av_demand), _rng(seed, "av"), equilibrium_spacing(p) / p.v_max)
    else:
        raise ValueError(f"av_demand must be 'platoons' or a rate in veh/h, got {av_demand!r}")
    depart, pos = insertion(np.asarray(times, dtype=float), step_length, p.vehicle_length, p.v_max)
    exits = _rng(seed, "exit").random(len(depart)) < exit_av_share
    for i, (t, x, out) in enumerate(zip(depart, pos, exits, strict=True)):
        route, arrival = ("main_exit", "") if out else ("main", end_on_av)
        vehicles.append((float(t), 0, f'<vehicle id="cav{i}" type="{AV_TYPE}" route="{route}" depart="{t:.3f}" '
                         f'departLane="{av_up}" departPos="{x:.6f}" departSpeed="{p.v_max:g}" '
                         f'insertionChecks="none"{arrival}/>'))  # fmt: skip
    # ramps
    for k, rate in enumerate(ramp_rates):
        for i, t in enumerate(_poisson(duration, rate, _rng(seed, "ramp", k))):
            vehicles.append((float(t), 1, f'<vehicle id="r{k}.{i}" type="{RAMP_TYPE}" route="r{k}" '
                             f'depart="{t:.3f}" departLane="0" departSpeed="15"/>'))  # fmt: skip
    # general traffic
    for i, t in enumerate(_poisson(duration, general_veh_h, _rng(seed, "general"))):
        vehicles.append((float(t), 2, f'<vehicle id="hdv{i}" type="{HDV_TYPE}" route="main" depart="{t:.3f}" '
                         f'departLane="best" departSpeed="max"/>'))  # fmt: skip
    rng = _rng(seed, "general_av")
    general_up = _general(spec, up.kind)
    gav_pos = min(GENERAL_AV_DEPART_POS, up.length / 2)
    for i, t in enumerate(_poisson(duration, general_av_veh_h, rng)):
        lane = general_up[int(rng.integers(len(general_up)))]
        vehicles.append((float(t), 3, f'<vehicle id="gav{i}" type="{AV_TYPE}" route="main" depart="{t:.3f}" '
                         f'departLane="{lane}" departPos="{gav_pos:g}" departSpeed="max"{end_on_av}/>'))  # fmt: skip
    for i, t in enumerate(_poisson(duration, entry_av_veh_h, _rng(seed, "entry"))):
        vehicles.append((float(t), 4, f'<vehicle id="in{i}" type="{AV_TYPE}" route="entry" depart="{t:.3f}" '
                         f'departLane="0" departSpeed="15"{end_on_av}/>'))  # fmt: skip
    vehicles.sort(key=lambda v: (round(v[0], 3), v[1]))
    path = folder / ROUTE_FILE
    body = head + [f"    {xml}" for _, _, xml in vehicles] + ["</routes>"]
    path.write_text("\n".join(body) + "\n", encoding="utf-8")
    return path


def sumo_args(folder: str | Path, duration: float, step_length: float = 0.1, seed: int = 1) -> list[str]:
    """SUMO options (without the binary) for a corridor built into ``folder``: ballistic steps of
    ``step_length``, physical-overlap collisions (warned and written to ``collisions.xml``), no
    teleporting, quiet; SUMO's own seed (hdv driving) derived from ``seed``."""
    from sumo_hov.scenario.demand import sumo_seed

    folder = Path(folder)
    files = ["-n", str(folder / NET_FILE), "-r", str(folder / ROUTE_FILE)]
    steps = ["--step-length", f"{step_length:g}", "--step-method.ballistic", "true", "--end", f"{duration:g}"]
    quiet = ["--no-step-log", "true", "--no-warnings", "true", "--time-to-teleport", "-1"]
    collisions = ["--collision.action", "warn", "--collision.mingap-factor", "0"]
    collisions += ["--collision-output", str(folder / "collisions.xml")]
    return files + steps + quiet + collisions + ["--seed", str(sumo_seed(seed))]
