"""Cost at corridor scale: K on-ramps onto one AV lane, sumo-hov against plain SUMO.

    python benchmarks/bench_corridor.py [--ramps 1 4 16] [--duration 1200] [--repeat 3]
                                        [--ramp-veh-h 30] [--json FILE]

For each K, a straight corridor of ``sumo_hov.scenario.corridors`` (2.5 km per ramp, AV platoons
end to end (Eqs. 17-18), ``--ramp-veh-h`` per ramp, 1,500 veh/h of general traffic) is built
once; then, in ``--repeat`` interleaved rounds over every K:
  (a) plain ``sumo`` on the same files, every vehicle on SUMO's own models (the ramp vehicles
      merge by SUMO's lane changer);
  (b) sumo-hov: libsumo with the plugin attached (``attach``), ``ctrl.step()`` timed inside.
Each case is a fresh child process; wall and CPU time (the child and what it waited for) and
peak RSS come from ``os.wait4``. Vehicle-steps are counted in the child (``getIDCount`` per
step, for both cases); microseconds per vehicle-step are given for the whole run and, for (b),
for ``ctrl.step`` alone. Printed: medians over the rounds, merges per site, and the targets of
issue #14: the controller's µs per vehicle-step at the largest K at most 1.3x that at the
smallest, and (b)'s cost per vehicle-step relative to plain SUMO at most 1.3x from the
smallest K to the largest.

The default demand (30 veh/h per ramp) is one the AV lane can carry at K = 16: the lane's
capacity is v_max / (h v_max + D) = 0.84 veh/s, of which the platoons take 0.61.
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
from pathlib import Path

from sumo_hov.scenario import corridors

CHILD = r"""
import json, sys, time, warnings
import libsumo
from sumo_hov.scenario import corridors
from sumo_hov.scenario.corridors import CorridorSpec
mode, folder, duration, ramps = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
spec = CorridorSpec(ramps=ramps)
libsumo.start(["sumo", *corridors.sumo_args(folder, duration)])
steps = round(duration / 0.1)
vehicle_steps = 0
count = libsumo.vehicle.getIDCount
out = {}
if mode == "plain":
    for _ in range(steps):
        libsumo.simulationStep()
        vehicle_steps += count()
    out["collisions"] = None
else:
    from sumo_hov.plugin import attach
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ctrl = attach(libsumo, corridors.lane_ids(spec)["av_lanes"], corridors.site_specs(spec), av_types=("cav",))
    ctrl_s, clock = 0.0, time.perf_counter
    for _ in range(steps):
        libsumo.simulationStep()
        t0 = clock()
        ctrl.step()
        ctrl_s += clock() - t0
        vehicle_steps += count()
    sites = ctrl.site_metrics()
    scans = [logic.release for logic in ctrl.sites]
    evaluations = sum(s.evaluations for s in scans)
    out.update(
        ctrl_step_s=ctrl_s,
        merges_per_site=[sites[name]["merges"] for name in sites],
        failed_merges=ctrl.failed_merges,
        release_evaluations=evaluations,
        avs_per_evaluation=sum(s.scanned for s in scans) / evaluations if evaluations else 0.0,
        av_updates=ctrl.updates,
        min_gap_m=ctrl.stats.min_gap,
    )
