"""The SUMO options a corridor run adds to a user's configuration (no SUMO)."""

from pathlib import Path

from sumo_hov.experiments.corridor import SumoConfig, sumo_args
from sumo_hov.files import RunFolder


def _args(options, emissions=True):
    cfg = SumoConfig(Path("/c/c.sumocfg"), Path("/c/c.net.xml"), options)
    args, changes = sumo_args(cfg, RunFolder(Path("/run")), seed=7, emissions=emissions)
    return dict(zip(args[2::2], args[3::2], strict=True)), changes


def test_with_emissions_the_fuel_is_by_mass_whatever_the_configuration_asks():
    args, changes = _args({"net-file": "c.net.xml", "emissions.volumetric-fuel": "true"})
    assert args["--emissions.volumetric-fuel"] == "false" and args["--device.emissions.probability"] == "1"
    assert changes["emissions.volumetric-fuel"] == ("true", "false")


def test_without_emissions_the_fuel_option_is_left_as_configured():
    args, changes = _args({"net-file": "c.net.xml", "emissions.volumetric-fuel": "true"}, emissions=False)
    assert "--emissions.volumetric-fuel" not in args and "emissions.volumetric-fuel" not in changes
    assert args["--seed"] == "7" and args["--tripinfo-output"] == str(Path("/run") / RunFolder.TRIPINFO)
