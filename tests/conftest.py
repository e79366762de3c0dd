"""Shared fixtures; every test under tests/integration needs SUMO and is marked ``sumo``."""

import os
import shutil
import tempfile
from pathlib import Path

import pytest
from helpers import SHORT, run_300

from sumo_hov.experiments.runner import run_scenario
from sumo_hov.scenario.config import Scenario
from sumo_hov.sumo.netconvert import CACHE_ENV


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


@pytest.fixture(scope="session")
def plain_300(tmp_path_factory) -> tuple[dict, Path]:
    """The default scenario for 300 s at seed 4 without a channel or a sensor, the run the comms
    and sensing tests compare theirs with: result (timings dropped) and folder."""
    return run_300(tmp_path_factory.mktemp("plain_300") / "run")


def pytest_configure(config):
    """The suite's networks are cached in a folder of its own, not the user's cache: set once by
    the first process (xdist's workers and every subprocess inherit it), removed by it at the end."""
    if CACHE_ENV not in os.environ:
        os.environ[CACHE_ENV] = config._sumo_hov_net_cache = tempfile.mkdtemp(prefix="sumo-hov-nets-")


def pytest_unconfigure(config):
    folder = getattr(config, "_sumo_hov_net_cache", None)
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)
