"""The error rate of the search's claims and the coverage of its interval of the optimum, each
over 300 searches of synthetic functions with the noise of a sweep (common random numbers: a
per-seed shift of sd 0.5 shared by every x, plus sd 0.02 of each x's own), as `sumo-hov
optimise` ran the Fig. 3 search: 5 points, 5 seeds doubled up to 20, 3 rounds (docs/OPTIMISE.md)."""

import numpy as np
import pytest

from sumo_hov.experiments import search as search_module
from sumo_hov.experiments.search import search

SEARCHES = 300
MASTER_SEED = 25
SETTINGS = {"lo": 0.0, "hi": 4.0, "points": 5, "seeds": 5, "max_seeds": 20, "rounds": 3}


def crn_quadratic(rng: np.random.Generator, x0: float, curvature: float, seed_sd: float = 0.5, own_sd: float = 0.02):
    """value(x, k) = curvature (x - x0)^2 + seed_sd z_k + own_sd e(x, k), z_k shared by every x;
    e(x, .) drawn when x is first asked for, so a candidate asked again keeps its values."""
    shift = seed_sd * rng.normal(size=SETTINGS["max_seeds"])
    own: dict[float, np.ndarray] = {}

    def evaluate(need: dict[float, int]) -> dict[float, list[float]]:
        for x in need:
            own.setdefault(x, own_sd * rng.normal(size=SETTINGS["max_seeds"]))
        return {x: list(curvature * (x - x0) ** 2 + shift[:n] + own[x][:n]) for x, n in need.items()}

    return evaluate


def searches(curvature: float):
    """(x0, result) of each of the searches, the optimum x0 drawn in [0.5, 3.5] (2 when flat)."""
    for i in range(SEARCHES):
        rng = np.random.default_rng([MASTER_SEED, i])
        x0 = float(rng.uniform(0.5, 3.5)) if curvature else 2.0
        yield x0, search(crn_quadratic(rng, x0, curvature), **SETTINGS)


def called_worse(curvature: float = 0.0) -> float:
    """The share of the searches (of a flat function by default) in which some candidate is
    resolved as worse."""
    return np.mean([any(c.resolved for c in result.candidates) for _, result in searches(curvature)])


def test_on_a_flat_function_a_candidate_is_called_worse_in_at_most_5_percent_of_searches():
    assert called_worse() <= 0.05


def test_the_error_rate_check_fails_with_unadjusted_intervals(monkeypatch):
    """The check above has power: with each pair's own 95% interval (no adjustment for the other
    pairs or the rounds, as before) the same searches call some candidate worse far more often."""
    monkeypatch.setattr(search_module, "pair_error", lambda candidates, looks: 0.05)
    assert called_worse() > 0.15


@pytest.mark.parametrize("spacing", [1.0, 0.25])
def test_on_a_shallow_quadratic_the_interval_of_the_optimum_covers_it_in_90_percent(spacing):
    """The curvature makes the two candidates either side of the optimum differ by at most the
    noise of each x's own (0.02) on the first grid (spacing 1) or on the third round's (0.25)."""
    curvature = 0.02 / spacing**2
    covered, bounds_hold = [], []
    for x0, result in searches(curvature):
        covered.append(result.lo <= x0 <= result.hi)
        f = {c.x: curvature * (c.x - x0) ** 2 for c in result.candidates}
        excess = {x: f[x] - min(v for y, v in f.items() if y != x) for x in f}  # worse than the best other
        bounds_hold.append(all(c.worse_by <= excess[c.x] for c in result.candidates))
    assert np.mean(covered) >= 0.90
    assert np.mean(bounds_hold) >= 0.95  # every candidate's lower bound at once
    assert result.hi - result.lo < SETTINGS["hi"] - SETTINGS["lo"]  # and the search did narrow it
