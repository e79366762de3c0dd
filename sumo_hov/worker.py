"""One sweep run in its own process: ``python -m sumo_hov.worker SPEC.json ROW.json``.

Reads the run spec written by :mod:`sumo_hov.batch`, runs the scenario, and writes the
row (metrics, or the error of a failed run) atomically to ROW.json. An interrupted run
(Ctrl-C, SIGKILL) writes no row, so a restarted sweep runs it again.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from sumo_hov.batch import BULKY, failed_row, make_row
from sumo_hov.config import scenario_from_mapping
from sumo_hov.files import write_text_atomic
from sumo_hov.runner import run_scenario


def main(spec_path: str, row_path: str) -> None:
    spec = json.loads(Path(spec_path).read_text(encoding="utf-8"))
    started = time.perf_counter()
    try:
        if "compare" in spec:  # a case of `sumo-hov compare` (its own metrics, sumo_hov.compare)
            from sumo_hov.compare import run_case

            write_text_atomic(Path(row_path), json.dumps(run_case(spec)))
            return
        out = Path(spec["out"])
        result = run_scenario(scenario_from_mapping(spec["scenario"]), out)
        row = make_row(spec, result)
        if not spec.get("keep_files"):
            for name in BULKY:
                (out / name).unlink(missing_ok=True)
    except Exception as err:  # noqa: BLE001 - any failure of a run is recorded, the sweep goes on
        row = failed_row(spec, f"{type(err).__name__}: {err}", time.perf_counter() - started)
    write_text_atomic(Path(row_path), json.dumps(row))


if __name__ == "__main__":
    main(*sys.argv[1:3])