out["vehicle_steps"] = vehicle_steps
out["sumo_collisions"] = None
libsumo.close()
print(json.dumps(out))
"""


def timed(cmd: list[str]) -> dict:
    """Run a child; its wall and CPU time, peak RSS and the JSON it printed."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    stdout = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    stderr = proc.stderr.read().decode()
    proc.stdout.close()
    proc.stderr.close()
    if status != 0:
        raise RuntimeError(f"{' '.join(cmd[:3])} failed: {stderr[-2000:]}")
    row = json.loads(stdout.decode().strip().splitlines()[-1])
    row.update(wall_s=wall, cpu_s=usage.ru_utime + usage.ru_stime, peak_rss_mb=usage.ru_maxrss / 1024)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ramps", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--duration", type=float, default=1200.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--ramp-veh-h", type=float, default=30.0)
    parser.add_argument("--general-veh-h", type=float, default=1500.0)
    parser.add_argument("--json", help="also write the figures to this JSON file")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folders = {}
        for k in args.ramps:
            folder = Path(tmp) / f"k{k}"
            spec = corridors.CorridorSpec(ramps=k)
            corridors.build(folder, spec)
            corridors.write_routes(folder, spec, args.duration, ramp_veh_h=args.ramp_veh_h,
                                   general_veh_h=args.general_veh_h)  # fmt: skip
            folders[k] = folder
        runs = {(k, mode): [] for k in args.ramps for mode in ("plain", "hov")}
        for _ in range(args.repeat):  # rounds over every case: a slow spell hits them alike
            for k in args.ramps:
                for mode in ("plain", "hov"):
                    cmd = [sys.executable, "-c", CHILD, mode, str(folders[k]), str(args.duration), str(k)]
                    runs[(k, mode)].append(timed(cmd))
    table = {}
    for k in args.ramps:
        a, b = runs[(k, "plain")], runs[(k, "hov")]
        med = {m: {key: statistics.median(r[key] for r in rows) for key in ("wall_s", "cpu_s", "peak_rss_mb")}
               for m, rows in (("plain", a), ("hov", b))}  # fmt: skip
        steps_a, steps_b = a[0]["vehicle_steps"], b[0]["vehicle_steps"]
        ctrl_s = statistics.median(r["ctrl_step_s"] for r in b)
        row = {
            "vehicle_steps_plain": steps_a,
            "vehicle_steps_hov": steps_b,
            "plain": med["plain"],
            "hov": med["hov"],
            "us_per_vs_plain": 1e6 * med["plain"]["wall_s"] / steps_a,
            "us_per_vs_hov": 1e6 * med["hov"]["wall_s"] / steps_b,
            "us_per_vs_ctrl_step": 1e6 * ctrl_s / steps_b,
            "wall_ratio_rounds": [y["wall_s"] / x["wall_s"] for x, y in zip(a, b, strict=True)],
            "merges_per_site": b[0]["merges_per_site"],
            "failed_merges": b[0]["failed_merges"],
            "release_evaluations": b[0]["release_evaluations"],
            "avs_per_evaluation": b[0]["avs_per_evaluation"],
            "min_gap_m": b[0]["min_gap_m"],
            "av_updates_per_vs": b[0]["av_updates"] / steps_b,
            "us_per_av_update_ctrl_step": 1e6 * ctrl_s / max(b[0]["av_updates"], 1),
        }
        row["cost_ratio"] = row["us_per_vs_hov"] / row["us_per_vs_plain"]
        table[k] = row
        merges = row["merges_per_site"]
        print(
            f"K={k:3d}  vehicle-steps {steps_b / 1e6:6.2f} M  plain {med['plain']['wall_s']:6.2f} s "
            f"{row['us_per_vs_plain']:5.2f} us/vs  sumo-hov {med['hov']['wall_s']:6.2f} s "
            f"{row['us_per_vs_hov']:5.2f} us/vs"
            f" (ctrl.step {row['us_per_vs_ctrl_step']:5.3f} us/vs)  b/a {row['cost_ratio']:4.2f} per vs  "
            f"RSS {med['plain']['peak_rss_mb']:.0f}/{med['hov']['peak_rss_mb']:.0f} MB  merges/site "
            f"{min(merges)}-{max(merges)} (mean {statistics.mean(merges):.1f}), failed {row['failed_merges']}  "
            f"release evaluations {row['release_evaluations']} x {row['avs_per_evaluation']:.1f} AVs  "
            f"AV updates per vehicle-step {row['av_updates_per_vs']:.3f}  "
            f"ctrl.step per AV update {row['us_per_av_update_ctrl_step']:.2f} us",
            flush=True,
        )
    lo, hi = min(args.ramps), max(args.ramps)
    ctrl_growth = table[hi]["us_per_vs_ctrl_step"] / table[lo]["us_per_vs_ctrl_step"]
    cost_growth = table[hi]["cost_ratio"] / table[lo]["cost_ratio"]
    update_growth = table[hi]["us_per_av_update_ctrl_step"] / table[lo]["us_per_av_update_ctrl_step"]
    print(f"controller us/vehicle-step K={hi} / K={lo}: {ctrl_growth:.2f}")
    print(f"controller us per AV update K={hi} / K={lo}: {update_growth:.2f} (target <= 1.3)")
    print(f"cost per vehicle-step relative to plain SUMO, K={hi} / K={lo}: {cost_growth:.2f} (target <= 1.3)")
    if args.json:
        growth = {"ctrl_growth": ctrl_growth, "update_growth": update_growth, "cost_growth": cost_growth}
        Path(args.json).write_text(json.dumps({"args": vars(args), "table": table, **growth}, indent=2))


if __name__ == "__main__":
    main()
