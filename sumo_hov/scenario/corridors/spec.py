"""What a test corridor is: its options (:class:`CorridorSpec`), file names and speed limits."""

from __future__ import annotations

from dataclasses import dataclass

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
    """A straight corridor with a dedicated AV lane and ``ramps`` on-ramps (see the package doc)."""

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
