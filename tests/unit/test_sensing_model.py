"""On-board sensing (sumo_hov.control.sensing, [sensing]), without SUMO: the lag returns the
measurement taken that long ago, the noise has the set spread, a follower's readings do not
depend on the others, a new leader is measured afresh, zero keys build no sensor; the keys'
validation; the string-stability gain of a lagged sensor (sumo_hov.model.stability)."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from helpers import follower_amplitude

from sumo_hov.control.sensing import SensedLeaders, Sensor
from sumo_hov.model.params import Comms, ConfigError, ModelParams, Sensing
from sumo_hov.model.stability import max_gain, max_sensor_gain, sensor_delay_margin, sensor_gain
from sumo_hov.scenario.config import Scenario, resolve_key, scenario_from_mapping

DT = 0.1
P = ModelParams()


def _readings(sensor: Sensor, vids, steps: int, leader=lambda vid, n: "lead"):
    """Each follower measures a gap of 10 x (its letter's place) + n and a relative speed of
    -n / 100 at step n; the readings after each step, per follower."""
    out = {vid: [] for vid in vids}
    for n in range(steps):
        for vid in vids:
            gap = 10.0 * (ord(vid[0]) - ord("a")) + n
            out[vid].append(sensor.read(n, vid, leader(vid, n), gap, -n / 100.0, 0.01 * n))
    return out


def test_a_sensor_delay_returns_the_measurement_taken_that_long_ago_as_measured():
    sensor = Sensor(Sensing(sensor_delay=0.3), DT, seed=1)
    assert sensor.lag == 3
    got = _readings(sensor, ["a"], 20)["a"]
    for n in range(3, 20):
        assert got[n] == (n - 3, -(n - 3) / 100.0, 0.01 * (n - 3))  # not extrapolated
    assert got[:3] == [(0.0, 0.0, 0.0)] * 3  # the first measurement, held until it is 0.3 s old


def test_a_new_leader_is_measured_from_the_step_it_became_the_leader():
    sensor = Sensor(Sensing(sensor_delay=0.5), DT, seed=1)
    got = _readings(sensor, ["a"], 30, leader=lambda vid, n: "old" if n < 12 else "new")["a"]
    assert got[11][0] == 6.0  # the old leader, 5 steps late
    assert [r[0] for r in got[12:18]] == [12.0] * 6  # the new one's first measurement, held for 0.5 s
    assert [r[0] for r in got[18:21]] == [13.0, 14.0, 15.0]  # then 5 steps late again


def test_the_noise_has_the_set_standard_deviation_and_no_bias():
    sensor = Sensor(Sensing(noise_gap=2.0, noise_dv=0.5), DT, seed=4)
    got = np.array([sensor.read(n, "a", "b", 50.0, 1.0, 0.0) for n in range(4000)])
    e_gap, e_dv = got[:, 0] - 50.0, got[:, 1] - 1.0
    assert np.mean(e_gap) == pytest.approx(0.0, abs=0.15) and np.std(e_gap) == pytest.approx(2.0, rel=0.05)
    assert np.mean(e_dv) == pytest.approx(0.0, abs=0.04) and np.std(e_dv) == pytest.approx(0.5, rel=0.05)
    assert np.all(got[:, 2] == 0.0)  # the relative acceleration is not corrupted


def test_a_followers_readings_do_not_depend_on_the_other_vehicles_or_their_order():
    s = Sensing(sensor_delay=0.2, noise_gap=1.0, noise_dv=0.2)
    alone = _readings(Sensor(s, DT, seed=9), ["b"], 300)["b"]
    crowd = _readings(Sensor(s, DT, seed=9), ["z", "b", "a", "q"], 300)["b"]
    reordered = _readings(Sensor(s, DT, seed=9), ["q", "a", "b", "z"], 300)["b"]
    assert alone == crowd == reordered
    assert _readings(Sensor(s, DT, seed=10), ["b"], 300)["b"] != alone


def test_noise_levels_share_their_random_numbers_and_differ_from_the_channels():
    def errors(noise: float, vid: str = "a") -> np.ndarray:
        sensor = Sensor(Sensing(noise_gap=noise), DT, seed=5)
        return np.array([sensor.read(n, vid, "x", 0.0, 0.0, 0.0)[0] for n in range(100)])

    assert np.allclose(errors(2.0), 2.0 * errors(1.0))
    from sumo_hov.control.comms import Draws

    channel = Draws(5, "a", 0)
    assert not np.allclose(errors(1.0), [channel.next()[1] for _ in range(100)])  # a stream of its own


def test_a_break_in_the_measurements_starts_afresh():
    sensor = Sensor(Sensing(sensor_delay=0.3), DT, seed=1)
    for n in range(10):
        sensor.read(n, "a", "b", float(n), 0.0, 0.0)
    assert sensor.read(12, "a", "b", 12.0, 0.0, 0.0)[0] == 12.0  # nothing measured at step 11: no history


def test_zero_keys_build_no_sensor_and_a_zero_sensor_reads_exactly():
    assert Sensor.of(Sensing(), Comms(), DT, 1) is None
    assert Sensor.of(None, None, DT, 1) is None
    assert Sensor.of(Sensing(noise_gap=0.1), Comms(), DT, 1) is not None
    view = SimpleNamespace(ids=("f", "l"), x={0: 100.0, 1: 137.25}.get, v={0: 30.0, 1: 31.5}.get)
    state = {"f": SimpleNamespace(a=0.2), "l": SimpleNamespace(a=-0.4)}
    seen = SensedLeaders(Sensor(Sensing(), DT, 1), 0, view, state)
    assert seen.state(1) == pytest.approx((137.25, 31.5, -0.4), abs=1e-12)


def test_sensed_leaders_give_the_leader_as_its_follower_measured_it_a_delay_ago():
    sensor = Sensor(Sensing(sensor_delay=0.1), DT, 1)
    state = {"f": SimpleNamespace(a=0.0), "l": SimpleNamespace(a=0.0)}
    first = SimpleNamespace(ids=("f", "l"), x={0: 100.0, 1: 150.0}.get, v={0: 30.0, 1: 30.0}.get)
    second = SimpleNamespace(ids=("f", "l"), x={0: 103.0, 1: 152.0}.get, v={0: 30.0, 1: 20.0}.get)
    SensedLeaders(sensor, 0, first, state).state(1)
    assert SensedLeaders(sensor, 1, second, state).state(1) == pytest.approx((153.0, 30.0, 0.0))  # gap 50, dv 0


def test_the_sensor_refuses_eq_1_read_over_the_channel():
    with pytest.raises(ValueError, match="scope"):
        Sensor.of(Sensing(sensor_delay=0.2), Comms(delay=0.2, scope="all"), DT, 1)
    assert Sensor.of(Sensing(sensor_delay=0.2), Comms(delay=0.2), DT, 1) is not None


# --- the keys ---------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["sensor_delay", "noise_gap", "noise_dv"])
def test_negative_sensing_values_are_refused(key):
    with pytest.raises(ConfigError, match=f"sensing.{key}"):
        Sensing(**{key: -0.1})


def test_a_sensor_delay_off_the_step_grid_is_refused():
    with pytest.raises(ConfigError, match="sensing.sensor_delay: 0.15 s must be a whole multiple"):
        scenario_from_mapping({"sensing": {"sensor_delay": 0.15}})
    assert scenario_from_mapping({"sensing": {"sensor_delay": 0.15}, "run": {"step_length": 0.05}})


def test_sensing_is_refused_where_eq_1_reads_its_leader_over_the_channel():
    with pytest.raises(ConfigError, match="scope"):
        Scenario().with_values({"comms.delay": 0.2, "comms.scope": "acc", "noise_dv": 0.1})
    Scenario().with_values({"comms.delay": 0.2, "noise_dv": 0.1})  # the coordination over V2V: fine


def test_the_sensing_keys_are_bare_unique_and_neutral_at_their_defaults():
    assert [resolve_key(k) for k in ("sensor_delay", "noise_gap", "noise_dv")] == [
        ("sensing", "sensor_delay"), ("sensing", "noise_gap"), ("sensing", "noise_dv")]  # fmt: skip
    assert resolve_key("delay") == ("comms", "delay")
    assert "sensing" not in Scenario().identity()
    assert scenario_from_mapping({"sensing": {"sensor_delay": 0.0}}).identity() == Scenario().identity()
    assert Scenario().with_values({"noise_gap": 0.5}).identity()["sensing"] == {"noise_gap": 0.5}


# --- the linear theory ------------------------------------------------------------------
def _simulated_ratio(omega: float, delay: float) -> float:
    """The follower running Eq. (1) on the gap and relative speed measured ``delay`` ago, its own
    speed and acceleration now."""
    return follower_amplitude(omega, delay, lambda t, x, v: (np.sin(omega * t) - x, omega * np.cos(omega * t) - v),
                              lambda measured, x, v: measured, P)  # fmt: skip


@pytest.mark.parametrize("delay", [0.0, 0.3, 0.6])
def test_the_sensor_gain_is_what_a_simulation_of_the_law_gives(delay):
    for omega in (0.5, 1.0, 2.0):
        assert _simulated_ratio(omega, delay) == pytest.approx(float(sensor_gain(omega, P, delay)), rel=0.02)


def test_a_lagged_sensor_is_string_unstable_where_a_held_channel_delay_is_not():
    assert max_sensor_gain(P, 0.0) == pytest.approx(1.0, abs=1e-6)
    assert max_sensor_gain(P, 0.1) == pytest.approx(1.0, abs=1e-6)
    for delay in (0.2, 0.4, 1.0):
        assert max_sensor_gain(P, delay) > max_gain(P, delay, "hold") + 0.04
    assert max_sensor_gain(P, 0.4) == pytest.approx(1.439, abs=1e-3)
    assert max_sensor_gain(dataclasses.replace(P, h=1.5), 0.4) < max_sensor_gain(P, 0.4)


def test_the_followers_own_loop_is_stable_below_the_delay_margin_only():
    margin = sensor_delay_margin(P)
    assert margin == pytest.approx(1.186, abs=2e-3)
    assert max_sensor_gain(P, margin - 0.05) > 20  # the closed loop's poles near the imaginary axis
