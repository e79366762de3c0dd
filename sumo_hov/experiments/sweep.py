"""Sweep files: a base scenario, fixed values, a grid, named variants and seeds (see
:mod:`sumo_hov.experiments.batch` for the format), validated up front; every run's scenario and id."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sumo_hov.experiments.corridor_sweep import CorridorBase, carrier, check_grid, corridor_base, corridor_run_id
from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario, flatten, load_scenario, resolve_key

SWEEP_KEYS = {"figure", "base", "corridor", "seeds", "base_seed", "set", "grid", "variants", "quick", "timeout_s"}
VARIANT = "variant"
"""Column naming a run's variant in sweeps with a [variants] table."""


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: base scenario, fixed values, grid, seeds."""

    name: str
    base: Scenario
    grid: dict[str, list[Any]]
    seeds: int = 1
    base_seed: int = 1
    figure: str = ""
    fixed: dict[str, Any] = field(default_factory=dict)
    quick: dict[str, Any] = field(default_factory=dict)
    timeout_s: float = 0.0
    """Per-run time limit [s]; 0 = 20 x the expected run time, at least 10 minutes."""
    source: str = ""
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Named sets of overrides, each crossed with the grid; empty: one unnamed variant."""
    corridor: CorridorBase | None = None
    """A researcher's own corridor instead of a generated scenario (``base`` then carries only
    the model values, the seed and the duration: :mod:`sumo_hov.experiments.corridor_sweep`)."""

    def points(self) -> list[dict[str, Any]]:
        """Every combination of grid values, in file order."""
        keys = list(self.grid)
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*self.grid.values())]

    def labelled_points(self) -> list[tuple[str, dict[str, Any]]]:
        """(variant, values) of every run point: the grid crossed with the variants."""
        if not self.variants:
            return [("", point) for point in self.points()]
        return [(name, {**point, **over}) for point in self.points() for name, over in self.variants.items()]

    def table_keys(self) -> list[str]:
        """The columns that identify a point in the tables (a qualified grid key such as
        ``model.t_v`` is the column of its field, ``t_v``)."""
        return [resolve_key(key)[1] for key in self.grid] + ([VARIANT] if self.variants else [])

    def seed_list(self) -> list[int]:
        """The run seeds: derived from base_seed, the same for every point (common random numbers)."""
        return derive_seeds(self.base_seed, self.seeds)

    def with_quick(self) -> Sweep:
        """The sweep with its [quick] overrides (fewer seeds, shorter runs)."""
        quick = dict(self.quick)
        seeds = quick.pop("seeds", self.seeds)
        grid = {k: quick.pop(k) for k in list(quick) if k in self.grid}
        return dataclasses.replace(
            self, seeds=seeds, grid={**self.grid, **grid}, fixed={**self.fixed, **quick}, quick={}
        )

    def runs(self) -> list[RunSpec]:
        """Every (point, seed) run, with its resolved scenario and stable id."""
        out = []
        base = self.base.with_values(self.fixed)
        for p_index, (variant, point) in enumerate(self.labelled_points()):
            for s_index, seed in enumerate(self.seed_list()):
                scenario = base.with_values({**point, "run.seed": seed})
                rid = run_id(scenario) if self.corridor is None else corridor_run_id(self.corridor, scenario)
                out.append(RunSpec(rid, p_index, s_index, seed, point, scenario, variant, self.corridor))
        return out


@dataclass(frozen=True)
class RunSpec:
    run_id: str
    point: int
    seed_index: int
    seed: int
    values: dict[str, Any]
    scenario: Scenario
    variant: str = ""
    corridor: CorridorBase | None = None


def derive_seeds(base_seed: int, n: int) -> list[int]:
    """n run seeds derived deterministically from base_seed (31-bit, distinct)."""
    state = np.random.SeedSequence(base_seed).generate_state(n + 8, dtype=np.uint32) >> 1
    seeds = list(dict.fromkeys(int(s) for s in state))[:n]
    return seeds


