"""A merge site's geometry for the controller: the AV lane's lanes with their s, the ramp's lanes
with their x, the merge region and the hold point."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType


class SiteError(ValueError):
    """A merge site does not fit the network: the message names the site and the ID."""


@dataclass(frozen=True)
class MergeSite:
    """Geometry and IDs of one on-ramp merging into the AV lane, resolved for the controller."""

    name: str
    av_lanes: Mapping[str, float]
    """SUMO lanes that make up the AV lane -> s of each lane's start [m] (shared by all sites)."""
    s0: float
    """s of this site's x = 0, the start of its merge region [m]."""
    ramp_lanes: Mapping[str, float]
    """Lanes of the ramp and the acceleration lane(s) -> x of each lane's start [m]."""
    accel_lanes: Mapping[str, int]
    """Acceleration lanes (merging allowed) -> index of the AV lane beside them on their edge."""
    merge_length: float
    """L, length of the merge region starting at x = 0 [m]."""
    hold_x: float
    """x_g, the hold point on the ramp (< 0) [m]."""
    hold_lane: str
    """The ramp lane of x_g."""
    queue: str = "managed"
    """``managed``: the controller places queued vehicles at x_g (generated scenarios);
    ``demand``: the ramp vehicles of the user's own demand drive to x_g and stop there."""
    ramp_route: str = ""
    """Route of the vehicles a managed queue places at x_g (required for a managed queue)."""
    ramp_types: tuple[str, ...] = ()
    """vTypes of this site's ramp vehicles (the first is used for a managed queue)."""
    speed_limits: tuple[tuple[float, float, float], ...] = ()
    """(x_start, x_end, limit) of every lane of ``ramp_lanes`` (decision 20); empty: no limit
    below v_max (the generated network's lanes allow 70 m/s)."""

    def __post_init__(self) -> None:
        for name in ("av_lanes", "ramp_lanes", "accel_lanes"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))
        if not self.ramp_types or (self.queue == "managed" and not self.ramp_route):
            raise SiteError(f"site {self.name!r}: a managed queue needs ramp_route and ramp_types; any site ramp_types")

    @property
    def ramp_type(self) -> str:
        return self.ramp_types[0]

    @property
    def upstream_end(self) -> float:
        """x of the upstream end of the AV lane (where the open lane's virtual b stands, < 0)."""
        return min(self.av_lanes.values()) - self.s0

    @property
    def hold_pos(self) -> float:
        """Lane position of x_g on ``hold_lane``."""
        return self.hold_x - self.ramp_lanes[self.hold_lane]
