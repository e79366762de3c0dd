"""What sumo_hov.plugin offers (docs/PLUGIN.md), without SUMO."""

import pytest

import sumo_hov.plugin as plugin
from sumo_hov.sumo import discovery


def test_the_plugin_module_offers_what_the_plugin_guide_imports_from_it():
    for name in ("attach", "SiteSpec", "SiteError", "SiteWarning", "ControlError", "find_sites", "describe"):
        assert name in plugin.__all__ and hasattr(plugin, name)
    assert plugin.find_sites is discovery.find_sites and plugin.describe is discovery.describe


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"params": 3}, "params: expected a ModelParams"),
        ({"comms": "ideal"}, "comms: expected a sumo_hov.model.params.Comms"),
        ({"seed": -1}, "seed: expected a whole number >= 0"),
        ({"seed": True}, "seed: expected a whole number >= 0"),
        ({"handback_distance": -5.0}, "handback_distance: must be >= 0"),
    ],
)
def test_attach_refuses_bad_arguments_before_it_reads_the_simulation(kwargs, needle):
    args = {"params": None, "comms": None, "seed": 0, "av_types": ("av",), "handback_distance": 1000.0} | kwargs
    with pytest.raises(plugin.SiteError, match=needle):
        plugin._check_arguments(**args)


@pytest.mark.parametrize(
    ("interval", "delay", "needle"),
    [
        (0.15, 0.0, "must be a whole multiple of SUMO's step"),
        (0.05, 0.0, "must be a whole multiple of SUMO's step"),
        (0.2, 0.15, "comms.delay: 0.15 s must be a whole multiple"),
    ],
)
def test_decisions_and_messages_must_fall_on_sumo_steps(interval, delay, needle):
    with pytest.raises(plugin.SiteError, match=needle):
        plugin._decision_step(0.1, interval, plugin.Comms(delay=delay))


def test_a_decision_interval_of_whole_steps_is_accepted():
    assert plugin._decision_step(0.1, 0.3, None) == 0.1
