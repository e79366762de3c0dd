"""Imperfect communication (sumo_hov.control.comms), without SUMO: delay, loss with the last
message kept, stale positions carried forward or held, noise, per-vehicle streams."""

import math

import numpy as np
import pytest

from sumo_hov.control.comms import Channel, CommandLine
from sumo_hov.model.params import Comms, ConfigError
from sumo_hov.scenario.config import Scenario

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
    from sumo_hov.experiments.sweep import run_id

    base = Scenario()
    assert "comms" not in base.identity()
    assert run_id(base.with_values({"comms.delay": 0.0})) == run_id(base)
    assert run_id(base.with_values({"comms.delay": 0.2})) != run_id(base)
    assert math.isclose(base.with_values({"comms.delay": 0.2}).identity()["comms"]["delay"], 0.2)


def test_a_vehicle_back_after_a_break_starts_afresh_whatever_the_other_traffic():
    """Review finding: its old messages must not be used, with or without other vehicles."""

    def back(others: int):
        ch = Channel(Comms(delay=0.2), DT, seed=2)
        for n in range(10):  # sends at 30 m/s until t = 0.9 s
            ch.send(n * DT, "a", 30.0 * n * DT, 30.0, 0.0)
        for n in range(10, 200):  # away; other vehicles go on sending
            for k in range(others):
                ch.send(n * DT, f"o{k}", 0.0, 30.0, 0.0)
            if others:
                ch.prune(n * DT)
        ch.send(20.0, "a", 100.0, 0.0, 0.0)  # back, standing at s = 100 m
        return ch.seen("a", 20.0)

    assert back(0) is None and back(40) is None  # nothing of the new stint has arrived yet


def test_memory_is_freed_for_vehicles_that_stopped_sending():
    ch = Channel(Comms(loss=0.1), DT, seed=2)
    for n in range(50):
        ch.send(n * DT, f"v{n}", 0.0, 30.0, 0.0)  # each vehicle sends once
    ch.prune(49 * DT)
    assert set(ch._draws) == {"v49"} and set(ch._queue) == {"v49"}


def test_the_rules_find_a_and_b_by_the_true_order_not_by_noisy_positions():
    """Review finding: noisy positions need not be sorted; bisecting on them made a and b
    depend on vehicles far away."""

    class Truth:
        ids = ("b2", "b1", "a1", "a2", "a3")
        index = {vid: i for i, vid in enumerate(ids)}
        xs = [-50.0, -10.0, 5.0, 20.0, 30.0]

        def x(self, i):
            return self.xs[i]

        def v(self, i):
            return 30.0

        def first_at_or_after(self, x, s0):
            return next((i for i, s in enumerate(self.xs) if s - s0 >= x), len(self.xs))

    class State:
        a = 0.0

    ch = Channel(Comms(noise_x=50.0), DT, seed=1)
    truth = Truth()
    seen = ch.perceive(0.0, truth_view(truth), {vid: State() for vid in truth.ids})
    assert seen.first_at_or_after(0.0, 0.0) == 2
    assert [seen.x(i) for i in range(5)] != truth.xs  # the positions themselves are noisy


def truth_view(truth):
    """A LaneView-like object with ``read`` for the channel."""

    class View:
        ids, index = truth.ids, truth.index

        def x(self, i):
            return truth.x(i)

        def v(self, i):
            return truth.v(i)

        def read(self, indices):
            return {i: truth.x(i) for i in indices}, {i: truth.v(i) for i in indices}

        def first_at_or_after(self, x, s0):
            return truth.first_at_or_after(x, s0)

    return View()


def test_m_s_commands_reach_b_the_channel_s_delay_late_and_none_before():
    line = CommandLine(lag=3)
    history = []
    for n in range(8):
        demand = {"b": -float(n)} if n >= 2 else {}  # m starts commanding b at step 2
        braking = {"b": 0} if n >= 4 else {}  # and Appendix A braking at step 4
        line.send(n, demand, braking)
        history.append((dict(line.overrides), dict(line.braking)))
    assert [h[0] for h in history] == [{}, {}, {}, {}, {}, {"b": -2.0}, {"b": -3.0}, {"b": -4.0}]
    assert [bool(h[1]) for h in history] == [False] * 7 + [True]


def test_the_default_scope_sends_the_coordination_and_leaves_each_acc_law_on_board():
    assert Comms().scope == "merge" and Scenario().comms.scope == "merge"


def test_with_a_channel_its_scope_and_commands_are_always_part_of_a_runs_identity():
    """Their defaults changed after runs with a channel were recorded: such a recorded run (no
    scope in its identity) must never stand for a new one; ideal runs keep their identity."""
    assert "comms" not in Scenario().identity()
    late = Scenario().with_values({"comms.delay": 0.5}).identity()["comms"]
    assert late == {"delay": 0.5, "scope": "merge", "commands": "late"}
    instant = Scenario().with_values({"comms.delay": 0.5, "comms.commands": "instant"}).identity()["comms"]
    assert instant["commands"] == "instant"
