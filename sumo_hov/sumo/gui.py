"""sumo-gui on a merge site: the view on its merge region, and the vehicles coloured by role.

Used only with ``--gui`` (``sumo-hov run``, ``sumo-hov corridor``): a run without it never calls
into this module, and a run with it has the same results (colours and the view change nothing
SUMO computes). The view is the box around the site's lanes from the hold point x_g to the end
of the merge region L, with a margin: the same :func:`merge_box` from the network file (the
viewport of a run folder's ``hov.gui.xml``) and from the running simulation (TraCI's
``gui.setBoundary``). The colours follow :meth:`sumo_hov.control.controller.HovController.roles`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

from sumo_hov.control.geometry import MergeSite
from sumo_hov.control.records import Role

Point = tuple[float, float]
Box = tuple[float, float, float, float]
"""(x_min, y_min, x_max, y_max) in the network's coordinates [m]."""

MARGIN = 25.0
"""[m] Around the merge region's lanes in the view."""

COLOURS: Mapping[Role, tuple[int, int, int, int]] = {
    Role.AV: (30, 90, 255, 255),  # blue
    Role.QUEUED: (255, 150, 0, 255),  # orange
    Role.M: (230, 0, 0, 255),  # red
    Role.A: (255, 230, 0, 255),  # yellow
    Role.B: (0, 200, 0, 255),  # green
}
"""RGBA of each role in sumo-gui (docs/PLUGIN.md, *Your own .sumocfg in one command*)."""


def shape_piece(shape: Sequence[Point], length: float, start: float, end: float) -> list[Point]:
    """The points of a lane's ``shape`` between lane positions ``start`` and ``end`` [m] of a lane
    ``length`` m long (positions are scaled to the shape's own length, as SUMO does): the two
    ends, interpolated, and the shape's points between them."""
    seg = [((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5 for (x0, y0), (x1, y1) in zip(shape, shape[1:], strict=False)]
    scale = sum(seg) / length if length > 0 else 0.0
    lo, hi = start * scale, end * scale

    def at(d: float) -> Point:
        for (x0, y0), (x1, y1), n in zip(shape, shape[1:], seg, strict=False):
            if d <= n:
                f = d / n if n > 0 else 0.0
                return x0 + f * (x1 - x0), y0 + f * (y1 - y0)
            d -= n
        return shape[-1]

    inner, run = [], 0.0
    for point, n in zip(shape[1:], seg, strict=False):
        run += n
        if lo < run < hi:
            inner.append(point)
    return [at(lo), *inner, at(hi)]


def bounding_box(points: Iterable[Point], margin: float = 0.0) -> Box:
    """The smallest box holding ``points``, grown by ``margin`` on every side."""
    xs, ys = zip(*points, strict=True)
    return min(xs) - margin, min(ys) - margin, max(xs) + margin, max(ys) + margin


def merge_box(
    site: MergeSite,
    shape_of: Callable[[str], Sequence[Point]],
    length_of: Callable[[str], float],
    margin: float = MARGIN,
) -> Box:
    """The box around the site's ramp, acceleration and AV lanes from x_g to L, with ``margin``;
    ``shape_of`` and ``length_of`` give a lane's shape and length (the network file or TraCI)."""
    spans = [*site.ramp_lanes.items(), *((lane, s - site.s0) for lane, s in site.av_lanes.items())]
    points = []
    for lane, x0 in spans:
        length = float(length_of(lane))
        lo, hi = max(site.hold_x, x0), min(site.merge_length, x0 + length)
        if lo <= hi:
            points += shape_piece(shape_of(lane), length, lo - x0, hi - x0)
    return bounding_box(points, margin)


def viewport(box: Box, net_width: float) -> tuple[float, float, float]:
    """sumo-gui's viewport (zoom [%], x, y) that shows ``box`` on a network ``net_width`` m wide:
    zoom 100 shows the whole width of a network wider than the window (as the generated one is)."""
    x0, y0, x1, y1 = box
    return 100.0 * net_width / (x1 - x0), (x0 + x1) / 2, (y0 + y1) / 2


def net_viewport(net_file: str | Path, site: MergeSite, margin: float = MARGIN) -> tuple[float, float, float]:
    """The :func:`viewport` on ``site``'s merge region, from its network file."""
    from sumo_hov.sumo.netfile import load_net

    net = load_net(net_file)
    box = merge_box(site, lambda lane: net.getLane(lane).getShape(), lambda lane: net.getLane(lane).getLength(), margin)
    (left, _), (right, _) = net.getBBoxXY()
    return viewport(box, right - left)


class RolePainter:
    """Colours, at each call, the vehicles whose role changed since the last (only those):
    ``roles()`` gives vehicle -> :class:`Role`, ``set_color(vehicle, rgba)`` colours one. A vehicle
    SUMO does not know (yet) raises one of ``unknown`` and is tried again at the next call; one
    that has no role any more keeps its last colour."""

    def __init__(
        self,
        roles: Callable[[], Mapping[str, Role]],
        set_color: Callable[[str, tuple[int, int, int, int]], None],
        unknown: tuple[type[Exception], ...] = (KeyError,),
    ):
        self._roles, self._set_color, self._unknown = roles, set_color, unknown
        self.shown: dict[str, Role] = {}
        """Each vehicle's role as coloured."""

    def paint(self) -> int:
        """Colour the changes; how many vehicles were coloured."""
        now, shown, painted = self._roles(), self.shown, 0
        for vid, role in now.items():
            if shown.get(vid) != role:
                try:
                    self._set_color(vid, COLOURS[role])
                except self._unknown:
                    shown.pop(vid, None)
                    continue
                shown[vid] = role
                painted += 1
        for vid in [vid for vid in shown if vid not in now]:
            del shown[vid]
        return painted


def show_merge(session, ctrl) -> RolePainter:
    """In sumo-gui (a TraCI session): the default view on the first site's merge region, and the
    vehicles coloured by their roles from the next step on (a step listener of ``session``'s).
    ``ctrl`` is the :class:`sumo_hov.control.controller.HovController` attached to it."""
    from traci.exceptions import TraCIException

    api = session.api
    box = merge_box(ctrl.sites[0].site, api.lane.getShape, api.lane.getLength)
    api.gui.setBoundary(api.gui.DEFAULT_VIEW, *box)
    painter = RolePainter(ctrl.roles, api.vehicle.setColor, (TraCIException,))
    api.addStepListener(session.step_listener(painter.paint))
    return painter
