"""The layout of a test corridor: its mainline edges, the role of each lane, where the lanes lie
across the road, and the IDs the plugin is given (lanes, sites)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sumo_hov.scenario.corridors.spec import LANE_WIDTH, RAMP_TYPE, CorridorSpec
from sumo_hov.sumo.queries import NetworkQueries
from sumo_hov.sumo.sites import SiteSpec


@dataclass(frozen=True)
class Edge:
    """A mainline edge: its ID, kind (``plain``, ``acc`` beside a site's acceleration lane,
    ``weave`` before an exit, ``entry`` after a direct-access ramp), site index and length [m]."""

    id: str
    kind: str  # plain | acc | weave | entry
    site: int | None
    length: float


def split_stretch(length: float, name: str, exit_: bool, entry: bool) -> list[Edge]:
    """A stretch between sites: [exit_weave] name [entry_main], sharing its length equally
    (in whole centimetres, as the plain XML writes them, with the rest on the last piece)."""
    parts = [("exit_weave", "weave")] * exit_ + [(name, "plain")] + [("entry_main", "entry")] * entry
    piece = round(length / len(parts), 2)
    lengths = [piece] * (len(parts) - 1) + [round(length - piece * (len(parts) - 1), 2)]
    return [Edge(i, kind, None, size) for (i, kind), size in zip(parts, lengths, strict=True)]


def mainline(spec: CorridorSpec) -> list[Edge]:
    """The mainline edges upstream to downstream (the package doc's sketch)."""
    k_last = spec.ramps - 1
    edges = split_stretch(spec.upstream, "up", False, spec.av_entry_before_site == 0)
    for k in range(spec.ramps):
        edges.append(Edge(f"acc{k}", "acc", k, spec.accel_length))
        if k < k_last:
            free = spec.ramp_spacing - spec.accel_length
            edges += split_stretch(free, f"mid{k}", spec.exit_after_site == k, spec.av_entry_before_site == k + 1)
    edges += split_stretch(spec.downstream, "down", spec.exit_after_site == k_last, False)
    return edges


def roles(spec: CorridorSpec, kind: str) -> list[str]:
    """Lane roles from lane 0 (rightmost): G general, AV, ACC acceleration lane."""
    lanes = ["G"] * spec.general_lanes + ["AV"] + (["ACC"] if kind == "acc" else [])
    return lanes if spec.side == "left" else lanes[::-1]


def lane_id(edge: Edge, spec: CorridorSpec, role: str) -> str:
    """The ID of the lane of ``edge`` that has ``role``."""
    return f"{edge.id}_{roles(spec, edge.kind).index(role)}"


def general_indices(spec: CorridorSpec, kind: str) -> list[int]:
    """Indices of the general lanes of an edge of ``kind``."""
    return [i for i, r in enumerate(roles(spec, kind)) if r == "G"]


def outer_general(spec: CorridorSpec, kind: str) -> int:
    """Index of the general lane farthest from the AV lane (where the exit leaves)."""
    general = general_indices(spec, kind)
    return general[0] if spec.side == "left" else general[-1]


def edge_y(spec: CorridorSpec, kind: str) -> float:
    """y of a mainline edge's shape, its left border (netconvert spreads the lanes to its right).

    On the left, an acceleration edge's shape is one lane width to the left, so that its
    other lanes continue those of the edges before and after it in a straight line."""
    return LANE_WIDTH if spec.side == "left" and kind == "acc" else 0.0


def lane_y(spec: CorridorSpec, kind: str, index: int) -> float:
    """Lateral centre of lane ``index`` of a mainline edge."""
    n = len(roles(spec, kind))
    return edge_y(spec, kind) - (LANE_WIDTH / 2 + LANE_WIDTH * (n - 1 - index))


def lane_ids(spec: CorridorSpec) -> dict:
    """The corridor's IDs.

    ``mainline``: edge IDs upstream to downstream; ``av_lanes``: the normal lanes of the AV lane
    upstream to downstream; ``general``: every general lane; per site (``r0``, ``r1``, ...):
    ``ramp`` (ramp lane and acceleration lane: a SiteSpec's ramp_lanes), ``accel``, ``node`` (the
    junction where the ramp joins); ``exit`` (if any): ``lane`` of the off-ramp, ``from`` the
    weave lane it leaves from, ``weave`` the weave section's general lanes (they admit AVs);
    ``entry`` (if any): ``lane`` of the direct-access ramp and ``to`` the AV lane it enters.
    """
    edges = mainline(spec)
    ids: dict = {
        "mainline": [e.id for e in edges],
        "av_lanes": [lane_id(e, spec, "AV") for e in edges],
        "general": [f"{e.id}_{i}" for e in edges for i in general_indices(spec, e.kind)],
    }
    for e in edges:
        if e.kind == "acc":
            acc = lane_id(e, spec, "ACC")
            ids[f"r{e.site}"] = {"ramp": [f"ramp{e.site}_0", acc], "accel": [acc], "node": f"M{e.site}"}
        elif e.kind == "weave":
            ids["exit"] = {
                "lane": "exit_ramp_0",
                "from": f"{e.id}_{outer_general(spec, e.kind)}",
                "weave": [f"{e.id}_{i}" for i in general_indices(spec, e.kind)],
                "node": "X",
            }
        elif e.kind == "entry":
            ids["entry"] = {"lane": "entry_ramp_0", "to": lane_id(e, spec, "AV"), "node": "J"}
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
    q = NetworkQueries.of(api)
    ids = lane_ids(spec)
    return {name: q.internal_lanes(ids[name]["ramp"][0], ids[name]["accel"][0]) or [] for name in spec.sites}
