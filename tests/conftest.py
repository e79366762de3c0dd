"""Shared fixtures: short SUMO runs reused by several integration tests."""

from pathlib import Path

import pytest

from sumo_hov.config import Scenario
from sumo_hov.runner import run_scenario

SHORT = 600.0  # [s] long enough for ~30 merges of the default scenario

REQUIRED_KEYS = (
    "t_ave_s", "a_tot", "d_tot", "merge_rate_per_s", "merges", "failed_merges", "collisions",
    "mean_wait_s", "entry_speed_mps", "inflow_veh_per_s", "t_max_s", "seed", "params",
)  # fmt: skip
"""Keys every `sumo-hov run --json` result must have (the core issue's list)."""


@pytest.fixture(scope="session")
def default_run(tmp_path_factory) -> tuple[dict, Path]:
    """The default scenario for SHORT seconds (libsumo): result and output folder."""
    out = tmp_path_factory.mktemp("default_run")
    scenario = Scenario().with_values({"duration": SHORT})
    return run_scenario(scenario, out), out


def comparable(result: dict) -> dict:
    """A result without the keys that legitimately differ between identical runs."""
    drop = {"wall_time_s", "cpu_time_s", "backend", "params"}
    return {k: v for k, v in result.items() if k not in drop}
