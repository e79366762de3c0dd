"""Merge sites: which SUMO lanes form the AV lane and a ramp, and the paper's x on them.

The AV lane is a path of SUMO lanes (junction internal lanes included) with a coordinate
s along it, shared by every site of a corridor. Each site has its own x = s - s0, with
x = 0 where its merge region starts. Ramp lanes carry x offsets measured backwards along
the ramp's path from the acceleration lane, so the hold point x_g is "150 m of road before
the merge region" however the ramp curves; acceleration lanes lie on the AV lane's edges,
so their x is that of the AV lane beside them.

:class:`SiteSpec` describes a site with a user's own IDs; :func:`resolve_sites` checks it
against a running simulation and returns :class:`MergeSite` objects for the controller.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from sumo_hov.control.geometry import MergeSite, SiteError
from sumo_hov.sumo.queries import NetworkQueries


@dataclass(frozen=True)
class SiteSpec:
    """One on-ramp described with the network's own IDs (see docs/PLUGIN.md).

    Lanes are SUMO lane IDs of normal lanes; the junction internal lanes between
    consecutive lanes are found from the network's connections.
    """

    name: str
    ramp_lanes: Sequence[str]
    """The ramp's lanes from upstream of the hold point up to, and including, the
    acceleration lane(s)."""
    accel_lanes: Sequence[str]
    """The last lanes of ``ramp_lanes``: beside the AV lane, on its edges, where m may merge."""
    merge_start: tuple[str, float]
    """(AV-lane lane ID, lane position) where the merge region starts: x = 0."""
    merge_length: float
    """L [m]."""
    hold: tuple[str, float] | None = None
    """(ramp lane ID, lane position) of the hold point x_g; or give ``hold_x``."""
    hold_x: float | None = None
    """x_g [m] (< 0): road distance of the hold point before the merge region."""
    ramp_types: Sequence[str] = ("ramp_av",)
    """vTypes of this ramp's vehicles: held at x_g, released and merged by the controller."""


class _Net:
    """The network queries of the resolver (:class:`sumo_hov.sumo.queries.NetworkQueries`), with
    errors that name the site."""

    def __init__(self, queries: NetworkQueries):
        self.q = queries

    def length(self, lane: str, site: str) -> float:
        length = self.q.lane_length(lane)
        if length is None:
            raise SiteError(f"site {site!r}: unknown lane {lane!r}")
        return length

    def edge(self, lane: str) -> str:
        return self.q.lane_edge(lane)

    def index(self, lane: str) -> int:
        return int(lane.rsplit("_", 1)[1])

    def via(self, lane: str, target: str, site: str) -> list[str]:
        """Internal lanes from ``lane`` to ``target`` (empty without internal links)."""
        chain = self.q.internal_lanes(lane, target)
        if chain is None:
            raise SiteError(f"site {site!r}: lane {lane!r} has no connection to {target!r}")
        return chain


def _expand(net: _Net, lanes: Sequence[str], site: str) -> list[str]:
    """The lanes with the junction internal lanes between them."""
    if not lanes:
        raise SiteError(f"site {site!r}: empty lane list")
    path = [lanes[0]]
    net.length(lanes[0], site)
    for a, b in zip(lanes, lanes[1:], strict=False):
        net.length(b, site)
        path += net.via(a, b, site) + [b]
    return path


def av_path_offsets(api, av_lanes: Sequence[str], site: str = "corridor") -> dict[str, float]:
    """s of the start of every lane of the AV lane (internal lanes included)."""
    net = _Net(NetworkQueries.of(api))
    offsets, s = {}, 0.0
    for lane in _expand(net, av_lanes, site):
        offsets[lane] = s
        s += net.length(lane, site)
    return offsets


