"""What ``run --fcd`` costs: wall time with and without, the sizes of the files, and ``show``.

    python benchmarks/bench_fcd.py [--duration 5000] [--rounds 3] [--seed 1] [--show] [--parts]

Each run is ``sumo-hov run --duration D --seed S --out DIR [--fcd] --json`` in a fresh child
process (the whole command: network, SUMO, controller, metrics, files), timed from outside
(wall time), with the run's own ``cpu_time_s`` (the process's CPU time from the network to
the metrics, libsumo included, which a busy shared machine disturbs less than wall time);
the runs alternate without and with ``--fcd`` for ``--rounds`` rounds, so that a slow spell
of a shared machine slows both alike. Prints the median and the range of each, the ratio of
the medians and of each round, the sizes of fcd.parquet, trace.parquet and queue.parquet,
and (``--show``) the wall time of ``sumo-hov show`` on the last folder. The results of the
two must be identical (checked: every metric but the timings).

``--parts`` instead times the parts in-process, in interleaved rounds of one child process
per case: the CPU time of ``runner.simulate`` with neither, SUMO's FCD options only (at the
default 1 s period, at 10 s, without the edge filter) or the controller's trace only, and the
CPU time of writing the trace.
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
PARTS = ("neither", "fcd", "fcd_10s", "fcd_unfiltered", "trace")
CHILD = """
import json, sys, time
from pathlib import Path
from sumo_hov.experiments import runner
from sumo_hov.scenario.config import Scenario
from sumo_hov.scenario.network import merge_site
from sumo_hov.analysis.trajectory_files import fcd_options
case, out, duration, seed = sys.argv[1], Path(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
scenario = Scenario().with_values({"duration": duration, "seed": seed})
spec, cfg = runner.prepare(scenario, out)
extra = fcd_options(out, [merge_site(spec)]) if case.startswith("fcd") else []
if case == "fcd_10s":
    extra[extra.index("--device.fcd.period") + 1] = "10"
if case == "fcd_unfiltered":
    i = extra.index("--fcd-output.filter-edges.input-file")
    del extra[i : i + 2]
start = time.process_time()
runner.simulate(scenario, spec, cfg, "libsumo", extra_args=extra)
print(json.dumps({"simulate_cpu_s": time.process_time() - start, "write_cpu_s": 0.0}))
"""
TRACE_CHILD = """
import json, sys, time
from pathlib import Path
import sumo_hov.control.controller as controller
from sumo_hov.experiments import runner
from sumo_hov.scenario.config import Scenario
from sumo_hov.analysis.trajectory_files import queue_kinds, write_trace
out, duration, seed = Path(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
scenario = Scenario().with_values({"duration": duration, "seed": seed})
spec, cfg = runner.prepare(scenario, out)
start_ctrl = controller.HovController.__init__
def recording(self, *args, **kwargs):  # the controller records, SUMO writes no FCD
    start_ctrl(self, *args, **kwargs)
    self.record_trajectories()
controller.HovController.__init__ = recording
start = time.process_time()
ctrl = runner.simulate(scenario, spec, cfg, "libsumo")
simulated = time.process_time()
write_trace(out, ctrl.trace, [logic.site for logic in ctrl.sites], scenario.run.step_length, scenario.model,
            queue_kinds(ctrl))
print(json.dumps({"simulate_cpu_s": simulated - start, "write_cpu_s": time.process_time() - simulated}))
"""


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


def parts(duration: float, seed: int, rounds: int) -> None:
    """Median CPU time of each part over interleaved rounds (module doc)."""
    cpu: dict[str, list[float]] = {case: [] for case in PARTS}
    write: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(rounds):
            for case in PARTS:
                out = str(Path(tmp) / f"{case}-{k}")
                code, args = (TRACE_CHILD, [out]) if case == "trace" else (CHILD, [case, out])
                proc = subprocess.run([sys.executable, "-c", code, *args, f"{duration:g}", str(seed)],
                                      capture_output=True, text=True, check=True)  # fmt: skip
                timing = json.loads(proc.stdout.strip().splitlines()[-1])
                cpu[case].append(timing["simulate_cpu_s"])
                if case == "trace":
                    write.append(timing["write_cpu_s"])
            print(f"round {k}: " + ", ".join(f"{c} {cpu[c][-1]:.2f} s" for c in PARTS), flush=True)
    base = statistics.median(cpu["neither"])
    for case in PARTS:
        med = statistics.median(cpu[case])
        print(f"{case:15s} simulate CPU median {med:.2f} s ({med - base:+.2f} s; range {min(cpu[case]):.2f} "
              f"to {max(cpu[case]):.2f} s)")  # fmt: skip
    print(f"writing the trace: CPU median {statistics.median(write):.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=5000.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--show", action="store_true", help="also time sumo-hov show on the last --fcd folder")
    parser.add_argument("--parts", action="store_true", help="time SUMO's FCD and the trace apart, in-process")
    args = parser.parse_args()
    if args.parts:
        parts(args.duration, args.seed, args.rounds)
        return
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
