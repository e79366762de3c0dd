"""Controller cost against plain SUMO, side by side in one invocation.

    python benchmarks/bench_controller.py [--duration 2000] [--repeat 3] [--scenario FILE]

Runs, on the same generated files of the scenario (default: the embedded default):
  (a) plain ``sumo`` with the AVs on SUMO's own ACC car-following model (no controller,
      no ramp vehicles: the controller adds those);
  (a2) the files of (a) stepped through libsumo from Python, nothing else: SUMO's
      shared-library build on the same work (a2/a is that build's cost, which sumo-hov
      cannot change; b/a2 is sumo-hov's on that build);
  (b) sumo-hov on libsumo;
  (c) sumo-hov on TraCI.
Each is a fresh child process; wall time, CPU time (child and its waited-for children)
and peak RSS come from ``os.wait4``. The cases run in ``--repeat`` rounds of (a, a2, b, c),
so that a slow spell of a shared machine slows every case alike; medians are printed with
the fastest wall time, microseconds per vehicle-step (vehicle-steps from SUMO's tripinfo,
unfinished trips included), and the ratios b/a, a2/a, b/a2 and c/b of the medians and of
each round.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import sumolib

from sumo_hov.experiments.runner import ROUTES, prepare
from sumo_hov.scenario.config import Scenario, load_scenario
from sumo_hov.scenario.demand import platoon_schedule, streams, write_routes
from sumo_hov.scenario.network import NetworkSpec

CHILD = """
import sys
from pathlib import Path
from sumo_hov.scenario.config import load_scenario
from sumo_hov.scenario.network import NetworkSpec
from sumo_hov.experiments.runner import simulate
scenario = load_scenario(sys.argv[1])
simulate(scenario, NetworkSpec(scenario.geometry), Path(sys.argv[2]), sys.argv[3], extra_args=sys.argv[4:])
"""

PLAIN_LIBSUMO = """
import sys
import libsumo
libsumo.start(["sumo", "-c", sys.argv[1], *sys.argv[3:]])
for _ in range(int(sys.argv[2])):
    libsumo.simulationStep()
libsumo.close()
"""


def timed(cmd: list[str]) -> dict[str, float]:
    """Run a command as a child; its wall time, CPU time and peak RSS."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if status != 0:
        raise RuntimeError(f"{cmd[0]} failed: {proc.stderr.read().decode()[-2000:]}")
    proc.stderr.close()
    return {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "peak_rss_mb": usage.ru_maxrss / 1024}


def vehicle_steps(tripinfo: Path, step: float) -> float:
    return sum(float(t.get("duration")) for t in ET.parse(tripinfo).getroot().iter("tripinfo")) / step


def measure(scenario: Scenario, folder: Path, repeat: int, traci: bool = True) -> dict[str, dict[str, float]]:
    plain, hov = folder / "plain", folder / "hov"
    spec, cfg = prepare(scenario, hov)
    prepare(scenario, plain)
    rng = streams(scenario.run.seed)["mainline"]
    sched = platoon_schedule(scenario.run.duration, scenario.demand, scenario.model, rng)
    write_routes(plain / ROUTES, scenario, NetworkSpec(scenario.geometry), sched, av_model="ACC")
    toml = hov / "scenario.toml"
    unfinished = ["--tripinfo-output.write-unfinished", "true"]
    n_steps = round(scenario.run.duration / scenario.run.step_length)
    cases = {
        "a_plain_sumo": [sumolib.checkBinary("sumo"), "-c", str(plain / "hov.sumocfg"), *unfinished],
        "a2_plain_libsumo": [sys.executable, "-c", PLAIN_LIBSUMO, str(plain / "hov.sumocfg"), str(n_steps)]
        + unfinished,
        "b_libsumo": [sys.executable, "-c", CHILD, str(toml), str(cfg), "libsumo", *unfinished],
        "c_traci": [sys.executable, "-c", CHILD, str(toml), str(cfg), "traci", *unfinished],
    }
    if not traci:
        del cases["c_traci"]
    # rounds of (a, b, c): a slow spell of the machine then hits every case alike
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in cases}
    for _ in range(repeat):
        for name, cmd in cases.items():
            runs[name].append(timed(cmd))
    out = {}
    for name, rows in runs.items():
        row = {key: statistics.median(r[key] for r in rows) for key in rows[0]}
        row["wall_min_s"] = min(r["wall_s"] for r in rows)
        trip_dir = plain if name.startswith("a") else hov
        steps = vehicle_steps(trip_dir / "tripinfo.xml", scenario.run.step_length)
        row["us_per_vehicle_step"] = 1e6 * row["wall_s"] / steps
        out[name] = row
        print(
            f"{name:16s} wall {row['wall_s']:7.2f} s (min {row['wall_min_s']:6.2f})  cpu {row['cpu_s']:7.2f} s  "
            f"peak RSS {row['peak_rss_mb']:7.1f} MB  {row['us_per_vehicle_step']:6.2f} us/vehicle-step",
            flush=True,
        )

    def per_round(num: str, den: str) -> list[float]:
        return [n["wall_s"] / d["wall_s"] for d, n in zip(runs[den], runs[num], strict=True)]

    out["round_ratios"] = {
        "b/a": per_round("b_libsumo", "a_plain_sumo"),
        "a2/a": per_round("a2_plain_libsumo", "a_plain_sumo"),
        "b/a2": per_round("b_libsumo", "a2_plain_libsumo"),
    }
    if "c_traci" in runs:
        out["round_ratios"]["c/b"] = per_round("c_traci", "b_libsumo")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", help="scenario TOML (default: the embedded default)")
    parser.add_argument("--duration", type=float, default=2000.0, help="simulated seconds")
    parser.add_argument("--repeat", type=int, default=3, help="runs per case (median)")
    parser.add_argument("--skip-traci", action="store_true", help="leave out case (c)")
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario) if args.scenario else Scenario()
    scenario = scenario.with_values({"duration": args.duration})
    print(f"duration {args.duration:g} s, step {scenario.run.step_length} s, median of {args.repeat}")
    with tempfile.TemporaryDirectory() as tmp:
        res = measure(scenario, Path(tmp), args.repeat, traci=not args.skip_traci)
    a, b = res["a_plain_sumo"], res["b_libsumo"]
    ratios = res["round_ratios"]
    ba = ratios["b/a"]
    print(
        f"b/a (libsumo / plain sumo) = {b['wall_s'] / a['wall_s']:.2f} (medians); "
        f"per round: median {statistics.median(ba):.2f}, range {min(ba):.2f}-{max(ba):.2f}"
    )
    for key, what in (("a2/a", "plain libsumo / plain sumo: SUMO's shared-library build"),
                      ("b/a2", "libsumo / plain libsumo: sumo-hov on the same build")):  # fmt: skip
        r = ratios[key]
        print(f"{key:4s} ({what}) per round: median {statistics.median(r):.2f}, range {min(r):.2f}-{max(r):.2f}")
    if "c_traci" in res:
        print(
            f"c/b (traci / libsumo)      = {res['c_traci']['wall_s'] / b['wall_s']:.2f} (medians); "
            f"per round: median {statistics.median(ratios['c/b']):.2f}"
        )
    if args.json:
        Path(args.json).write_text(json.dumps({"duration_s": args.duration, "repeat": args.repeat, **res}, indent=2))


if __name__ == "__main__":
    main()