def resolve_site(api, spec: SiteSpec, av_offsets: Mapping[str, float]) -> MergeSite:
    """Check ``spec`` against the running network and compute its x mapping."""
    net, name = _Net(NetworkQueries.of(api)), spec.name
    if spec.merge_length <= 0:
        raise SiteError(f"site {name!r}: merge_length must be > 0, got {spec.merge_length}")
    start_lane, start_pos = spec.merge_start
    net.length(start_lane, name)
    if start_lane not in av_offsets:
        raise SiteError(f"site {name!r}: merge_start lane {start_lane!r} is not on the AV lane")
    if not 0.0 <= start_pos <= net.length(start_lane, name):
        raise SiteError(f"site {name!r}: merge_start position {start_pos} is outside lane {start_lane!r}")
    s0 = av_offsets[start_lane] + start_pos
    av_by_edge = {net.edge(lane): lane for lane in av_offsets if not lane.startswith(":")}
    accel = list(spec.accel_lanes)
    if not accel or list(spec.ramp_lanes[-len(accel) :]) != accel:
        raise SiteError(f"site {name!r}: accel_lanes must be the last lanes of ramp_lanes")
    accel_x, targets = {}, {}
    for lane in accel:
        net.length(lane, name)
        av_lane = av_by_edge.get(net.edge(lane))
        if av_lane is None:
            raise SiteError(f"site {name!r}: acceleration lane {lane!r} is not on an edge of the AV lane")
        if abs(net.index(lane) - net.index(av_lane)) != 1:
            raise SiteError(f"site {name!r}: acceleration lane {lane!r} is not next to the AV lane {av_lane!r}")
        accel_x[lane] = av_offsets[av_lane] - s0
        targets[lane] = net.index(av_lane)
    ramp_x = _ramp_offsets(net, name, spec.ramp_lanes, accel, accel_x)
    beside = [
        lane for lane in ramp_x if lane in accel_x or (lane.startswith(":") and ramp_x[lane] >= accel_x[accel[0]])
    ]
    _check_region_covered(net, name, beside, ramp_x, spec.merge_length)
    if (spec.hold is None) == (spec.hold_x is None):
        raise SiteError(f"site {name!r}: give exactly one of hold=(lane, position) and hold_x")
    hold_lane, hold_pos = spec.hold if spec.hold is not None else _locate(net, name, ramp_x, accel, spec.hold_x)
    net.length(hold_lane, name)
    if hold_lane not in ramp_x or hold_lane in accel:
        raise SiteError(f"site {name!r}: hold lane {hold_lane!r} is not a ramp lane upstream of the merge region")
    hold_x = ramp_x[hold_lane] + hold_pos
    if not 0.0 <= hold_pos <= net.length(hold_lane, name) or hold_x >= 0.0:
        raise SiteError(f"site {name!r}: hold point {hold_pos} m on {hold_lane!r} is outside the ramp")
    limits = tuple(
        (x0, x0 + net.length(lane, name), net.q.lane_max_speed(lane))
        for lane, x0 in sorted(ramp_x.items(), key=lambda kv: kv[1])
    )
    return MergeSite(
        name=name, av_lanes=av_offsets, s0=s0, ramp_lanes=ramp_x, accel_lanes=targets,
        merge_length=spec.merge_length, hold_x=hold_x, hold_lane=hold_lane, queue="demand",
        ramp_route="", ramp_types=tuple(spec.ramp_types), speed_limits=limits,
    )  # fmt: skip


def _locate(net: _Net, name: str, ramp_x: dict, accel: list[str], hold_x: float) -> tuple[str, float]:
    """The ramp lane and position of x = hold_x (normal lanes only)."""
    for lane, x0 in ramp_x.items():
        if lane in accel or lane.startswith(":"):
            continue
        if x0 <= hold_x <= x0 + net.length(lane, name):
            return lane, hold_x - x0
    raise SiteError(f"site {name!r}: hold_x {hold_x} m is outside the ramp")


