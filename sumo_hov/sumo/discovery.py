"""Merge sites found from the network: the :class:`~sumo_hov.sumo.sites.SiteSpec` of every on-ramp.

Describing an on-ramp by hand means looking up its lane IDs, putting x = 0 on the right lane
of the AV lane, listing the acceleration lanes twice and checking L against the lengths
netconvert gave the lanes. :func:`find_sites` reads all of that from a ``.net.xml``:

    from sumo_hov.plugin import describe, find_sites

    specs = find_sites("corridor.net.xml", av_lanes, ramp_types=("cav_ramp",))
    print(describe(specs, "corridor.net.xml", av_lanes))
    ctrl = attach(libsumo, av_lanes, specs, av_types=("cav",))

It works on the network file alone (sumolib, no simulation): the site resolution of
:mod:`sumo_hov.sumo.sites` runs on the file through :class:`~sumo_hov.sumo.netfile.SumolibQueries`,
so a spec found here resolves to the same geometry as ``attach`` computes on the running
simulation, and every error ``attach`` would raise is raised here already.
``sumo-hov sites NET --av-lanes ...`` prints the same from the command line.

An acceleration lane is a lane on an edge of the AV lane, next to it (lane index ±1), that
admits a vehicle class the AV lane admits, and that starts there: it is reached from a normal
lane of an edge that is neither an edge of the AV lane nor an edge feeding the AV lane's first
lane (the ramp). Acceleration lanes that continue it on the following edges of the AV lane
(reached from it, next to the AV lane there) belong to the same site.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from sumo_hov.control.entry import speed_warning
from sumo_hov.control.geometry import MergeSite, SiteError
from sumo_hov.model.params import ModelParams
from sumo_hov.sumo.netfile import SumolibQueries, load_net
from sumo_hov.sumo.queries import NetworkQueries
from sumo_hov.sumo.sites import SiteSpec, av_path_offsets, resolve_site, resolve_sites

__all__ = ["SumolibQueries", "describe", "find_sites", "load_net", "region_length", "spec_to_dict"]

_EPS = 1e-6
"""[m] Tolerance of the region checks (as in :func:`sumo_hov.sumo.sites._check_region_covered`)."""


@dataclass
class _Found:
    """An acceleration lane (or a chain of them) joined by a ramp lane."""

    ramp: object
    """sumolib lane of the ramp that leads onto the first acceleration lane."""
    accel: list = field(default_factory=list)
    """sumolib lanes of the acceleration lane(s), upstream to downstream."""
    beside: list = field(default_factory=list)
    """sumolib lanes of the AV lane beside each acceleration lane."""


def _normal_incoming(lane) -> list:
    """The normal lanes with a connection to ``lane`` (each once, in the network's order)."""
    return list({src.getID(): src for src in lane.getIncoming() if src.isNormal()}.values())


def _av_path(queries: SumolibQueries, av_lanes: Sequence[str]) -> list:
    if not av_lanes:
        raise SiteError("av_lanes is empty")
    lanes = []
    for lane_id in av_lanes:
        lane = queries.lane(lane_id)
        if lane is None or not lane.isNormal():
            raise SiteError(f"unknown AV lane {lane_id!r} (give the normal lanes of the AV lane, no ':' lanes)")
        lanes.append(lane)
    edges = [lane.getEdge().getID() for lane in lanes]
    if len(set(edges)) != len(edges):
        raise SiteError(f"av_lanes: two lanes on one edge ({', '.join(av_lanes)})")
    for a, b in zip(av_lanes, av_lanes[1:], strict=False):
        if queries.internal_lanes(a, b) is None:
            raise SiteError(f"av_lanes: lane {a!r} has no connection to {b!r}")
    return lanes


def _scan(av: list) -> list[_Found]:
    """The acceleration lanes beside the AV lane (as the module doc defines them), grouped into
    sites, upstream to downstream."""
    av_edges = {lane.getEdge().getID() for lane in av}
    mainline = av_edges | {src.getEdge().getID() for src in _normal_incoming(av[0])}  # feeds the AV lane
    found: list[_Found] = []
    owner: dict[str, _Found] = {}
    for k, av_lane in enumerate(av):
        edge, index = av_lane.getEdge(), av_lane.getIndex()
        for side in (index - 1, index + 1):
            if not 0 <= side < edge.getLaneNumber():
                continue
            cand = edge.getLane(side)
            if not set(cand.getPermissions()) & set(av_lane.getPermissions()):
                continue  # no vehicle on it could move onto the AV lane
            incoming = _normal_incoming(cand)
            ramps = [src for src in incoming if src.getEdge().getID() not in mainline]
            before = av[k - 1].getEdge() if k > 0 else None
            cont = [owner[src.getID()] for src in incoming if src.getID() in owner and src.getEdge() is before]
            if ramps and cont:
                raise SiteError(
                    f"lane {cand.getID()!r} continues the acceleration lane {cont[0].accel[-1].getID()!r} and is "
                    f"joined by the ramp lane(s) {', '.join(src.getID() for src in ramps)}: two ramps on one "
                    "acceleration lane are not supported; describe these sites by hand"
                )
            if len(ramps) > 1:
                raise SiteError(
                    f"acceleration lane {cand.getID()!r} is joined by several ramp lanes "
                    f"({', '.join(src.getID() for src in ramps)}): a site has one ramp path; describe it by hand"
                )
            if ramps:
                site = _Found(ramps[0])
                found.append(site)
            elif cont:
                site = cont[0]
            else:
                continue
            site.accel.append(cand)
            site.beside.append(av_lane)
            owner[cand.getID()] = site
    return found


def _walk_ramp(queries: SumolibQueries, site: _Found, av_edges: set, hold_x: float) -> list[str]:
    """The ramp's normal lanes from the lane of x_g to the first acceleration lane.

    Measured as :func:`sumo_hov.sumo.sites._ramp_offsets` does: x = 0 at the start of the first
    acceleration lane, backwards along the ramp path through the junction internal lanes.
    """
    first = site.accel[0]
    ramp_edge = site.ramp.getEdge().getID()
    path, x = [first], 0.0
    cur, pred = first, site.ramp
    while True:
        chain = queries.internal_lanes(pred.getID(), cur.getID()) or []
        for internal in reversed(chain):
            x -= queries.lane_length(internal)
            if x < hold_x:
                raise SiteError(
                    f"site {ramp_edge!r}: x_g = {hold_x:g} m falls on the junction lane {internal!r} "
                    f"(x in [{x:.2f}, {x + queries.lane_length(internal):.2f}] m); the hold point must be on a "
                    "normal lane: choose another hold_x"
                )
        x -= float(pred.getLength())
        path.insert(0, pred)
        if x <= hold_x:
            return [lane.getID() for lane in path]
        upstream = _normal_incoming(pred)
        if not upstream:
            raise SiteError(
                f"site {ramp_edge!r}: the ramp is too short for x_g = {hold_x:g} m: its path "
                f"{' -> '.join(lane.getID() for lane in path)} holds only {-x:.2f} m of road before the "
                f"acceleration lane {first.getID()!r} (junction lanes included)"
            )
        if len(upstream) > 1:
            raise SiteError(
                f"site {ramp_edge!r}: x_g = {hold_x:g} m lies upstream of where the ramp branches: lane "
                f"{pred.getID()!r} (x from {x:.2f} m) is reached from several lanes "
                f"({', '.join(lane.getID() for lane in upstream)}); choose hold_x >= {x:.2f} m or describe the "
                "site by hand"
            )
        nxt = upstream[0]
        if nxt.getEdge().getID() in av_edges or nxt in path:
            raise SiteError(
                f"site {ramp_edge!r}: the ramp path reaches {nxt.getID()!r} (the AV lane's edges or itself) "
                f"before holding x_g = {hold_x:g} m"
            )
        cur, pred = pred, nxt


def region_length(site: MergeSite, net) -> float:
    """The longest L the acceleration lane(s) of a resolved site can hold: the union of the
    spans of its acceleration lanes (x from the AV lane beside each) and of the junction lanes
    between them (each right after the lane before it), from x = 0 up to the first gap, as
    :func:`sumo_hov.sumo.sites._check_region_covered` checks it.

    If the junction lane between two acceleration lanes is shorter than the AV lane's junction
    lane beside it, the next acceleration lane starts after a gap, and L ends there."""
    queries = net if isinstance(net, NetworkQueries) else SumolibQueries(net)
    first = min(site.ramp_lanes[lane] for lane in site.accel_lanes)
    spans = sorted(
        (x, x + queries.lane_length(lane))
        for lane, x in site.ramp_lanes.items()
        if lane in site.accel_lanes or (lane.startswith(":") and x >= first)
    )
    if spans[0][0] > _EPS:
        return 0.0
    covered = 0.0
    for lo, hi in spans:
        if lo > covered + _EPS:
            break
        covered = max(covered, hi)
    return covered


def find_sites(
    net,
    av_lanes: Sequence[str],
    hold_x: float = -150.0,
    ramp_types: Sequence[str] = ("ramp_av",),
    merge_length: float | Mapping[str, float] | None = None,
) -> list[SiteSpec]:
    """A :class:`SiteSpec` for every on-ramp that joins the AV lane through an acceleration lane
    (the module doc says which lanes are).

    For each site: ``ramp_lanes`` are the ramp's normal lanes from the lane of x_g to the first
    acceleration lane, then the acceleration lanes (the junction internal lanes between them
    are found by :func:`sumo_hov.sumo.sites.resolve_sites`); x = 0 is the start of the first
    acceleration lane (``merge_start`` = the AV lane beside it at 0.0); x_g = ``hold_x`` is
    measured backwards along the ramp path from there, junction lanes included. L is the
    usable length of the acceleration lane(s) in the network (after netconvert, as
    ``resolve_sites`` checks that [0, L] is covered: :func:`region_length`). A given
    ``merge_length`` (one value, or one per site name) is used instead and must fit in that
    length. Sites are named by the ramp's edge ID (the edge leading onto the acceleration lane)
    and sorted by position along the AV lane.

    Args:
        net: a ``sumolib.net.Net`` read with ``withInternal=True``, or a ``.net.xml`` path.
        av_lanes: the normal lanes of the AV lane, upstream to downstream (as for ``attach``).
        hold_x: x_g [m] (< 0), the same for every site.
        ramp_types: vTypes of the ramp vehicles, for every site.
        merge_length: L [m] instead of the acceleration lanes' length.

    Raises:
        FileNotFoundError: ``net`` is a path to no file.
        SiteError: an unknown AV lane; a ramp too short to hold x_g; x_g on a junction lane or
            upstream of where a ramp branches (the message names the branches); an
            acceleration lane joined by several ramp lanes; a ``merge_length`` that does not
            fit; anything ``resolve_sites`` refuses.
    """
    queries = SumolibQueries(net)
    if not hold_x < 0.0 or not math.isfinite(hold_x):
        raise SiteError(f"hold_x must be < 0 (road before the merge region), got {hold_x}")
    if not ramp_types:
        raise SiteError("ramp_types is empty")
    av = _av_path(queries, av_lanes)
    offsets = av_path_offsets(queries, [lane.getID() for lane in av])
    search = _Search(queries, offsets, {lane.getEdge().getID() for lane in av}, hold_x, tuple(ramp_types))
    found = _scan(av)
    names = _site_names(found, merge_length)
    wanted = merge_length.get if isinstance(merge_length, Mapping) else lambda _: merge_length
    specs = [search.site_spec(name, site, wanted(name)) for name, site in zip(names, found, strict=True)]
    return [spec for _, _, spec in sorted(specs, key=lambda item: item[:2])]


def _site_names(found: list[_Found], merge_length: float | Mapping[str, float] | None) -> list[str]:
    """Each site's name: its ramp's edge ID, with its first acceleration lane where one ramp
    edge leads onto two sites; every name ``merge_length`` gives must be one of them."""
    names = [site.ramp.getEdge().getID() for site in found]
    names = [
        name if names.count(name) == 1 else f"{name}@{site.accel[0].getID()}"  # one ramp edge, two sites
        for name, site in zip(names, found, strict=True)
    ]
    if isinstance(merge_length, Mapping):
        unknown = sorted(set(merge_length) - set(names))
        if unknown:
            raise SiteError(f"merge_length: no site named {', '.join(map(repr, unknown))} (found: {', '.join(names)})")
    return names


@dataclass(frozen=True)
class _Search:
    """What every site of one :func:`find_sites` call shares: the network and the AV lane."""

    queries: SumolibQueries
    offsets: Mapping[str, float]
    """s of the start of each lane along the AV lane (:func:`sumo_hov.sumo.sites.av_path_offsets`)."""
    av_edges: set[str]
    hold_x: float
    ramp_types: tuple[str, ...]

    def site_spec(self, name: str, site: _Found, wanted: float | None) -> tuple[float, str, SiteSpec]:
        """The site's spec, with L the acceleration lanes' usable length or ``wanted``, after every
        check of ``attach`` on the file; first the s of its x = 0 and its name (to sort by)."""
        ramp = _walk_ramp(self.queries, site, self.av_edges, self.hold_x)
        accel = [lane.getID() for lane in site.accel]
        spec = SiteSpec(
            name, ramp_lanes=ramp + accel[1:], accel_lanes=accel, merge_start=(site.beside[0].getID(), 0.0),
            merge_length=_EPS, hold_x=self.hold_x, ramp_types=self.ramp_types,
        )  # fmt: skip
        usable = region_length(resolve_site(self.queries, spec, self.offsets), self.queries)
        if wanted is not None and not 0.0 < wanted <= usable + _EPS:
            raise SiteError(
                f"site {name!r}: merge_length {wanted:g} m does not fit: the acceleration lane(s) "
                f"{', '.join(accel)} hold (0, {usable:.2f}] m"
            )
        length = round(usable, 6) if wanted is None else float(wanted)  # [m]: no float noise in the spec
        spec = dataclasses.replace(spec, merge_length=length)
        resolved = resolve_site(self.queries, spec, self.offsets)  # every check of attach, on the file
        return resolved.s0, name, spec


def spec_to_dict(spec: SiteSpec) -> dict:
    """A JSON-ready dict of a spec; ``SiteSpec(**d)`` gives it back."""
    out = dataclasses.asdict(spec)
    for key in ("ramp_lanes", "accel_lanes", "ramp_types"):
        out[key] = list(out[key])
    for key in ("merge_start", "hold"):
        out[key] = None if out[key] is None else list(out[key])
    return out


def _at_s(site: MergeSite, queries: SumolibQueries, s: float) -> tuple[str, float]:
    """The AV-lane lane and position of s (the lane that starts at s on a boundary)."""
    best = None
    for lane, start in sorted(site.av_lanes.items(), key=lambda item: item[1]):
        if start <= s + _EPS and s <= start + queries.lane_length(lane) + _EPS:
            best = (lane, max(0.0, s - start))
    return best if best is not None else ("?", float("nan"))


def describe(
    sites_or_specs: Sequence[SiteSpec | MergeSite],
    net,
    av_lanes: Sequence[str] | None = None,
    params: ModelParams | None = None,
) -> str:
    """The resolved geometry of each site, readable: its lanes with x and speed limits.

    Per site: name; ramp lanes and acceleration lanes; x = 0 as lane, position and s along
    the AV lane (= the length of AV lane upstream of x = 0); L; x_g as lane and position; a
    table of the ramp's lanes (junction internal lanes included) with their x span, length and
    speed limit; a warning where the ramp's speed limits bind (the lowest on m's path, the entry
    speed it gives, the spacing the AVs behind then need: :func:`sumo_hov.control.entry.speed_warning`,
    for ``params``, default the paper's). ``SiteSpec`` objects are resolved on ``net`` (a path or a
    ``sumolib`` net) and need ``av_lanes``; ``MergeSite`` objects (``ctrl.sites[i].site``,
    ``resolve_sites``) are shown as they are.
    """
    queries = SumolibQueries(net)
    specs = [item for item in sites_or_specs if isinstance(item, SiteSpec)]
    if specs and av_lanes is None:
        raise SiteError("describe: SiteSpec objects need av_lanes")
    resolved = iter(resolve_sites(queries, av_lanes, specs) if specs else [])
    sites = [next(resolved) if isinstance(item, SiteSpec) else item for item in sites_or_specs]
    blocks = []
    for site in sites:
        blocks.append(_describe_one(site, queries, params or ModelParams()))
    return "\n\n".join(blocks) + "\n"


def _describe_one(site: MergeSite, queries: SumolibQueries, params: ModelParams) -> str:
    lanes = sorted(site.ramp_lanes.items(), key=lambda item: item[1])
    first = min(site.ramp_lanes[lane] for lane in site.accel_lanes)
    ramp = [lane for lane, x in lanes if x < first and not lane.startswith(":")]
    accel = [lane for lane, _ in lanes if lane in site.accel_lanes]
    x0_lane, x0_pos = _at_s(site, queries, site.s0)
    usable = region_length(site, queries)
    rows = [
        f"site {site.name}",
        f"  ramp lanes           {', '.join(ramp)}",
        f"  acceleration lanes   {', '.join(accel)}",
        f"  x = 0                {x0_lane} at {x0_pos:.2f} m, s = {site.s0:.2f} m along the AV lane",
        f"  AV lane upstream     {site.s0:.2f} m before x = 0",
        f"  L                    {site.merge_length:.2f} m (the acceleration lanes hold {usable:.2f} m)",
        f"  x_g                  {site.hold_x:.2f} m: {site.hold_lane} at {site.hold_pos:.2f} m",
        f"  {'lane':<20} {'x from':>9} {'x to':>9} {'length':>8} {'limit':>7}  (m, speed limit m/s)",
    ]
    warnings = []
    for lane, x in lanes:
        length = queries.lane_length(lane)
        obj = queries.lane(lane)
        speed = float(obj.getSpeed()) if obj is not None else float("nan")
        if lane in site.accel_lanes:
            role = "acceleration"
        elif lane.startswith(":"):
            role = "junction"
        else:
            role = "ramp"
        if lane == site.hold_lane:
            role += f", x_g at {site.hold_pos:.2f} m"
        rows.append(f"  {lane:<20} {x:>9.2f} {x + length:>9.2f} {length:>8.2f} {speed:>7.2f}  {role}")
    text = speed_warning(site, params)
    warnings = [] if text is None else ["  warning: " + text.split(": ", 1)[1]]
    return "\n".join(rows + warnings)
