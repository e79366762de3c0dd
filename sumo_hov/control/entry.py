"""What a ramp's speed limits do to m's entry (docs/MODEL.md, decisions 20 and 24): the limit that
binds, the entry speed it gives, and the spacing the AVs behind m then need to absorb its speed.
``sumo-hov sites`` and ``attach`` give the same warning from here."""

from __future__ import annotations

from sumo_hov.control.geometry import MergeSite
from sumo_hov.model.params import ModelParams
from sumo_hov.model.ramp_limits import SpeedLimits, predict_arrival, ramp_limits_bind
from sumo_hov.model.safety import entry_spacing


def binding_limit(site: MergeSite) -> tuple[str, float, float] | None:
    """(lane, x of its start, limit [m/s]) of the lowest speed limit on m's path from x_g to L, or
    None without limits."""
    pieces = [piece for piece in site.speed_limits if piece[1] > site.hold_x and piece[0] < site.merge_length]
    if not pieces:
        return None
    x0, _, limit = min(pieces, key=lambda piece: piece[2])
    lane = min(site.ramp_lanes, key=lambda name: abs(site.ramp_lanes[name] - x0))
    return lane, x0, limit


def speed_warning(site: MergeSite, p: ModelParams) -> str | None:
    """The warning of a site whose ramp speed limits bind (None where they do not): the lowest
    limit on m's path (lane and value), the entry speed it gives, and what the safety condition
    then costs in spacing behind m."""
    lowest = binding_limit(site)
    limits = SpeedLimits(tuple(site.speed_limits), p.d_max)
    if lowest is None or not ramp_limits_bind(site.hold_x, site.merge_length, p, limits):
        return None
    lane, x0, limit = lowest
    t_free, v_free = predict_arrival(site.hold_x, p, None)
    t_lim, v_lim = predict_arrival(site.hold_x, p, limits)
    need, free_need = entry_spacing(v_lim, p.v_max, p), entry_spacing(v_free, p.v_max, p)
    return (
        f"site {site.name!r}: the ramp's speed limits bind: the lowest on m's path is {limit:.2f} m/s on {lane} "
        f"(x = {x0:.0f} m); m reaches x = 0 at {v_lim:.1f} m/s, {t_lim:.1f} s after release (on a straight ramp "
        f"{v_free:.1f} m/s after {t_free:.1f} s), and the release rule predicts with that profile (docs/MODEL.md, "
        f"decision 20). Behind an m that slow the AVs arriving at {p.v_max:g} m/s need {need:.0f} m of spacing to "
        f"absorb its speed, against {max(free_need, p.D):.0f} m on a straight ramp (decision 24): fewer gaps qualify, "
        "and m merges further along its acceleration lane, or late at its end"
    )
