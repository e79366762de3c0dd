"""Imperfect communication in a run: ideal settings are today's results exactly, the errors
leave the demand untouched (runs stay paired) and repeat with the seed."""

import json

import pytest
from helpers import run_300

pytestmark = pytest.mark.sumo


def _run(tmp_path, name, **values):
    return run_300(tmp_path / name, **values)


def test_ideal_comms_keys_give_exactly_the_default_run(tmp_path, plain_300):
    default, a = dict(plain_300[0]), plain_300[1]  # a copy: the fixture is shared
    ideal, b = _run(tmp_path, "ideal", **{"comms.delay": 0.0, "comms.loss": 0.0, "comms.stale": "hold"})
    default.pop("params"), ideal.pop("params")
    assert ideal == default and "comms_messages" not in ideal
    assert (a / "events.csv").read_text() == (b / "events.csv").read_text()


def test_imperfect_comms_change_what_the_rules_see_not_the_demand_and_repeat_with_the_seed(tmp_path, plain_300):
    _, ideal = plain_300
    noisy = {"comms.delay": 0.5, "comms.loss": 0.3, "comms.noise_x": 0.5, "comms.noise_v": 0.2}
    first, a = _run(tmp_path, "first", **noisy)
    again, _ = _run(tmp_path, "again", **noisy)
    assert first == again  # the errors come from the run's seed
    assert (a / "hov.rou.xml").read_text() == (ideal / "hov.rou.xml").read_text()  # the same demand
    assert 0.27 < first["comms_lost"] / first["comms_messages"] < 0.33
    assert (a / "events.csv").read_text() != (ideal / "events.csv").read_text()  # the rules saw otherwise
    params = json.loads((a / "result.json").read_text())["params"]
    assert params["comms"] == {"delay": 0.5, "loss": 0.3, "noise_x": 0.5, "noise_v": 0.2, "stale": "extrapolate",
                               "scope": "merge", "commands": "late"}  # fmt: skip


def test_a_scope_limits_the_channel_to_the_acc_law_or_the_merge_rules(tmp_path, plain_300):
    """The ablation knob: each scope differs from both the ideal run and the full channel."""
    noisy = {"comms.delay": 0.5}
    seen = {}
    for scope in ("all", "acc", "merge"):
        result, folder = _run(tmp_path, scope, **noisy, **{"comms.scope": scope})
        seen[scope] = ((folder / "events.csv").read_text(), result["d_tot"], result["min_gap_m"])
    result, ideal = plain_300
    seen["ideal"] = ((ideal / "events.csv").read_text(), result["d_tot"], result["min_gap_m"])
    assert len(set(seen.values())) == 4, {k: v[1:] for k, v in seen.items()}
