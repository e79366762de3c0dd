"""``sumo-hov optimise``: the search of :mod:`sumo_hov.experiments.search` on SUMO, each ask a
sweep into one folder (restartable: a run already there is reused), optionally at every
combination of ``--over`` values (a design chart, :mod:`sumo_hov.experiments.design_chart`)."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sumo_hov.analysis.tables import ROWS
from sumo_hov.experiments.batch import run_sweep
from sumo_hov.experiments.design_chart import write, write_chart
from sumo_hov.experiments.search import Evaluate, SearchError, SearchResult, frame, markdown, search, summary_line
from sumo_hov.experiments.sweep import Sweep
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario, parse_assignment, resolve_key

__all__ = [
    "SearchError", "SearchResult", "combo_name", "frame", "markdown", "numeric_key", "over_combinations", "search",
    "summary_line", "sweep_evaluator", "write", "write_chart",
]  # fmt: skip


def numeric_key(scenario: Scenario, key: str) -> tuple[str, bool]:
    """The qualified key of a numeric scenario parameter, and whether it is an integer."""
    section, name = resolve_key(key)
    if name == "seed":
        raise ConfigError(f"--param {key}: the seed is not a parameter to optimise (seeds are the replicates)")
    value = getattr(getattr(scenario, section), name)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"--param {key}: not a numeric key ({type(value).__name__}); see sumo-hov keys")
    return f"{section}.{name}", isinstance(value, int)


def sweep_evaluator(
    scenario: Scenario, key: str, metric: str, out: Path, base_seed: int, run_sweep_kwargs: dict[str, Any],
    log: Callable[[str], None] = print,
) -> Evaluate:  # fmt: skip
    """An :data:`Evaluate` that runs each ask as a sweep (grid over ``key``, the sweep's shared
    seeds) into ``out``: a run already there is reused, so the search is restartable and a
    candidate asked for more seeds runs only the new ones. A failed run's value is NaN."""
    out = Path(out)

    def evaluate(need: dict[float, int]) -> dict[float, list[float]]:
        got: dict[float, list[float]] = {}
        for n in sorted(set(need.values())):
            xs = sorted(x for x, k in need.items() if k == n)
            grid_values = [int(x) if float(x).is_integer() and isinstance(_field(scenario, key), int) else x
                           for x in xs]  # fmt: skip
            sweep = Sweep(
                name=f"optimise-{key}", base=scenario, grid={key: grid_values}, seeds=n, base_seed=base_seed,
                source=f"# written by sumo-hov optimise\nbase_seed = {base_seed}\nseeds = {n}\n[grid]\n"
                       f"{key.split('.', 1)[1]} = {grid_values!r}\n",
            )  # fmt: skip
            counts = run_sweep(sweep, out, progress=False, **run_sweep_kwargs)
            log(f"  {key} = {', '.join(f'{x:g}' for x in xs)}: {n} seeds ({counts['ran']} run now, "
                f"{counts['kept']} kept, {counts['failed']} failed)")  # fmt: skip
            for run in sweep.runs():
                path = out / ROWS / f"{run.run_id}.json"
                row = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}
                value = row.get(metric) if row.get("status") == "done" else None
                x = xs[grid_values.index(run.values[key])]
                got.setdefault(x, [math.nan] * n)[run.seed_index] = math.nan if value is None else float(value)
        return got

    return evaluate


def _field(scenario: Scenario, key: str) -> Any:
    section, name = key.split(".", 1)
    return getattr(getattr(scenario, section), name)


def over_combinations(items: list[str]) -> list[dict[str, Any]]:
    """``["v_max=33,38", "l_plat=3,5"]`` -> every combination as {qualified key: value};
    ``[{}]`` without any."""
    axes = []
    for item in items:
        key, _, text = item.partition("=")
        if not text:
            raise ConfigError(f"--over {item[:60]!r}: expected KEY=V1,V2,...")
        section, name = resolve_key(key.strip())
        values = [parse_assignment(f"{section}.{name}={v.strip()}")[1] for v in text.split(",") if v.strip()]
        if not values or len(set(map(repr, values))) != len(values):
            raise ConfigError(f"--over {item[:60]!r}: expected distinct values V1,V2,...")
        if any(f"{section}.{name}" == a[0] for a in axes):
            raise ConfigError(f"--over: {section}.{name} given twice")
        axes.append((f"{section}.{name}", values))
    return [dict(zip([a[0] for a in axes], combo, strict=True)) for combo in itertools.product(*[a[1] for a in axes])]


def combo_name(combo: dict[str, Any]) -> str:
    """A folder name for one combination: ``v_max=33_l_plat=3``."""
    return "_".join(f"{k.split('.', 1)[1]}={v:.12g}" if isinstance(v, float) else f"{k.split('.', 1)[1]}={v}"
                    for k, v in combo.items())  # fmt: skip