def _check_region_covered(net: _Net, name: str, accel: list[str], accel_x: dict, length: float) -> None:
    """The merge region [0, L] must lie on the acceleration lane(s) (and the junctions between them)."""
    spans = sorted((accel_x[lane], accel_x[lane] + net.length(lane, name)) for lane in accel)
    covered = 0.0
    for lo, hi in spans:
        if lo > covered + 1e-6:
            break
        covered = max(covered, hi)
    if spans[0][0] > 1e-6 or covered < length - 1e-6:
        raise SiteError(
            f"site {name!r}: the merge region [0, {length:g}] m is longer than the acceleration lane(s) "
            f"{', '.join(lane for lane in accel if not lane.startswith(':'))} "
            f"(they cover [{spans[0][0]:.1f}, {covered:.1f}] m)"
        )


def _ramp_offsets(net: _Net, name: str, ramp_lanes: Sequence[str], accel: list[str], accel_x: dict) -> dict:
    """x of every ramp lane's start, measured backwards along the ramp from the first accel lane."""
    path = _expand(net, ramp_lanes, name)
    first = path.index(accel[0])
    offsets, x = {}, accel_x[accel[0]]
    for lane in path[first:]:
        # an internal lane between two acceleration lanes continues from the previous one
        offsets[lane] = accel_x.get(lane, x)
        x = offsets[lane] + net.length(lane, name)
    x = accel_x[accel[0]]
    for lane in reversed(path[:first]):
        x -= net.length(lane, name)
        offsets[lane] = x
    return offsets


def _show(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def check_ids(value, what: str, allow_empty: bool = False) -> tuple[str, ...]:
    """A list of SUMO IDs (lanes, vTypes): a list or tuple of non-empty strings."""
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise SiteError(f"{what}: expected a list of IDs (strings), got {_show(value)}")
    if not value and not allow_empty:
        raise SiteError(f"{what}: expected at least one ID, got an empty list")
    bad = [v for v in value if not isinstance(v, str) or not v]
    if bad:
        raise SiteError(f"{what}: every ID must be a non-empty string, got {_show(bad[0])}")
    return tuple(value)


def check_number(value, what: str, positive: bool = False) -> float:
    """A finite real number (and > 0 when ``positive``)."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SiteError(f"{what}: expected a finite number, got {_show(value)}")
    if positive and value <= 0:
        raise SiteError(f"{what}: must be > 0, got {_show(value)}")
    return float(value)


def _check_position(value, what: str) -> None:
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise SiteError(f"{what}: expected (lane ID, position [m]), got {_show(value)}")
    check_ids(value[:1], what)
    check_number(value[1], f"{what} position")


def check_spec(spec) -> None:
    """The types and ranges of a SiteSpec's fields, before any is looked up in the network."""
    if not isinstance(spec, SiteSpec):
        raise SiteError(f"sites: expected SiteSpec objects, got {_show(spec)}")
    if not isinstance(spec.name, str) or not spec.name:
        raise SiteError(f"site name: expected a non-empty string, got {_show(spec.name)}")
    where = f"site {spec.name!r}"
    check_ids(spec.ramp_lanes, f"{where}: ramp_lanes")
    check_ids(spec.accel_lanes, f"{where}: accel_lanes")
    _check_position(spec.merge_start, f"{where}: merge_start")
    check_number(spec.merge_length, f"{where}: merge_length", positive=True)
    if spec.hold is not None:
        _check_position(spec.hold, f"{where}: hold")
    if spec.hold_x is not None:
        check_number(spec.hold_x, f"{where}: hold_x")
    check_ids(spec.ramp_types, f"{where}: ramp_types")


def resolve_sites(api, av_lanes: Sequence[str], specs: Sequence[SiteSpec]) -> list[MergeSite]:
    """Resolve every site of a corridor on one shared AV lane; errors name site and ID."""
    check_ids(av_lanes, "av_lanes")
    if isinstance(specs, str) or not isinstance(specs, Sequence) or not specs:
        raise SiteError(f"sites: expected a non-empty list of SiteSpec, got {_show(specs)}")
    for spec in specs:
        check_spec(spec)
    names = [spec.name for spec in specs]
    if len(set(names)) != len(names):
        raise SiteError(f"site names must be unique, got {names}")
    offsets = av_path_offsets(api, av_lanes)
    return [resolve_site(api, spec, offsets) for spec in specs]
