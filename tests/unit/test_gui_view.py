"""sumo-gui's view on a merge region and its role colours (sumo_hov.sumo.gui) on plain shapes and
fakes, and the controller's roles: no SUMO."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from sumo_hov.control.controller import HovController
from sumo_hov.control.geometry import MergeSite
from sumo_hov.control.records import Role
from sumo_hov.sumo.gui import COLOURS, RolePainter, bounding_box, merge_box, shape_piece, viewport

SITE = MergeSite(
    name="ramp",
    av_lanes={"up_0": 0.0, "merge_0": 1000.0, "down_0": 1500.0},
    s0=1000.0,
    ramp_lanes={"far_0": -400.0, "ramp_0": -200.0, "accel_0": 0.0},
    accel_lanes={"accel_0": 0},
    merge_length=500.0,
    hold_x=-150.0,
    hold_lane="ramp_0",
    ramp_route="ramp",
    ramp_types=("ramp_av",),
)
LENGTHS = {"up_0": 1000.0, "merge_0": 500.0, "down_0": 2000.0, "far_0": 200.0, "ramp_0": 200.0, "accel_0": 500.0}
SHAPES = {
    "up_0": [(0.0, 0.0), (1000.0, 0.0)],
    "merge_0": [(1000.0, 0.0), (1500.0, 0.0)],
    "down_0": [(1500.0, 0.0), (3500.0, 0.0)],
    "far_0": [(600.0, 300.0), (800.0, 300.0)],  # upstream of x_g: not in view
    "ramp_0": [(800.0, 300.0), (1000.0, 300.0), (1000.0, 3.2)],  # 200 m long, drawn 496.8 m
    "accel_0": [(1000.0, 3.2), (1500.0, 3.2)],
}


def test_a_piece_of_a_shape_is_cut_at_positions_scaled_to_the_shapes_own_length():
    shape = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0)]  # drawn 200 m long
    assert shape_piece(shape, 200.0, 50.0, 150.0) == [(50.0, 0.0), (100.0, 0.0), (100.0, 50.0)]
    assert shape_piece(shape, 100.0, 25.0, 75.0) == [(50.0, 0.0), (100.0, 0.0), (100.0, 50.0)]  # a 100 m lane
    assert shape_piece(shape, 200.0, 0.0, 200.0) == shape
    assert shape_piece(shape, 200.0, 120.0, 120.0) == [(100.0, 20.0), (100.0, 20.0)]


def test_the_bounding_box_holds_every_point_with_the_margin_on_every_side():
    assert bounding_box([(1.0, 5.0), (-2.0, 3.0), (4.0, -1.0)]) == (-2.0, -1.0, 4.0, 5.0)
    assert bounding_box([(1.0, 5.0)], margin=2.0) == (-1.0, 3.0, 3.0, 7.0)
    with pytest.raises(ValueError):
        bounding_box([])


def test_the_merge_box_runs_from_the_hold_point_on_the_ramp_to_the_end_of_the_merge_region():
    box = merge_box(SITE, SHAPES.__getitem__, LENGTHS.__getitem__, margin=0.0)
    # x_g, 50 m along the 200 m ramp lane, is drawn at (924.2, 300); the AV lane beside it reaches back to 850
    assert box == pytest.approx((850.0, 0.0, 1500.0, 300.0))
    assert merge_box(SITE, SHAPES.__getitem__, LENGTHS.__getitem__, margin=10.0) == pytest.approx(
        (840.0, -10.0, 1510.0, 310.0)
    )


def test_a_hold_point_closer_to_the_merge_region_shrinks_the_box_upstream():
    near = MergeSite(**{**SITE.__dict__, "hold_x": -50.0, "av_lanes": dict(SITE.av_lanes),
                        "ramp_lanes": dict(SITE.ramp_lanes), "accel_lanes": dict(SITE.accel_lanes)})  # fmt: skip
    x0, y0, x1, y1 = merge_box(near, SHAPES.__getitem__, LENGTHS.__getitem__, margin=0.0)
    assert (x0, x1) == pytest.approx((950.0, 1500.0)) and y0 == 0.0
    assert y1 == pytest.approx(300.0 - (150.0 * 496.8 / 200.0 - 200.0))  # x_g on the ramp's second leg


def test_the_viewport_centres_the_box_and_zooms_the_networks_width_onto_it():
    assert viewport((0.0, 0.0, 100.0, 50.0), 1000.0) == (1000.0, 50.0, 25.0)


class Colouring:
    """A fake sumo-gui: ``set_color`` records each call; vehicles in ``unknown`` are not there yet."""

    def __init__(self):
        self.calls: list[tuple[str, tuple]] = []
        self.unknown: set[str] = set()

    def set_color(self, vid, rgba):
        if vid in self.unknown:
            raise KeyError(vid)
        self.calls.append((vid, rgba))


def test_the_painter_colours_only_the_vehicles_whose_role_changed():
    gui, roles = Colouring(), {"av.0": Role.AV, "av.1": Role.AV, "r.0": Role.QUEUED}
    painter = RolePainter(lambda: roles, gui.set_color)
    assert painter.paint() == 3 and sorted(gui.calls) == sorted((v, COLOURS[r]) for v, r in roles.items())
    gui.calls.clear()
    assert painter.paint() == 0 and gui.calls == []  # nothing changed: nothing is sent
    roles.update({"r.0": Role.M, "av.1": Role.A})
    roles.pop("av.0")  # it left: it keeps its colour, and is forgotten
    assert painter.paint() == 2 and sorted(gui.calls) == [("av.1", COLOURS[Role.A]), ("r.0", COLOURS[Role.M])]
    assert painter.shown == {"av.1": Role.A, "r.0": Role.M}


def test_a_vehicle_sumo_does_not_know_yet_is_coloured_at_the_next_call():
    gui, roles = Colouring(), {"r.1": Role.QUEUED}
    gui.unknown.add("r.1")  # placed at x_g, not yet inserted
    painter = RolePainter(lambda: roles, gui.set_color)
    assert painter.paint() == 0 and painter.shown == {}
    gui.unknown.clear()
    assert painter.paint() == 1 and gui.calls == [("r.1", COLOURS[Role.QUEUED])]


def test_every_role_has_its_own_colour():
    assert set(COLOURS) == set(Role) and len(set(COLOURS.values())) == len(Role)


def test_the_controllers_roles_are_the_av_lanes_avs_then_each_sites_queue_m_a_and_b():
    sites = [SimpleNamespace(roles=lambda: {"r0.3": Role.M, "av.2": Role.A, "av.1": Role.B, "r0.4": Role.QUEUED}),
             SimpleNamespace(roles=lambda: {"r1.0": Role.QUEUED})]  # fmt: skip
    ctrl = SimpleNamespace(lineup=SimpleNamespace(ids=("av.0", "av.1", "av.2", "r0.3")), sites=sites)
    assert HovController.roles(ctrl) == {"av.0": Role.AV, "av.1": Role.B, "av.2": Role.A, "r0.3": Role.M,
                                         "r0.4": Role.QUEUED, "r1.0": Role.QUEUED}  # fmt: skip
