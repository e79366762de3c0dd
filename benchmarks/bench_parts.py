"""Where one run's time goes: SUMO's step, the controller's phases, the rest.

    python benchmarks/bench_parts.py [--scenario FILE] [--duration 5000] [--seed 2024]

Runs one scenario in this process (default: the paper's Fig. 3 setting at T_v = 2.5 s) and
times, with ``time.perf_counter`` (0.2 µs a reading here; the CPU clock costs 0.9 µs), SUMO's
step and each phase of
``HovController.step``: registering departures and arrivals, reading the line-up and m,
the sites' decisions, and the commands (the ACC loop, then the ramp vehicle's speed).
Each timed function is wrapped, which adds about 0.5 µs per call, so the phases add up to
a little more than ``ctrl.step`` unwrapped; compare phases, not totals, across versions. Run
it on a quiet machine: the clock is wall time.
The same folder is then run without wrappers through libsumo alone (no controller), which
gives SUMO's step on the uncontrolled files (no ramp vehicles) for comparison.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sumo_hov.control import acc_loop, controller
from sumo_hov.control import site_logic as site
from sumo_hov.experiments import runner
from sumo_hov.scenario.config import load_scenario
from sumo_hov.sumo import session as sim

PAPER = Path(__file__).resolve().parents[1] / "sumo_hov" / "scenarios" / "paper_lplat5_nplat6.toml"

PHASES = [
    (sim.Session, "step", "SUMO's step"),
    (controller.HovController, "step", "ctrl.step, all of it"),
    (controller.HovController, "_register", "  departures, arrivals"),
    (controller.HovController, "_read", "  line-up and m"),
    (site.SiteLogic, "read_m", "    of it: m"),
    (site.SiteLogic, "decide", "  the sites' decisions"),
    (controller.HovController, "_command", "  commands"),
    (acc_loop.AccLoop, "run", "    of them: the ACC loop"),
    (site.SiteLogic, "command", "    of them: m's speed"),
]

UNCONTROLLED = """
import sys, time
import libsumo
libsumo.start(["sumo", "-c", sys.argv[1], "--tripinfo-output", sys.argv[3], "--collision-output", sys.argv[4]])
clock, total = time.perf_counter, 0.0
for _ in range(int(sys.argv[2])):
    t0 = clock()
    libsumo.simulationStep()
    total += clock() - t0
libsumo.close()
print(total)
"""


def wrap(cls, name: str, sums: dict[str, list[float]], label: str) -> None:
    inner = getattr(cls, name)
    cell = sums.setdefault(label, [0.0, 0])
    clock = time.perf_counter

    def timed(*args, **kwargs):
        t0 = clock()
        try:
            return inner(*args, **kwargs)
        finally:
            cell[0] += clock() - t0
            cell[1] += 1

    setattr(cls, name, timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(PAPER), help="scenario TOML")
    parser.add_argument("--duration", type=float, default=5000.0, help="simulated seconds")
    parser.add_argument("--seed", type=int, default=2024)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario).with_values({"duration": args.duration, "seed": args.seed})
    steps = round(args.duration / scenario.run.step_length)
    sums: dict[str, list[float]] = {}
    for cls, name, label in PHASES:
        wrap(cls, name, sums, label)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "run"
        spec, cfg = runner.prepare(scenario, folder)
        t0 = time.perf_counter()
        ctrl = runner.simulate(scenario, spec, cfg, scenario.run.backend)
        total = time.perf_counter() - t0
        plain = subprocess.run([sys.executable, "-c", UNCONTROLLED, str(cfg), str(steps), str(Path(tmp) / "ti.xml"),
                                str(Path(tmp) / "col.xml")], check=True, capture_output=True, text=True)  # fmt: skip
        uncontrolled = float(plain.stdout.strip().splitlines()[-1])
    print(f"{args.duration:g} s, {steps} steps, seed {args.seed}: simulate {total:.2f} s, "
          f"{ctrl.updates / steps:.2f} AV updates per step, {ctrl.merges} merges")  # fmt: skip
    print(f"{'part':30s} {'s':>8s} {'us/step':>8s} {'calls':>8s}")
    for _, _, label in PHASES:
        seconds, calls = sums[label]
        print(f"{label:30s} {seconds:8.2f} {1e6 * seconds / steps:8.1f} {calls:8d}")
    sumo_s = sums["SUMO's step"][0]
    rest = total - sumo_s - sums["ctrl.step, all of it"][0]
    print(f"{'the loop and the rest':30s} {rest:8.2f} {1e6 * rest / steps:8.1f}")
    print(f"{'SUMO step, no controller':30s} {uncontrolled:8.2f} {1e6 * uncontrolled / steps:8.1f}"
          f"   (controlled / uncontrolled {sumo_s / uncontrolled:.2f})")  # fmt: skip


if __name__ == "__main__":
    main()
