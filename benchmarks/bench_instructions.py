"""Instructions per step of ``ctrl.step`` and of SUMO's step, counted by callgrind (load-independent).

    python benchmarks/bench_instructions.py [--scenario FILE] [--seed 2024] [--long 300] [--short 10]

The scenario's files are prepared once (for ``--duration`` simulated seconds, so that both runs
see the same demand); then one process per run length steps them under the controller inside
``valgrind --tool=callgrind``. ``ctrl.step`` is called through a ctypes callback, so its
inclusive cost is that of ctypes' ``_CallPythonObject`` (libsumo's calls made from it included);
SUMO's step is ``libsumo::Simulation::step``'s. The long run minus the short run, divided by the
steps between them, gives each per step: start-up cancels. Each run prints the controller's
sums, which must agree with a run outside valgrind. Slow (about a minute per 100 s simulated);
wall-clock load on the machine does not change the counts.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from sumo_hov.experiments import runner
from sumo_hov.scenario.config import load_scenario

PAPER = Path(__file__).resolve().parents[1] / "sumo_hov" / "scenarios" / "paper_lplat5_nplat6.toml"

CHILD = """
import ctypes, sys
from sumo_hov.experiments import runner
from sumo_hov.scenario.config import load_scenario
from sumo_hov.scenario.network import NetworkSpec
from sumo_hov.sumo.session import Session
scenario = load_scenario(sys.argv[1]).with_values({"duration": float(sys.argv[2]), "seed": int(sys.argv[3])})
with Session(["-c", sys.argv[4]], backend="libsumo") as session:
    ctrl = runner.controller(scenario, session, runner.merge_site(NetworkSpec(scenario.geometry)))
    call = ctypes.CFUNCTYPE(None)(ctrl.step)  # its inclusive cost: ctypes' _CallPythonObject
    step = session.step
    for _ in range(int(sys.argv[5])):
        step()
        call()
    s = ctrl.stats
    print("sums", ctrl.updates, ctrl.merges, repr(s.acc_sq), repr(s.dec_sq), repr(s.min_gap))
"""

SYMBOLS = {"ctrl.step": "callbacks.c:_CallPythonObject ", "SUMO's step": ":libsumo::Simulation::step("}


def counts(cmd: list[str], out: Path) -> tuple[dict[str, int], str]:
    """The inclusive instructions of each of SYMBOLS in one process under callgrind, and its output."""
    run = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", *cmd], check=True,
                         capture_output=True, text=True)  # fmt: skip
    text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(out)],
                          capture_output=True, text=True, check=True).stdout  # fmt: skip
    found = {}
    for line in text.splitlines():
        for name, symbol in SYMBOLS.items():
            if name not in found and symbol in line:
                found[name] = int(line.split()[0].replace(",", ""))
        if "PROGRAM TOTALS" in line:
            found["whole process"] = int(line.split()[0].replace(",", ""))
    return found, run.stdout.strip()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default=str(PAPER), help="scenario TOML")
    parser.add_argument("--duration", type=float, default=5000.0, help="simulated seconds the files are made for")
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--long", type=float, default=300.0, help="simulated seconds of the long run")
    parser.add_argument("--short", type=float, default=10.0, help="simulated seconds of the short run")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario).with_values({"duration": args.duration, "seed": args.seed})
    dt = scenario.run.step_length
    with tempfile.TemporaryDirectory() as tmp:
        _, cfg = runner.prepare(scenario, Path(tmp) / "run")
        runs = {}
        for label, seconds in (("short", args.short), ("long", args.long)):
            cmd = [sys.executable, "-c", CHILD, args.scenario, str(args.duration), str(args.seed), str(cfg),
                   str(round(seconds / dt))]  # fmt: skip
            runs[label], printed = counts(cmd, Path(tmp) / f"cg.{label}")
            print(f"{label} ({seconds:g} s): {printed}")
    steps = round((args.long - args.short) / dt)
    print(f"instructions per step, {args.long:g} s minus {args.short:g} s ({steps} steps):")
    for name in (*SYMBOLS, "whole process"):
        print(f"  {name:14s} {(runs['long'][name] - runs['short'][name]) / steps:12,.0f}")


if __name__ == "__main__":
    main()
