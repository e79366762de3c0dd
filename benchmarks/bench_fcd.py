"""What ``run --fcd`` costs: wall time with and without, the sizes of the files, and ``show``.

    python benchmarks/bench_fcd.py [--duration 5000] [--rounds 3] [--seed 1] [--show]

Each run is ``sumo-hov run --duration D --seed S --out DIR [--fcd] --json`` in a fresh child
process (the whole command: network, SUMO, controller, metrics, files), timed from outside
(wall time), with the run's own ``cpu_time_s`` (the process's CPU time from the network to
the metrics, libsumo included, which a busy shared machine disturbs less than wall time);
the runs alternate without and with ``--fcd`` for ``--rounds`` rounds, so that a slow spell
of a shared machine slows both alike. Prints the median and the range of each, the ratio of
the medians and of each round, the sizes of fcd.parquet, trace.parquet and queue.parquet,
and (``--show``) the wall time of ``sumo-hov show`` on the last folder. The results of the
two must be identical (checked: every metric but the timings).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sumo_hov.files import RunFolder

VOLATILE = {"wall_time_s", "cpu_time_s"}


def run(out: Path, duration: float, seed: int, fcd: bool) -> tuple[float, float, dict]:
    """(wall time, CPU time, result) of one ``sumo-hov run`` in a child process."""
    cmd = [sys.executable, "-m", "sumo_hov", "run", "--duration", f"{duration:g}", "--seed", str(seed),
           "--out", str(out), "--json"] + (["--fcd"] if fcd else [])  # fmt: skip
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if proc.returncode:
        raise SystemExit(f"sumo-hov run failed: {proc.stderr[-2000:]}")
    result = json.loads(proc.stdout)
    return wall, result["cpu_time_s"], result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=5000.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--show", action="store_true", help="also time sumo-hov show on the last --fcd folder")
    args = parser.parse_args()
    walls: dict[bool, list[float]] = {False: [], True: []}
    cpus: dict[bool, list[float]] = {False: [], True: []}
    with tempfile.TemporaryDirectory() as tmp:
        last = None
        for k in range(args.rounds):
            results = {}
            for fcd in (False, True):
                out = Path(tmp) / f"r{k}-{'fcd' if fcd else 'plain'}"
                wall, cpu, results[fcd] = run(out, args.duration, args.seed, fcd)
                walls[fcd].append(wall)
                cpus[fcd].append(cpu)
                last = out if fcd else last
            a, b = ({k: v for k, v in r.items() if k not in VOLATILE} for r in (results[False], results[True]))
            if a != b:
                raise SystemExit(f"round {k}: the results with --fcd differ from those without")
            print(f"round {k}: wall {walls[False][-1]:.2f} s without, {walls[True][-1]:.2f} s with --fcd "
                  f"(ratio {walls[True][-1] / walls[False][-1]:.3f}); CPU {cpus[False][-1]:.2f} s, "
                  f"{cpus[True][-1]:.2f} s (ratio {cpus[True][-1] / cpus[False][-1]:.3f})", flush=True)  # fmt: skip
        for name, series in (("wall", walls), ("CPU", cpus)):
            for fcd in (False, True):
                w = series[fcd]
                print(f"{name} {'with --fcd' if fcd else 'without   '}: median {statistics.median(w):.2f} s "
                      f"(range {min(w):.2f} to {max(w):.2f} s, {len(w)} runs)")  # fmt: skip
            ratio = statistics.median(series[True]) / statistics.median(series[False])
            print(f"{name}: ratio of the medians {ratio:.3f}")
        folder = RunFolder(last)
        for name in (folder.FCD, folder.TRACE, folder.QUEUE, folder.SITES):
            print(f"{name}: {(folder / name).stat().st_size / 1e6:.2f} MB")
        if args.show:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "sumo_hov", "show", str(last)], check=True, capture_output=True)
            print(f"sumo-hov show: {time.perf_counter() - start:.1f} s")
            for path in sorted((last / "pictures").iterdir()):
                print(f"  {path.name}: {path.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
