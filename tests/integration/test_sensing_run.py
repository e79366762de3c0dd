"""On-board sensing in a run: the [sensing] keys at 0 are the run without them exactly; a
lagged sensor changes what the ACC law does (not the demand) and repeats with the seed."""

import json

import pytest
from helpers import run_300

pytestmark = pytest.mark.sumo


def _run(tmp_path, name, **values):
    return run_300(tmp_path / name, **values)


def test_sensing_keys_at_zero_give_exactly_the_run_without_them(tmp_path, plain_300):
    default, a = dict(plain_300[0]), plain_300[1]  # a copy: the fixture is shared
    exact, b = _run(tmp_path, "exact", **{"sensing.sensor_delay": 0.0, "sensing.noise_gap": 0.0, "noise_dv": 0.0})
    assert default.pop("params") == exact.pop("params")
    assert exact == default
    assert (a / "events.csv").read_text() == (b / "events.csv").read_text()


def test_a_lagged_noisy_sensor_changes_the_acc_law_not_the_demand_and_repeats_with_the_seed(tmp_path, plain_300):
    default, ideal = plain_300
    lagged = {"sensing.sensor_delay": 0.6, "sensing.noise_gap": 0.2, "sensing.noise_dv": 0.05}
    first, a = _run(tmp_path, "first", **lagged)
    again, _ = _run(tmp_path, "again", **lagged)
    assert first == again  # the errors come from the run's seed
    assert (a / "hov.rou.xml").read_text() == (ideal / "hov.rou.xml").read_text()  # the same demand
    assert first["d_tot"] > default["d_tot"] and first["a_tot"] > default["a_tot"]  # the ACC law reacts later
    assert first["min_gap_m"] != default["min_gap_m"] and first["merges"] > 0
    params = json.loads((a / "result.json").read_text())["params"]
    assert params["sensing"] == {"sensor_delay": 0.6, "noise_gap": 0.2, "noise_dv": 0.05}
