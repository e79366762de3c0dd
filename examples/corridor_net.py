"""A test corridor that sumo-hov did not generate: two curved on-ramps, its own IDs.

    A ──hw_in── B ──hw_m1a── C1 ──hw_m1b── C ──hw_mid── D ──hw_m2── E ──hw_out── F
                ↑ (curved onramp_west)                   ↑ (curved onramp_east)

Lanes 0 and 1 are general-purpose, lane 2 is the AV lane (vClass custom1 only); the merge
edges carry an acceleration lane 3 on the left. The first merge region spans two edges
and the junction C1 between them (with its internal lanes). The network is built with
internal junction lanes, as netconvert does by default. ``side="right"`` mirrors the
layout: the AV lane is lane 0 and the ramps join on the right (acceleration lane 0, AV
lane 1 on the merge edges).
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import sumolib

from sumo_hov.model.params import ModelParams
from sumo_hov.scenario.config import Demand
from sumo_hov.scenario.demand import insertion, platoon_schedule, streams

GENERAL = "passenger truck bus delivery"
"""Road classes of the general lanes (AVs excluded)."""
AV = "custom1"
EDGES = [  # id, from, to, lanes, has acceleration lane
    ("hw_in", "A", "B", False),
    ("hw_m1a", "B", "C1", True),
    ("hw_m1b", "C1", "C", True),
    ("hw_mid", "C", "D", False),
    ("hw_m2", "D", "E", True),
    ("hw_out", "E", "F", False),
]
NODES = {"A": -1500.0, "B": 0.0, "C1": 260.0, "C": 520.0, "D": 1500.0, "E": 1900.0, "F": 3600.0}


def roles(side: str, accel: bool) -> list[str]:
    """Lane roles of a mainline edge from lane 0 (rightmost): G general, AV, ACC acceleration."""
    lanes = ["G", "G", "AV"] + (["ACC"] if accel else [])
    return lanes if side == "left" else lanes[::-1]


def lane_ids(side: str) -> dict:
    """The IDs a user would look up in netedit: AV lane path, ramps, acceleration lanes."""
    av = {e: roles(side, accel).index("AV") for e, _, _, accel in EDGES}
    acc = roles(side, True).index("ACC")
    m1 = [f"hw_m1a_{acc}", f"hw_m1b_{acc}"]
    return {
        "av_lanes": [f"{e}_{av[e]}" for e, *_ in EDGES],
        "west": {"ramp": ["onramp_west_0", *m1], "accel": m1},
        "east": {"ramp": ["onramp_east_0", f"hw_m2_{acc}"], "accel": [f"hw_m2_{acc}"]},
    }


def _curve(x0: float, y0: float, x1: float, y1: float, n: int = 8) -> str:
    """A quarter-sine bend from (x0, y0) to (x1, y1)."""
    pts = []
    for i in range(n + 1):
        u = i / n
        pts.append(f"{x0 + (x1 - x0) * u:.2f},{y1 + (y0 - y1) * math.cos(u * math.pi / 2):.2f}")
    return " ".join(pts)


def _connections(side: str) -> list[str]:
    rows = []
    for (e1, _, _, acc1), (e2, _, _, acc2) in zip(EDGES, EDGES[1:], strict=False):
        r1, r2 = roles(side, acc1), roles(side, acc2)
        general1 = [i for i, r in enumerate(r1) if r == "G"]
        general2 = [i for i, r in enumerate(r2) if r == "G"]
        pairs = [(r1.index("AV"), r2.index("AV")), *zip(general1, general2, strict=True)]
        if acc1 and acc2:
            pairs.append((r1.index("ACC"), r2.index("ACC")))
        rows += [f'<connection from="{e1}" to="{e2}" fromLane="{a}" toLane="{b}"/>' for a, b in pairs]
    acc = roles(side, True).index("ACC")
    rows.append(f'<connection from="onramp_west" to="hw_m1a" fromLane="0" toLane="{acc}"/>')
    rows.append(f'<connection from="onramp_east" to="hw_m2" fromLane="0" toLane="{acc}"/>')
    return rows


def build(folder: Path, side: str = "left") -> Path:
    """Write the plain XML and build ``corridor.net.xml`` with netconvert."""
    folder.mkdir(parents=True, exist_ok=True)
    sign = 1.0 if side == "left" else -1.0
    nodes = [f'<node id="{n}" x="{x}" y="0"/>' for n, x in NODES.items()]
    nodes += [f'<node id="RW" x="-420" y="{sign * 160}"/>', f'<node id="RE" x="1080" y="{sign * 180}"/>']
    allow = {"G": GENERAL, "AV": AV, "ACC": AV}
    edges = []
    for e, a, b, accel in EDGES:
        lanes = "".join(f'<lane index="{i}" allow="{allow[r]}"/>' for i, r in enumerate(roles(side, accel)))
        edges.append(
            f'<edge id="{e}" from="{a}" to="{b}" numLanes="{len(roles(side, accel))}" speed="45">{lanes}</edge>'
        )
    for ramp, start, end, (x0, y0) in (
        ("onramp_west", "RW", "B", (-420, 160)),
        ("onramp_east", "RE", "D", (1080, 180)),
    ):
        x1 = NODES[end]
        shape = _curve(x0, sign * y0, x1, sign * 6)
        edges.append(
            f'<edge id="{ramp}" from="{start}" to="{end}" numLanes="1" speed="45" allow="{AV}" shape="{shape}"/>'
        )
    files = (("nod", "nodes", nodes), ("edg", "edges", edges), ("con", "connections", _connections(side)))
    for name, tag, rows in files:
        (folder / f"corridor.{name}.xml").write_text(f"<{tag}>\n" + "\n".join(rows) + f"\n</{tag}>\n")
    net = folder / "corridor.net.xml"
    cmd = [sumolib.checkBinary("netconvert"), "-n", "corridor.nod.xml", "-e", "corridor.edg.xml"]
    cmd += ["-x", "corridor.con.xml", "-o", net.name, "--no-turnarounds", "true", "--no-warnings", "true"]
    subprocess.run(cmd, cwd=folder, check=True, capture_output=True)
    return net


def routes(folder: Path, duration: float, seed: int = 1, side: str = "left", ramp_veh_h: float = 300.0,
           general_veh_h: float = 1200.0) -> Path:  # fmt: skip
    """Mainline AV platoons (Eqs. 17-18), AV ramp demand on both ramps, general traffic."""
    p = ModelParams()
    sched = platoon_schedule(duration, Demand(), p, streams(seed)["mainline"])
    depart, pos = insertion(sched.times, 0.1, p.vehicle_length, p.v_max)
    av_lane = roles(side, False).index("AV")
    main = "hw_in hw_m1a hw_m1b hw_mid hw_m2 hw_out"
    vtype = (f'vClass="{AV}" length="{p.vehicle_length:g}" minGap="{p.min_gap:g}" maxSpeed="{p.v_max:g}" '
             f'accel="{p.a_max:g}" decel="{p.d_max:g}" sigma="0" speedFactor="1"')  # fmt: skip
    lines = [
        "<routes>",
        f'<vType id="cav" {vtype} color="0,160,255"/>',
        f'<vType id="cav_ramp" {vtype} color="255,140,0"/>',
        '<vType id="hdv" vClass="passenger" color="180,180,180"/>',
        f'<route id="r_main" edges="{main}"/>',
        '<route id="r_west" edges="onramp_west hw_m1a hw_m1b hw_mid hw_m2 hw_out"/>',
        '<route id="r_east" edges="onramp_east hw_m2 hw_out"/>',
        f'<flow id="west" type="cav_ramp" route="r_west" begin="0" end="{duration:g}" vehsPerHour="{ramp_veh_h:g}" '
        f'departSpeed="15"/>',
        f'<flow id="east" type="cav_ramp" route="r_east" begin="0" end="{duration:g}" vehsPerHour="{ramp_veh_h:g}" '
        f'departSpeed="15"/>',
        f'<flow id="cars" type="hdv" route="r_main" begin="0" end="{duration:g}" vehsPerHour="{general_veh_h:g}" '
        f'departLane="best" departSpeed="max"/>',
    ]
    for i, (t, x) in enumerate(zip(depart, pos, strict=True)):
        lines.append(f'<vehicle id="cav{i}" type="cav" route="r_main" depart="{t:.3f}" departLane="{av_lane}" '
                     f'departPos="{x:.6f}" departSpeed="{p.v_max:g}" insertionChecks="none"/>')  # fmt: skip
    lines.append("</routes>")
    path = folder / "corridor.rou.xml"
    path.write_text("\n".join(lines) + "\n")
    return path


def sumo_args(folder: Path, duration: float) -> list[str]:
    """SUMO options for the corridor: 0.1 s ballistic steps, physical-overlap collisions."""
    files = ["-n", str(folder / "corridor.net.xml"), "-r", str(folder / "corridor.rou.xml")]
    steps = ["--step-length", "0.1", "--step-method.ballistic", "true", "--end", f"{duration:g}"]
    quiet = ["--no-step-log", "true", "--no-warnings", "true", "--time-to-teleport", "-1"]
    collisions = ["--collision.action", "warn", "--collision.mingap-factor", "0"]
    return files + steps + quiet + collisions + ["--collision-output", str(folder / "collisions.xml")]


def sites(side: str = "left"):
    """The two merge sites, in the corridor's own IDs; x_g 150 m of road before each region."""
    from sumo_hov.plugin import SiteSpec

    ids = lane_ids(side)
    west, east, av = ids["west"], ids["east"], ids["av_lanes"]
    return [
        SiteSpec("west", west["ramp"], west["accel"], merge_start=(av[1], 10.0), merge_length=450.0,
                 hold_x=-150.0, ramp_types=("cav_ramp",)),
        SiteSpec("east", east["ramp"], east["accel"], merge_start=(av[4], 10.0), merge_length=360.0,
                 hold_x=-150.0, ramp_types=("cav_ramp",)),
    ]  # fmt: skip
