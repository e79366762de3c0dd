"""The command line: errors, exit codes, JSON output."""

import json
import subprocess
import sys

import pytest
from helpers import REQUIRED_KEYS

from sumo_hov.cli.app import main


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--set", "foo=1"],
        ["run", "--set", "t_v=-1"],
        ["run", "--set", "n_plat=1.5"],
        ["run", "--set", "t_v"],
        ["run", "--duration", "-5"],
        ["run", "missing.toml"],
    ],
)
def test_bad_input_gives_a_one_line_error_exit_2_and_writes_nothing(argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sumo-hov: error:") and "\n" not in err
    assert not out.exists() and not (tmp_path / "runs").exists()


def test_error_names_the_offending_key(capsys):
    assert main(["run", "--set", "t_v=-1"]) == 2
    assert "model.t_v" in capsys.readouterr().err


def test_a_file_in_the_way_of_out_is_an_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", "--out", str(blocker / "sub"), "--duration", "10"]) == 2
    assert "not a directory" in capsys.readouterr().err


def test_keys_lists_every_key(capsys):
    assert main(["keys"]) == 0
    out = capsys.readouterr().out
    assert "`model.t_v`" in out and "`geometry.hold_x`" in out and "`run.backend`" in out


@pytest.mark.sumo
def test_run_json_prints_one_object_with_the_required_keys(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sumo_hov.cli.app",
            "run",
            "--duration",
            "120",
            "--seed",
            "3",
            "--set",
            "t_v=2",
            "--json",
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    result = json.loads(proc.stdout)
    assert result["seed"] == 3 and result["t_max_s"] == 120.0
    assert result["params"]["model"]["t_v"] == 2.0
    for key in REQUIRED_KEYS:
        assert key in result
    assert "simulating" not in proc.stderr  # no progress bar with --json
    # SUMO's emissions device (its default model) on by default: CO2, fuel per vType and vClass
    assert result["delays_by_class"]["custom1"]["co2_kg"] > 0 and result["delays_by_type"]["av"]["fuel_kg"] > 0


@pytest.mark.sumo
def test_run_no_emissions_runs_without_the_emissions_device_and_moves_nothing_else(tmp_path):
    def run(*extra):
        assert main(["run", "--duration", "120", "--json", "--out", str(tmp_path / str(len(extra))), *extra]) == 0
        return json.loads((tmp_path / str(len(extra)) / "result.json").read_text())

    with_device, without = run(), run("--no-emissions")
    assert "delays_by_type" not in without and "co2_kg" in with_device["delays_by_type"]["av"]
    for key in ("t_ave_s", "a_tot", "d_tot", "merges", "min_gap_m", "mean_wait_s"):
        assert with_device[key] == without[key]  # the device only measures


@pytest.mark.sumo
def test_run_prints_a_readable_table(tmp_path, capsys):
    assert main(["run", "--duration", "30", "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "t_ave" in out and "merge rate" in out and "collisions" in out


def test_version_and_every_command_has_its_own_help(capsys):
    from sumo_hov import __version__
    from sumo_hov.cli.app import COMMANDS, main

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"sumo-hov {__version__}"
    for name, (_, description) in COMMANDS.items():
        with pytest.raises(SystemExit):
            main([name, "--help"])
        assert " ".join(description.split()[:4]) in " ".join(capsys.readouterr().out.split())
