"""The test corridors' layout and plain XML, without netconvert or SUMO."""

import re

import pytest

from sumo_hov.scenario import corridors
from sumo_hov.scenario.corridors.layout import mainline, roles
from sumo_hov.scenario.corridors.plain import plain_rows

SPECS = [
    corridors.CorridorSpec(),
    corridors.CorridorSpec(ramps=3, side="right", general_lanes=2, exit_after_site=1),
    corridors.CorridorSpec(ramps=2, av_entry_before_site=0, curved_ramps=True, avs_on_general=True),
]


@pytest.mark.parametrize("spec", SPECS)
def test_the_mainline_is_as_long_as_its_spec_says(spec):
    total = spec.upstream + (spec.ramps - 1) * spec.ramp_spacing + spec.accel_length + spec.downstream
    assert sum(e.length for e in mainline(spec)) == pytest.approx(total, abs=0.01)
    nodes, _, _ = plain_rows(spec)
    x_end = float(re.search(r'<node id="T" x="([-\d.]+)"', "\n".join(nodes)).group(1))
    assert x_end == pytest.approx(total, abs=0.01)


@pytest.mark.parametrize("spec", SPECS)
def test_every_connection_joins_edges_that_the_edges_file_declares(spec):
    _, edges, cons = plain_rows(spec)
    declared = {re.search(r'id="([^"]+)"', row).group(1) for row in edges}
    for row in cons:
        src, dst = re.search(r'from="([^"]+)" to="([^"]+)"', row).groups()
        assert src in declared and dst in declared


@pytest.mark.parametrize("spec", SPECS)
def test_each_site_has_one_ramp_joining_its_acceleration_lane(spec):
    _, _, cons = plain_rows(spec)
    ids = corridors.lane_ids(spec)
    for k, name in enumerate(spec.sites):
        accel = ids[name]["accel"][0]
        edge, lane = accel.rsplit("_", 1)
        joining = [row for row in cons if f'from="ramp{k}" to="{edge}"' in row]
        assert len(joining) == 1 and f'toLane="{lane}"' in joining[0]
        assert roles(spec, "acc")[int(lane)] == "ACC"


def test_the_av_lane_is_the_outer_lane_on_the_left_and_lane_0_beside_the_ramps_on_the_right():
    left = corridors.CorridorSpec(general_lanes=2)
    right = corridors.CorridorSpec(general_lanes=2, side="right")
    assert roles(left, "plain") == ["G", "G", "AV"] and roles(left, "acc") == ["G", "G", "AV", "ACC"]
    assert roles(right, "plain") == ["AV", "G", "G"] and roles(right, "acc") == ["ACC", "AV", "G", "G"]
    assert corridors.lane_ids(right)["av_lanes"][0] == "up_0"
