"""The string-stability gain of Eqs. (1)-(2) with a delayed leader (sumo_hov/model/stability.py):
its values against a time-domain simulation of the same law, and its limits."""

from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np
import pytest

from sumo_hov.model.params import ModelParams
from sumo_hov.model.stability import gain, max_gain

P = ModelParams()


def _simulated_ratio(omega: float, delay: float, stale: str, p: ModelParams = P, dt: float = 2e-3) -> float:
    """Amplitude of a follower's position deviation over its leader's, the leader oscillating at
    ``omega``, the follower running Eq. (1) on the leader's state ``delay`` late and Eq. (2)."""
    lag = round(delay / dt)
    periods = 12
    n = int(periods * 2 * np.pi / omega / dt)
    sent = deque([(0.0, 0.0)] * (lag + 1), maxlen=lag + 1)
    x = v = a = 0.0
    follower = np.empty(n)
    for i in range(n):
        t = i * dt
        sent.append((np.sin(omega * t), omega * np.cos(omega * t)))  # the leader's deviation, speed
        x_l, v_l = sent[0]
        if stale == "extrapolate":
            x_l += delay * v_l
        demand = p.alpha / p.h * (x_l - x - p.h * v) + p.k * (v_l - v) - p.xi * a
        a += dt * (demand - a) / p.tau
        v += dt * a
        x += dt * v
        follower[i] = x
    tail = follower[n // 2 :]
    return float((tail.max() - tail.min()) / 2)


@pytest.mark.parametrize("delay, stale", [(0.0, "extrapolate"), (0.5, "extrapolate"), (1.0, "extrapolate"),
                                          (0.5, "hold")])  # fmt: skip
def test_the_gain_is_what_a_simulation_of_the_law_gives(delay, stale):
    for omega in (0.5, 1.0, 2.0):
        assert _simulated_ratio(omega, delay, stale) == pytest.approx(float(gain(omega, P, delay, stale)), rel=0.02)


def test_table_1_is_string_stable_without_delay_and_unstable_from_about_a_quarter_second_extrapolated():
    assert max_gain(P) == pytest.approx(1.0, abs=1e-6)
    assert max_gain(P, 0.2) == pytest.approx(1.0, abs=1e-3)
    expected = {0.3: 1.012, 0.4: 1.069, 0.5: 1.136, 1.0: 1.527}
    for delay, value in expected.items():
        assert max_gain(P, delay) == pytest.approx(value, abs=1e-3)
    assert max_gain(dataclasses.replace(P, h=1.5), 1.0) == pytest.approx(1.07, abs=2e-3)


def test_a_pure_delay_leaves_the_gain_at_most_one():
    for delay in (0.1, 0.5, 1.0, 2.0):
        assert max_gain(P, delay, "hold") == pytest.approx(1.0, abs=1e-6)
