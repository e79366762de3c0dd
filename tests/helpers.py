"""Shared helpers of the tests (tests/ is on the path: `from helpers import ...`)."""

import json
import math
import sys
import tempfile
from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sumo_hov.analysis.registry import keys
from sumo_hov.model.approach import approach_demand
from sumo_hov.model.params import ModelParams
from sumo_hov.model.release import expected_entry_speed

SHORT = 600.0  # [s] long enough for ~30 merges of the default scenario

TIMINGS = ("wall_time_s", "cpu_time_s")
"""A run's result keys that differ between identical runs."""


def run_300(folder: Path, **values) -> tuple[dict, Path]:
    """The default scenario for 300 s at seed 4 with ``values`` into ``folder``: its result
    without :data:`TIMINGS`, and the folder."""
    from sumo_hov.experiments.runner import run_scenario
    from sumo_hov.scenario.config import Scenario

    result = run_scenario(Scenario().with_values({"run.duration": 300.0, "run.seed": 4, **values}), folder)
    return {k: v for k, v in result.items() if k not in TIMINGS}, folder


def follower_amplitude(omega: float, delay: float, measure: Callable, read: Callable, p: ModelParams,
                       dt: float = 2e-3) -> float:  # fmt: skip
    """Amplitude of a follower's position deviation over its leader's, the leader oscillating at
    ``omega`` (deviation sin(omega t)), the follower running Eq. (1) and Eq. (2) for 12 periods.
    Each step ``measure(t, x, v)`` is what is measured or sent now, and ``read(old, x, v)`` makes
    the (gap, relative speed) Eq. (1) uses from the one ``delay`` old and the follower's own state."""
    lag, n = round(delay / dt), int(12 * 2 * np.pi / omega / dt)
    buffer = deque([(0.0, 0.0)] * (lag + 1), maxlen=lag + 1)
    x = v = a = 0.0
    follower = np.empty(n)
    for i in range(n):
        buffer.append(measure(i * dt, x, v))
        gap, dv = read(buffer[0], x, v)
        demand = p.alpha / p.h * (gap - p.h * v) + p.k * dv - p.xi * a
        a += dt * (demand - a) / p.tau
        v += dt * a
        x += dt * v
        follower[i] = x
    tail = follower[n // 2 :]
    return float((tail.max() - tail.min()) / 2)


REQUIRED_KEYS = (*keys("required"), "seed", "params")
"""Keys every `sumo-hov run --json` result must have (the core issue's list)."""


VARIANTS = """
base = "default"
seeds = 2
base_seed = 3
[set]
duration = 40.0
[grid]
t_v = [0.0, 2.5]
[variants]
default = {}
printed = { eq14_with_d = false }
late_refill = { refill = "merged", "model.brake_factor" = 2.0 }
"""
"""A small sweep with three variants (tests of [variants])."""


def comparable(result: dict) -> dict:
    """A result without the keys that legitimately differ between identical runs."""
    drop = {"wall_time_s", "cpu_time_s", "backend", "params"}
    return {k: v for k, v in result.items() if k not in drop}


def approach_reference(p: ModelParams, x_g: float) -> tuple[float, float]:
    """Time and speed at x = 0 of Eq. (12) with the lag of Eq. (2) from rest at x_g, by an
    independent integrator (scipy's DOP853 at tight tolerance, with an event at x = 0)."""
    from scipy.integrate import solve_ivp

    v_m0 = expected_entry_speed(x_g, p)

    def rhs(_t, y):
        return [y[1], y[2], (approach_demand(float(y[1]), v_m0, p) - y[2]) / p.tau]

    def at_zero(_t, y):
        return y[0]

    at_zero.terminal = True
    sol = solve_ivp(rhs, (0.0, 100.0), [x_g, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-12,
                    events=at_zero, max_step=0.01)  # fmt: skip
    return float(sol.t_events[0][0]), float(sol.y_events[0][0][1])


def crossing(t: float, x0: float, v0: float, v1: float, dt: float) -> tuple[float, float]:
    """Time and speed at x = 0 within a ballistic step from (x0, v0) to speed v1 (x0 < 0)."""
    acc = (v1 - v0) / dt
    s = -x0 / v0 if acc == 0.0 else (-v0 + math.sqrt(v0 * v0 - 2.0 * acc * x0)) / acc
    return t + s, v0 + acc * s


def golden(path: Path, make: Callable[[Path], dict], tmp: Path) -> None:
    """Assert that ``make(tmp)`` equals the golden JSON at ``path``; run as a script
    (``PYTHONPATH=tests python tests/integration/<test>.py``) to regenerate it after a deliberate model change."""
    expected = json.loads(path.read_text())
    got = make(tmp)
    assert got["sumo_version"] == expected["sumo_version"], "the golden was made with another SUMO: regenerate it"
    assert got == expected


def regenerate(path: Path, make: Callable[[Path], dict]) -> None:
    """Write the golden JSON at ``path`` anew (only for a deliberate model change; say why)."""
    with tempfile.TemporaryDirectory() as tmp:
        path.write_text(json.dumps(make(Path(tmp)), indent=2) + "\n")
    print(f"wrote {path}", file=sys.stderr)
