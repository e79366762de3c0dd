"""What ``sumo-hov compare`` runs: the cases (SUMO's own merging, the paper's method on a T_v
grid), the evaluation and selection seeds, and every run's spec and id
(:mod:`sumo_hov.experiments.compare` runs them)."""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sumo_hov.experiments.baseline import METHODS
from sumo_hov.experiments.sweep import derive_seeds
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario

DEFAULT_GRID = (0.0, 1.0, 2.0, 2.5, 3.0, 4.0)
DEFAULT_SUMO = ("sumo_krauss", "sumo_acc", "sumo_cacc")
SELECT_SEED_OFFSET = 1_000_003
"""Selection seeds are derived from base_seed + this (disjoint from the evaluation seeds)."""


@dataclass(frozen=True)
class Case:
    """One compared method."""

    name: str
    kind: str
    """``sumo`` (SUMO's own merging) or ``hov`` (the paper's method)."""
    method: str = ""
    """The SUMO configuration (sumo_hov.experiments.baseline.METHODS) of a ``sumo`` case."""
    t_v: float = math.nan
    """T_v of a ``hov`` case [s]."""


@dataclass(frozen=True)
class Comparison:
    """A validated comparison: the base scenario, the cases and the seeds."""

    base: Scenario
    seeds: int
    base_seed: int = 1
    grid: tuple[float, ...] = DEFAULT_GRID
    sumo: tuple[str, ...] = DEFAULT_SUMO
    select_seeds: int = 0
    """0: the best T_v is chosen on the evaluation seeds (biased optimistically)."""
    keep_runs: bool = False
    """Keep every file of the first evaluation seed's run of each case."""
    fcd: bool = False
    """With keep_runs: SUMO's FCD of the ramp and the merge region in those runs."""
    cases: tuple[Case, ...] = field(init=False)

    def __post_init__(self) -> None:
        if isinstance(self.seeds, bool) or not isinstance(self.seeds, int) or self.seeds < 1:
            raise ConfigError(f"--seeds: expected a whole number >= 1, got {self.seeds!r}")
        if isinstance(self.base_seed, bool) or not isinstance(self.base_seed, int) or self.base_seed < 0:
            raise ConfigError(f"--base-seed: expected a whole number >= 0, got {self.base_seed!r}")
        if self.select_seeds < 0:
            raise ConfigError(f"--select-seeds: expected a whole number >= 0, got {self.select_seeds}")
        unknown = [m for m in self.sumo if m not in METHODS]
        if unknown:
            raise ConfigError(f"--sumo: unknown configuration {unknown[0]!r} (known: {', '.join(METHODS)})")
        grid = sorted({float(v) for v in (*self.grid, 0.0, self.base.model.t_v)})
        for t_v in grid:
            try:
                self.base.with_values({"model.t_v": t_v})  # validated: range, the release rule's reach
            except ConfigError as err:
                raise ConfigError(f"--tv-grid: {err}") from None
        cases = [Case(name, "sumo", method=name) for name in dict.fromkeys(self.sumo)]
        cases += [Case(f"hov_tv{t_v:g}", "hov", t_v=t_v) for t_v in grid]
        object.__setattr__(self, "grid", tuple(grid))
        object.__setattr__(self, "cases", tuple(cases))

    def seed_list(self, role: str = "evaluation") -> list[int]:
        if role == "evaluation":
            return derive_seeds(self.base_seed, self.seeds)
        chosen = derive_seeds(self.base_seed + SELECT_SEED_OFFSET, self.select_seeds + self.seeds)
        evaluation = set(self.seed_list())
        return [s for s in chosen if s not in evaluation][: self.select_seeds]

    def scenario(self, case: Case, seed: int) -> Scenario:
        values: dict[str, Any] = {"run.seed": seed}
        if case.kind == "hov":
            values["model.t_v"] = case.t_v
        return self.base.with_values(values)

    def specs(self, out: Path) -> list[dict[str, Any]]:
        """Every run: its spec for the sweep's executors (``sumo_hov.experiments.worker``)."""
        specs = []
        roles = [("evaluation", self.seed_list())]
        if self.select_seeds:
            roles.append(("selection", self.seed_list("selection")))
        for role, seeds in roles:
            for case in self.cases:
                if role == "selection" and case.kind != "hov":
                    continue
                for index, seed in enumerate(seeds):
                    scenario = self.scenario(case, seed)
                    rid = case_run_id(case, scenario)
                    keep = self.keep_runs and role == "evaluation" and index == 0
                    specs.append({
                        "scenario": scenario.to_dict(),
                        "out": str(out / "runs" / rid),
                        "keep_files": keep,
                        "compare": {"kind": case.kind, "method": case.method, "fcd": keep and self.fcd},
                        "row": {"run_id": rid, "case": case.name, "kind": case.kind, "method": case.method,
                                "t_v": case.t_v, "role": role, "seed_index": index, "seed": seed},
                    })  # fmt: skip
        return specs


def case_run_id(case: Case, scenario: Scenario) -> str:
    """A stable id of a run: the hash of its case and resolved scenario (neutral keys at their
    defaults left out, as for sweep runs, so a key added later keeps recorded runs valid)."""
    text = json.dumps({"kind": case.kind, "method": case.method, "scenario": scenario.identity()}, sort_keys=True)
    return "c" + hashlib.sha256(text.encode()).hexdigest()[:15]


def parse_list(text: str, what: str, kind: Callable[[str], Any] = float) -> tuple:
    """A comma-separated list from the command line (``0,1,2.5``); ConfigError names ``what``."""
    items = [item.strip() for item in text.split(",") if item.strip()]
    if not items:
        raise ConfigError(f"{what}: expected a comma-separated list, got {text[:60]!r}")
    try:
        values = tuple(kind(item) for item in items)
    except ValueError:
        raise ConfigError(f"{what}: {text[:60]!r} is not a comma-separated list of numbers") from None
    if kind is float and not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{what}: values must be finite, got {text[:60]!r}")
    return values
