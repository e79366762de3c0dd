"""How fast SUMO itself runs in each build, on the same files with no controller.

    python benchmarks/bench_sumo_build.py [--duration 5000] [--repeat 3] [--callgrind]

The scenario's generated files (default scenario, AVs on SUMO's ACC as in
``bench_controller.py``'s case (a); no controller, so no ramp vehicles) are run, in
``--repeat`` interleaved rounds, by
  (1) the ``sumo`` binary of the eclipse-sumo wheel;
  (2) a C++ program calling ``libsumo::Simulation::step`` of the eclipse-sumo wheel's
      ``libsumocpp.so`` (built here with the wheel's headers; needs g++);
  (3) Python stepping the libsumo wheel's ``_libsumo.so`` (what sumo-hov uses).
Each is a whole fresh process (start-up included); wall time and CPU time come from
``os.wait4``. If (2) is as slow as (3), the difference to (1) is SUMO's shared-library
build, not Python. ``--callgrind`` also counts the instructions of SUMO's steps under
valgrind for (1) and (3) over the first 500 s (load-independent; slow: about 2 minutes).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sumo_hov.experiments.runner import ROUTES, prepare
from sumo_hov.scenario.config import Scenario
from sumo_hov.scenario.demand import platoon_schedule, streams, write_routes
from sumo_hov.scenario.network import NetworkSpec

CPP = r"""
#include <libsumo/libsumo.h>
#include <cstdlib>
int main(int argc, char** argv) {
    std::vector<std::string> args = {"sumo", "-c", argv[1]};
    libsumo::Simulation::start(args);
    for (int i = 0, n = std::atoi(argv[2]); i < n; ++i) libsumo::Simulation::step();
    libsumo::Simulation::close();
}
"""

PY = """
import sys
import libsumo
libsumo.start(["sumo", "-c", sys.argv[1]])
for _ in range(int(sys.argv[2])):
    libsumo.simulationStep()
libsumo.close()
"""


def sumo_home() -> Path:
    """The eclipse-sumo wheel's SUMO_HOME (its bin/sumo is the binary itself, not a shim)."""
    import sumo

    return Path(sumo.SUMO_HOME)


def build_cpp(folder: Path) -> Path | None:
    """The C++ stepper against the eclipse-sumo wheel's libsumocpp.so (None without g++)."""
    home, gxx = sumo_home(), shutil.which("g++")
    lib = home / "lib64"
    if gxx is None or not (lib / "libsumocpp.so").exists():
        return None
    src, exe = folder / "step.cpp", folder / "step"
    src.write_text(CPP)
    cmd = [gxx, "-O2", "-std=c++17", f"-I{home / 'include'}", str(src), f"-L{lib}", "-lsumocpp",
           f"-Wl,-rpath,{lib}", "-o", str(exe)]  # fmt: skip
    subprocess.run(cmd, check=True)
    return exe


def timed(cmd: list[str]) -> tuple[float, float]:
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if status != 0:
        raise RuntimeError(f"{cmd[0]} failed: {proc.stderr.read().decode()[-2000:]}")
    proc.stderr.close()
    return wall, usage.ru_utime + usage.ru_stime


def step_instructions(cmd: list[str], out: Path, symbol: str | None) -> int:
    """Instructions of a whole process under callgrind, or of ``symbol`` (inclusive) in it."""
    subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *cmd], check=True,
                   capture_output=True)  # fmt: skip
    text = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(out)], capture_output=True, text=True).stdout
    for line in text.splitlines():
        if (symbol is None and "PROGRAM TOTALS" in line) or (symbol is not None and symbol in line):
            return int(line.split()[0].replace(",", ""))
    raise RuntimeError(f"{symbol or 'PROGRAM TOTALS'} not in the callgrind output of {cmd[0]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=5000.0, help="simulated seconds")
    parser.add_argument("--repeat", type=int, default=3, help="rounds")
    parser.add_argument("--callgrind", action="store_true", help="also count instructions (valgrind)")
    args = parser.parse_args()
    scenario = Scenario().with_values({"duration": args.duration})
    steps = round(args.duration / scenario.run.step_length)
    os.environ.setdefault("SUMO_HOME", str(sumo_home()))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        prepare(scenario, folder)
        rng = streams(scenario.run.seed)["mainline"]
        sched = platoon_schedule(scenario.run.duration, scenario.demand, scenario.model, rng)
        write_routes(folder / ROUTES, scenario, NetworkSpec(scenario.geometry), sched, av_model="ACC")
        cfg = str(folder / "hov.sumocfg")
        binary = str(sumo_home() / "bin" / "sumo")
        cases = {"1_sumo_binary": [binary, "-c", cfg]}
        exe = build_cpp(folder)
        if exe is not None:
            cases["2_cpp_libsumocpp"] = [str(exe), cfg, str(steps)]
        else:
            print("no g++ or no libsumocpp.so: case (2) left out")
        cases["3_python_libsumo"] = [sys.executable, "-c", PY, cfg, str(steps)]
        runs: dict[str, list[tuple[float, float]]] = {name: [] for name in cases}
        for _ in range(args.repeat):
            for name, cmd in cases.items():
                runs[name].append(timed(cmd))
        ref = statistics.median(w for w, _ in runs["1_sumo_binary"])
        print(f"duration {args.duration:g} s, {steps} steps, median of {args.repeat} rounds")
        for name, rows in runs.items():
            wall, cpu = statistics.median(w for w, _ in rows), statistics.median(c for _, c in rows)
            per_round = [w / b for (w, _), (b, _) in zip(rows, runs["1_sumo_binary"], strict=True)]
            print(f"{name:18s} wall {wall:7.2f} s  cpu {cpu:7.2f} s  / binary {wall / ref:4.2f} "
                  f"(rounds {min(per_round):.2f}-{max(per_round):.2f})")  # fmt: skip
        if args.callgrind:
            short = round(500.0 / scenario.run.step_length)
            whole = step_instructions([binary, "-c", cfg, "--end", "500"], folder / "cg.bin", None)
            load = step_instructions([binary, "-c", cfg, "--end", "1"], folder / "cg.bin0", None)
            py_cmd = [sys.executable, "-c", PY, cfg, str(short)]
            py = step_instructions(py_cmd, folder / "cg.py", "MSNet::simulationStep")
            print(f"instructions of 500 s of steps: binary {whole - load:,} (whole run minus a 1 s run), "
                  f"libsumo {py:,} (MSNet::simulationStep): ratio {py / (whole - load):.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