def run_id(scenario: Scenario) -> str:
    """A stable id of a run: the hash of its resolved scenario (neutral keys at their defaults
    left out, so the ids of runs recorded before such a key existed stay valid)."""
    text = json.dumps(scenario.identity(), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def show(value: Any, limit: int = 60) -> str:
    """A value for an error message, cut to ``limit`` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_seed(key: str) -> bool:
    try:
        return resolve_key(key) == ("run", "seed")
    except ConfigError:
        return False


def _resolved(key: str, where: str) -> tuple[str, str]:
    """``resolve_key``, its error prefixed with where the key stands (``FILE: grid``)."""
    try:
        return resolve_key(key)
    except ConfigError as err:
        raise ConfigError(f"{where}.{err}") from None


def _check_grid(grid: Any, where: str) -> dict[str, list[Any]]:
    if not isinstance(grid, dict) or not grid:
        raise ConfigError(f"{where}: [grid] must be a table with at least one key")
    seen: dict[tuple[str, str], str] = {}
    for key, values in grid.items():
        resolved = _resolved(key, f"{where}: grid")
        if resolved in seen:
            raise ConfigError(f"{where}: grid.{key}: the same key as grid.{seen[resolved]}")
        seen[resolved] = key
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}: grid.{key}: expected a non-empty list of values")
    return grid


def _check_variants(variants: Any, grid: dict[str, list[Any]], where: str) -> dict[str, dict[str, Any]]:
    if not isinstance(variants, dict) or not all(isinstance(v, dict) for v in variants.values()):
        raise ConfigError(f"{where}: [variants] must be a table of tables (name = {{ key = value }})")
    grid_keys = {resolve_key(k) for k in grid}
    for name, over in variants.items():
        for key in over:
            if _resolved(key, f"{where}: variants.{name}") in grid_keys:
                raise ConfigError(f"{where}: variants.{name}.{key}: also a grid key")
    return variants


def _check_distinct(runs: list[RunSpec]) -> None:
    """Two points of a sweep must not be the same scenario (they would share a run folder)."""
    seen: dict[str, RunSpec] = {}
    for run in runs:
        other = seen.setdefault(run.run_id, run)
        if other is not run:

            def label(r: RunSpec) -> str:
                values = ", ".join(f"{k} = {show(v)}" for k, v in r.values.items())
                return values + (f" ({r.variant})" if r.variant else "")

            raise ConfigError(f"points {label(other)} and {label(run)} are the same scenario")


def load_sweep(path: str | Path) -> Sweep:
    """Load and validate a sweep file; every run's scenario is validated up front."""
    path = Path(path)
    source, data = _read(path)
    unknown = set(data) - SWEEP_KEYS
    if unknown:
        raise ConfigError(
            f"{path}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(SWEEP_KEYS))})"
        )
    corridor = None
    if "corridor" in data:
        if "base" in data:
            raise ConfigError(f"{path}: base and corridor: a sweep runs a scenario or a corridor, not both")
        corridor = corridor_base(data["corridor"], path)
    base = _base(data.get("base", "default"), path) if corridor is None else carrier(corridor)
    seeds, base_seed, timeout = _counts(data, path)
    fixed, quick = (_table(data, name, path) for name in ("set", "quick"))
    grid = data.get("grid")
    grid = _check_grid(flatten(grid) if isinstance(grid, dict) else grid, str(path))
    variants = data.get("variants", {})
    if isinstance(variants, dict):
        variants = {name: flatten(v) if isinstance(v, dict) else v for name, v in variants.items()}
    variants = _check_variants(variants, grid, str(path))
    _check_no_seed(
        path, {"set": fixed, "quick": quick, "grid": grid, **{f"variants.{n}": v for n, v in variants.items()}}
    )
    if corridor is not None:
        check_grid(grid, fixed, str(path))
    figure = str(data.get("figure", ""))
    sweep = Sweep(path.stem, base, grid, seeds, base_seed, figure, fixed, quick, float(timeout), source, variants,
                  corridor)  # fmt: skip
    try:
        runs = sweep.runs()  # validates every combination
        _check_distinct(runs)
        if quick:
            quick_values = {k: v for k, v in quick.items() if k != "seeds" and k not in sweep.grid}
            sweep.base.with_values({**fixed, **quick_values})
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None
    return sweep


def _read(path: Path) -> tuple[str, dict[str, Any]]:
    """The sweep file's text and its TOML."""
    try:
        source = path.read_text(encoding="utf-8")
        return source, tomllib.loads(source)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: invalid TOML: {err}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not UTF-8 text, not a sweep file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, not a sweep file") from None
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None


def _base(name: Any, path: Path) -> Scenario:
    """The base scenario: a scenario file beside the sweep file, or "default" (the embedded one)."""
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f'{path}: base: expected a scenario file name or "default", got {show(name)}')
    try:
        return Scenario() if name == "default" else load_scenario(path.parent / name)
    except ConfigError as err:
        raise ConfigError(f"{path}: base: {err}") from None


def _counts(data: dict[str, Any], path: Path) -> tuple[int, int, float]:
    """``seeds`` (>= 1), ``base_seed`` (>= 0) and ``timeout_s`` (finite, >= 0; 0: automatic)."""
    seeds, base_seed = data.get("seeds", 1), data.get("base_seed", 1)
    for key, value in (("seeds", seeds), ("base_seed", base_seed)):
        if not isinstance(value, int) or isinstance(value, bool) or value < (1 if key == "seeds" else 0):
            lowest = 1 if key == "seeds" else 0
            raise ConfigError(f"{path}: {key}: expected a whole number >= {lowest}, got {show(value)}")
    timeout = data.get("timeout_s", 0.0)
    if not isinstance(timeout, int | float) or isinstance(timeout, bool) or not math.isfinite(timeout) or timeout < 0:
        raise ConfigError(f"{path}: timeout_s: expected a finite number of seconds >= 0 (0: automatic), got "
                          f"{show(timeout)}")  # fmt: skip
    return seeds, base_seed, timeout


def _table(data: dict[str, Any], name: str, path: Path) -> dict[str, Any]:
    """The table ``[name]`` (``set`` or ``quick``), flattened to qualified keys."""
    table = data.get(name, {})
    if not isinstance(table, dict):
        raise ConfigError(f"{path}: [{name}] must be a table")
    return flatten(table)


def _check_no_seed(path: Path, tables: dict[str, dict[str, Any]]) -> None:
    """A run's seed is derived from ``seeds`` and ``base_seed``: no table may set or sweep it."""
    for where, table in tables.items():
        for key in table:
            if key != "seeds" and _is_seed(key):
                raise ConfigError(
                    f"{path}: {where}.{key}: the runs' seeds come from `seeds` and `base_seed` (each point runs "
                    "`seeds` seeds derived from `base_seed`); a seed cannot be set or swept"
                )
