"""The string-stability gain of Eqs. (1)-(2) with a delayed leader (sumo_hov/model/stability.py):
its values against a time-domain simulation of the same law, and its limits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from helpers import follower_amplitude

from sumo_hov.model.params import ModelParams
from sumo_hov.model.stability import gain, max_gain

P = ModelParams()


def _simulated_ratio(omega: float, delay: float, stale: str, p: ModelParams = P) -> float:
    """The follower running Eq. (1) on the leader's state ``delay`` late (extrapolated or held)."""
    ahead = delay if stale == "extrapolate" else 0.0
    return follower_amplitude(omega, delay, lambda t, x, v: (np.sin(omega * t), omega * np.cos(omega * t)),
                              lambda sent, x, v: (sent[0] + ahead * sent[1] - x, sent[1] - v), p)  # fmt: skip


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
