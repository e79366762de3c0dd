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

    from sumo_hov.scenario import corridors
    spec = corridors.CorridorSpec(ramps=4)
    corridors.build(folder, spec)
    corridors.write_routes(folder, spec, duration=600.0)
    libsumo.start(["sumo", *corridors.sumo_args(folder, 600.0)])
    ctrl = attach(libsumo, corridors.lane_ids(spec)["av_lanes"], corridors.site_specs(spec), av_types=("cav",))

The modules: :mod:`.spec` (the options), :mod:`.layout` (edges, lane roles and positions, IDs),
:mod:`.plain` (the road as plain XML, built with netconvert), :mod:`.routes` (the demand).
"""

from sumo_hov.scenario.corridors.layout import junction_lanes, lane_ids, site_specs
from sumo_hov.scenario.corridors.plain import build
from sumo_hov.scenario.corridors.routes import sumo_args, write_routes
from sumo_hov.scenario.corridors.spec import (
    AV_SPEED,
    AV_TYPE,
    GENERAL_SPEED,
    HDV_TYPE,
    NET_FILE,
    RAMP_TYPE,
    ROUTE_FILE,
    CorridorSpec,
)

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
    "AV_SPEED",
    "GENERAL_SPEED",
    "AV_TYPE",
    "RAMP_TYPE",
    "HDV_TYPE",
]
