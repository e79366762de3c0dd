"""Shared fixtures; every test under tests/integration needs SUMO and is marked ``sumo``."""

from pathlib import Path

import pytest
from helpers import SHORT

from sumo_hov.experiments.runner import run_scenario
from sumo_hov.scenario.config import Scenario


def pytest_collection_modifyitems(items):
    for item in items:
        if "integration" in Path(str(item.path)).parts:
            item.add_marker(pytest.mark.sumo)


@pytest.fixture(scope="session")
def default_run(tmp_path_factory) -> tuple[dict, Path]:
    """The default scenario for SHORT seconds (libsumo): result and output folder."""
    out = tmp_path_factory.mktemp("default_run")
    scenario = Scenario().with_values({"duration": SHORT})
    return run_scenario(scenario, out), out
