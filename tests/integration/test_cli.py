"""The command line: errors, exit codes, JSON output."""

import json
import subprocess
import sys
from pathlib import Path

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


@pytest.mark.sumo
def test_reproduce_works_from_a_wheel_installed_outside_the_checkout(tmp_path):
    """Built wheel (not editable) in a venv that reuses the installed dependencies, run from
    a folder outside the checkout: the shipped sweep files come from the package.

    The venv sees the dependencies of the interpreter running the tests, whether that is a
    virtualenv's or the system's: its site-packages folders are added by a ``.pth`` file (a
    venv made with ``system_site_packages`` would see the base interpreter's, not an outer
    virtualenv's). Folders added so are not scanned for ``.pth`` files, so the checkout's own
    editable install stays invisible and the wheel's copy is the one imported."""
    import site
    import sysconfig
    import venv
    from importlib import metadata

    root = Path(__file__).resolve().parents[2]
    wheels = tmp_path / "wheels"
    build = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(root)]
    if int(metadata.version("setuptools").split(".")[0]) >= 77:  # the test extra's: no isolated build env needed
        build.insert(4, "--no-build-isolation")
    subprocess.run(build, check=True, capture_output=True)
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)  # the running pip installs into it (--python)
    python = env_dir / "bin" / "python"
    inner = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                           capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    outer = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()}
    (Path(inner) / "outer_dependencies.pth").write_text("".join(f"{d}\n" for d in sorted(outer) if Path(d).is_dir()))
    wheel = next(wheels.glob("sumo_hov-*.whl"))
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q", str(wheel)],
                   check=True, capture_output=True)  # fmt: skip
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = subprocess.run([python, "-c", "import sumo_hov; print(sumo_hov.__file__)"], cwd=work,
                           capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert str(env_dir) in where
    run = subprocess.run([python, "-m", "sumo_hov", "reproduce", "fig3", "--quick", "--seeds", "1", "--jobs", "2",
                          "--out", "out"], cwd=work, capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    assert (work / "out" / "fig3-quick" / "figures" / "fig3.png").is_file()
