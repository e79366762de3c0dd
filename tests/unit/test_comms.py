"""Imperfect communication (sumo_hov.control.comms), without SUMO: delay, loss with the last
message kept, stale positions carried forward or held, noise, per-vehicle streams."""

import math

import numpy as np
import pytest

from sumo_hov.config import Comms, ConfigError, Scenario
from sumo_hov.control.comms import Channel

DT = 0.1


def _drive(channel: Channel, vids, steps: int, v: float = 30.0):
    """Vehicles at s = (100 m per letter of the ID after "a") + v t, sending every step; what is
    seen after each step."""
    seen = []
    for n in range(steps):
        t = round(n * DT, 10)
        for vid in vids:
            channel.send(t, vid, 100.0 * (ord(vid[0]) - ord("a")) + v * t, v, 0.1 * n)
        seen.append({vid: channel.seen(vid, t) for vid in vids})
    return seen


def test_a_delay_shows_each_state_that_many_steps_late_carried_forward_at_its_speed():
    ch = Channel(Comms(delay=0.5), DT, seed=1)
    seen = _drive(ch, ["a"], 20)
    assert all(seen[n]["a"] is None for n in range(5))  # nothing has arrived before 0.5 s
    for n in range(5, 20):
        s, v, a = seen[n]["a"]
        assert a == pytest.approx(0.1 * (n - 5))  # the state sent 5 steps ago
        assert s == pytest.approx(30.0 * n * DT)  # at constant speed, extrapolation is exact
    held = _drive(Channel(Comms(delay=0.5, stale="hold"), DT, seed=1), ["a"], 20)
    assert held[10]["a"][0] == pytest.approx(30.0 * 0.5)  # as sent at t = 0.5 s


def test_a_lost_message_keeps_the_last_one_received():
    ch = Channel(Comms(loss=0.5, stale="hold"), DT, seed=3)
    seen = _drive(ch, ["a"], 400)
    ages = [round(n * DT - seen[n]["a"][0] / 30.0, 6) for n in range(400) if seen[n]["a"] is not None]
    assert 0.4 < ch.lost / ch.sent < 0.6
    assert min(ages) == 0.0 and max(ages) >= 0.3  # fresh when it arrived, older after losses
    assert all(age >= 0 and round(age / DT, 6).is_integer() for age in ages)


def test_noise_has_the_set_standard_deviation_and_no_bias():
    ch = Channel(Comms(noise_x=2.0, noise_v=0.5), DT, seed=4)
    errors_x, errors_v = [], []
    for n in range(4000):
        t = n * DT
        ch.send(t, "a", 1000.0, 30.0, 0.0)
        s, v, _ = ch.seen("a", t)
        errors_x.append(s - 1000.0)
        errors_v.append(v - 30.0)
    assert np.mean(errors_x) == pytest.approx(0.0, abs=0.15) and np.std(errors_x) == pytest.approx(2.0, rel=0.05)
    assert np.mean(errors_v) == pytest.approx(0.0, abs=0.04) and np.std(errors_v) == pytest.approx(0.5, rel=0.05)


def test_what_a_vehicle_sends_does_not_depend_on_the_other_vehicles_or_their_order():
    c = Comms(delay=0.2, loss=0.3, noise_x=1.0, noise_v=0.2)
    alone = _drive(Channel(c, DT, seed=9), ["b"], 300)
    crowd = _drive(Channel(c, DT, seed=9), ["z", "b", "a", "q"], 300)
    reordered = _drive(Channel(c, DT, seed=9), ["q", "a", "b", "z"], 300)
    assert [s["b"] for s in alone] == [s["b"] for s in crowd] == [s["b"] for s in reordered]
    other_seed = _drive(Channel(c, DT, seed=10), ["b"], 300)
    assert [s["b"] for s in other_seed] != [s["b"] for s in alone]


def test_loss_levels_share_their_random_numbers():
    """Common random numbers across a sweep: a message lost at 20% is lost at 40% too."""

    def lost_steps(loss):
        ch = Channel(Comms(loss=loss, stale="hold"), DT, seed=5)
        seen = _drive(ch, ["a"], 500)
        return {n for n in range(1, 500) if seen[n]["a"] is not None and seen[n]["a"][0] != 30.0 * n * DT}

    assert lost_steps(0.2) < lost_steps(0.4)


def test_ideal_settings_are_ideal_and_a_delay_must_be_a_whole_number_of_steps():
    assert Comms().ideal and not Comms(loss=0.1).ideal
    assert Scenario().with_values({"comms.delay": 0.3}).comms.delay == 0.3
    with pytest.raises(ConfigError, match="comms.delay"):
        Scenario().with_values({"comms.delay": 0.05})
    with pytest.raises(ConfigError, match="comms.loss"):
        Scenario().with_values({"loss": 1.0})


def test_neutral_keys_at_their_defaults_leave_a_runs_identity_unchanged():
    """Rows recorded before the comms keys existed keep their run ids."""
    from sumo_hov.sweep import run_id

    base = Scenario()
    assert "comms" not in base.identity()
    assert run_id(base.with_values({"comms.delay": 0.0})) == run_id(base)
    assert run_id(base.with_values({"comms.delay": 0.2})) != run_id(base)
    assert math.isclose(base.with_values({"comms.delay": 0.2}).identity()["comms"]["delay"], 0.2)
