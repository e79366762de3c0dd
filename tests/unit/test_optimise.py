"""The 1-D search of `sumo-hov optimise` on synthetic noisy functions with the structure of a
sweep (common random numbers: seed k shifts every candidate alike), without SUMO."""

import math

import numpy as np
import pytest

from sumo_hov.experiments.search import compare, frame, search


def crn_function(x0: float, seed_sd: float = 0.5, own_sd: float = 0.02, curvature: float = 1.0, rng_seed: int = 0):
    """value(x, k) = curvature (x - x0)^2 + seed_sd z_k + own_sd e(x, k); z_k shared by all x."""
    asked = []

    def value(x: float, k: int) -> float:
        z = np.random.default_rng([rng_seed, k]).normal()
        e = np.random.default_rng([rng_seed, k, int(round(x * 1e6))]).normal()
        return curvature * (x - x0) ** 2 + seed_sd * z + own_sd * e

    def evaluate(need: dict[float, int]) -> dict[float, list[float]]:
        asked.append(dict(need))
        return {x: [value(x, k) for k in range(n)] for x, n in need.items()}

    return evaluate, asked


@pytest.mark.parametrize("x0", [0.3, 2.3, 3.9])
def test_the_search_finds_the_known_minimum_of_a_noisy_function_with_crn(x0):
    evaluate, _ = crn_function(x0)
    result = search(evaluate, 0.0, 5.0, points=5, seeds=4, max_seeds=32, rounds=6)
    assert abs(result.best - x0) < 0.2, result.history
    assert result.lo <= x0 + 0.2 and result.hi >= x0 - 0.2  # the interval of the optimum holds it
    assert result.hi - result.lo < 1.5  # and is narrow: the seed effect (sd 0.5) cancels in pairs


def test_a_maximum_is_found_the_same_way():
    evaluate, _ = crn_function(1.7)

    def negated(need):
        return {x: [-v for v in values] for x, values in evaluate(need).items()}

    result = search(negated, 0.0, 5.0, maximise=True, seeds=4, max_seeds=32, rounds=6)
    assert abs(result.best - 1.7) < 0.2 and result.maximise
    assert result.best_candidate.mean == max(c.mean for c in result.candidates if c.n == result.best_candidate.n)


def test_a_flat_function_stops_when_differences_cannot_be_resolved_and_says_so():
    evaluate, asked = crn_function(2.0, curvature=0.0, own_sd=0.3)
    result = search(evaluate, 0.0, 5.0, points=5, seeds=4, max_seeds=16, rounds=6)
    assert "noise" in result.stopped
    assert result.lo == 0.0 and result.hi == 5.0  # nothing was shown worse: the whole range
    assert max(n for need in asked for n in need.values()) == 16


def test_a_candidate_is_evaluated_once_per_seed_and_more_seeds_go_near_the_optimum():
    evaluate, asked = crn_function(2.3)
    result = search(evaluate, 0.0, 5.0, points=5, seeds=4, max_seeds=32, rounds=6)
    for x in {x for need in asked for x in need}:
        counts = [need[x] for need in asked if x in need]
        assert counts == sorted(set(counts))  # each ask for x asks for more seeds than the last
    far = [c for c in result.candidates if abs(c.x - 2.3) > 1.5]
    near = [c for c in result.candidates if abs(c.x - 2.3) < 0.3]
    assert max(c.n for c in far) < max(c.n for c in near)


def test_without_crn_the_same_noise_needs_far_more_seeds_to_resolve_the_same_difference():
    """Why the seeds are shared: a paired difference cancels the seed effect."""
    values = {1.0: [0.0 + 0.5 * z for z in np.random.default_rng(1).normal(size=8)]}
    values[2.0] = [v + 0.1 for v in values[1.0]]  # the same demands, 0.1 worse
    _, paired = compare(values)
    assert [c.resolved for c in paired] == [False, True]
    shuffled = {1.0: values[1.0], 2.0: [v + 0.1 for v in reversed(values[1.0])]}  # other demands
    _, unpaired = compare(shuffled)
    assert not unpaired[1].resolved


def test_a_metric_without_any_finite_value_stops_the_search_with_a_search_error():
    from sumo_hov.experiments.search import SearchError

    with pytest.raises(SearchError):
        search(lambda need: {x: [math.nan] * n for x, n in need.items()}, 0.0, 1.0)


def test_a_candidate_whose_worst_seeds_failed_is_not_chosen_for_it():
    """The best is chosen over the seeds every top candidate has a value for."""
    good = [1.0, 1.0, 1.0, 1.0]
    lucky = [0.9, 0.9, math.nan, math.nan]  # its two bad seeds (say 3.0 each) failed
    best, cands = compare({0.0: good, 1.0: [1.2, 1.2, 1.1, 1.1], 2.0: lucky})
    assert best == 2.0  # over seeds 0 and 1 it is indeed better
    best, _ = compare({0.0: [1.0, 1.0, 0.5, 0.5], 2.0: [0.9, 0.9, math.nan, math.nan]})
    assert best == 2.0 and {c.x: c.failed for c in _}[2.0] == 2
    best, _ = compare({0.0: [1.0, 1.0, 0.5, 0.5], 2.0: [1.1, 1.1, math.nan, math.nan]})
    assert best == 0.0  # over the common seeds 0.0 is better, though its mean over all is 0.75


def test_nan_values_are_left_out_and_a_candidate_with_none_is_worse():
    values = {0.0: [1.0, 1.1, math.nan], 1.0: [0.5, 0.6, 0.55], 2.0: [math.nan] * 3}
    best, cands = compare(values)
    assert best == 1.0
    by_x = {c.x: c for c in cands}
    assert by_x[0.0].resolved and by_x[2.0].resolved


def test_integer_parameters_get_integer_candidates():
    evaluate, asked = crn_function(6.0, curvature=0.2)
    result = search(evaluate, 1.0, 12.0, points=5, seeds=4, max_seeds=16, integer=True)
    assert all(float(x).is_integer() for need in asked for x in need)
    assert result.best == 6.0


def test_the_table_has_one_row_per_candidate_and_marks_the_best():
    evaluate, _ = crn_function(2.3)
    result = search(evaluate, 0.0, 5.0, seeds=4, max_seeds=16)
    table = frame(result, "t_v", "t_ave_s")
    assert len(table) == len(result.candidates) and table["best"].sum() == 1
    assert table.loc[table["best"], "x"].item() == result.best
    inside = set(table["x"][table["in_optimum_interval"]])
    assert inside == {c.x for c in result.candidates if result.lo <= c.x <= result.hi}
    assert {c.x for c in result.candidates if not c.resolved} <= inside and {result.lo, result.hi} <= inside


@pytest.mark.parametrize(
    "kwargs", [{"lo": 1.0, "hi": 1.0}, {"points": 2}, {"seeds": 1}, {"seeds": 8, "max_seeds": 4}, {"rounds": 0}]
)
def test_bad_search_settings_are_refused(kwargs):
    evaluate, _ = crn_function(1.0)
    args = {"lo": 0.0, "hi": 5.0, **kwargs}
    with pytest.raises(ValueError):
        search(evaluate, **args)
