"""Bad input fails loudly (exit 2, one line, nothing written); SUMO failures name the stage."""

from pathlib import Path

import pytest

from sumo_hov.cli.app import main
from sumo_hov.experiments.runner import INCOMPLETE, RESULT, load_result
from sumo_hov.files import IncompleteRunError
from sumo_hov.sumo import netconvert as network

SCENARIO_CASES = {
    "string_for_float": ('t_v = "fast"', "model.t_v"),
    "float_for_int": ("[demand]\nn_plat = 2.5", "demand.n_plat"),
    "int_for_bool": ("eq14_with_d = 1", "model.eq14_with_d"),
    "nan": ("t_v = nan", "model.t_v"),
    "negative_merge_length": ("merge_length = -5.0", "geometry.merge_length"),
    "negative_downstream": ("[geometry]\ndownstream_length = -1.0", "geometry.downstream_length"),
    "hold_point_downstream": ("hold_x = 20.0", "geometry.hold_x"),
    "hold_point_off_the_mainline": ("hold_x = -1500.0", "geometry.hold_x"),
    "negative_t_v": ("t_v = -1.0", "model.t_v"),
    "one_gap_platoons": ("n_plat = 1", "demand.n_plat"),
    "zero_duration": ("[run]\nduration = 0", "run.duration"),
    "negative_duration": ("duration = -10.0", "run.duration"),
    "zero_step": ("step_length = 0.0", "run.step_length"),
    "unknown_backend": ('backend = "gui"', "run.backend"),
    "decision_not_a_multiple_of_step": ("decision_interval = 0.25", "run.decision_interval"),
    "upstream_too_short_for_release": ("t_v = 20.0", "geometry.upstream_length"),
    "unknown_bare_key": ("speed = 3", "speed: unknown key"),
    "unknown_key_in_table": ("[model]\nspeed = 3", "model.speed: unknown key"),
    "unknown_table": ("[modle]\nt_v = 1.0", "unknown table"),
    "value_for_a_table": ("model = 3", "model: expected a table"),
    "key_given_twice": ("t_v = 1.0\n[model]\nt_v = 2.0", "given twice"),
    "broken_toml": ("t_v = ", "invalid TOML"),
    "empty_file": ("", "defines no keys"),
}


@pytest.fixture
def quiet_dir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _assert_clean_usage_error(code, capsys, *needles, out: Path | None = None):
    err = capsys.readouterr().err
    assert code == 2
    line = err.strip()
    assert line.startswith("sumo-hov: error:") and "\n" not in line, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in line
    if out is not None:
        assert not out.exists()


SWEEP_CASES = {
    "no_grid": ("seeds = 2", "[grid]"),
    "grid_value_not_a_list": ("[grid]\nt_v = 1.0", "non-empty list"),
    "unknown_grid_key": ("[grid]\nt_vv = [1.0]", "t_vv: unknown key"),
    "zero_seeds": ("seeds = 0\n[grid]\nt_v = [1.0]", "seeds"),
    "bad_grid_value": ("[grid]\nt_v = [0.0, -2.0]", "model.t_v"),
    "broken_toml": ("[grid\nt_v = [1.0]", "invalid TOML"),
    "unknown_sweep_key": ("repeats = 3\n[grid]\nt_v = [1.0]", "unknown key"),
}

FILE_CASES = [("run", name, *case) for name, case in sorted(SCENARIO_CASES.items())] + [
    ("sweep", name, *case) for name, case in sorted(SWEEP_CASES.items())
]


@pytest.mark.parametrize(("command", "name", "text", "needle"), FILE_CASES, ids=[f"{c}-{n}" for c, n, *_ in FILE_CASES])
def test_a_malformed_file_is_a_clean_usage_error(command, name, text, needle, quiet_dir, capsys):
    path = quiet_dir / f"{name}.toml"
    path.write_text(text)
    out = quiet_dir / "out"
    code = main([command, str(path), "--out", str(out)])
    _assert_clean_usage_error(code, capsys, str(path), needle, out=out)
    assert not (quiet_dir / "runs").exists() and not (quiet_dir / "sweeps").exists()


def test_missing_scenario_file(quiet_dir, capsys):
    code = main(["run", "nope.toml", "--out", "o"])
    _assert_clean_usage_error(code, capsys, "nope.toml", "no such file", out=quiet_dir / "o")


def test_directory_instead_of_a_scenario_file(quiet_dir, capsys):
    (quiet_dir / "adir").mkdir()
    code = main(["run", "adir", "--out", "o"])
    _assert_clean_usage_error(code, capsys, "adir", "is a directory", out=quiet_dir / "o")


def test_unwritable_out(quiet_dir, capsys):
    code = main(["run", "--duration", "10", "--out", "/proc/sumo-hov-cannot-write-here"])
    _assert_clean_usage_error(code, capsys, "--out", "cannot write")


def test_out_below_a_file(quiet_dir, capsys):
    (quiet_dir / "f").write_text("x")
    code = main(["run", "--duration", "10", "--out", "f/sub"])
    _assert_clean_usage_error(code, capsys, "not a directory")


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--set", "tv=1"], "tv: unknown key"),
        (["--set", "t_v=minus"], "model.t_v"),
        (["--seed", "-3"], "run.seed"),
    ],
)
def test_bad_command_line_values(argv, needle, quiet_dir, capsys):
    code = main(["run", *argv, "--out", "o"])
    _assert_clean_usage_error(code, capsys, needle, out=quiet_dir / "o")


@pytest.mark.sumo
def test_a_missing_netconvert_names_the_network_stage_and_marks_the_run_incomplete(quiet_dir, capsys, monkeypatch):
    monkeypatch.setattr(network, "_netconvert_binary", lambda: "/nonexistent/netconvert")
    code = main(["run", "--duration", "10", "--out", "o"])
    err = capsys.readouterr().err
    assert code == 1 and "network stage failed" in err and "netconvert" in err and "Traceback" not in err
    assert (quiet_dir / "o" / INCOMPLETE).exists() and not (quiet_dir / "o" / RESULT).exists()
    with pytest.raises(IncompleteRunError, match="incomplete run"):
        load_result(quiet_dir / "o")


@pytest.mark.sumo
def test_a_sumo_exception_mid_run_names_the_step_and_marks_the_run_incomplete(quiet_dir, capsys, monkeypatch):
    from sumo_hov.sumo import session as sim

    real_step, calls = sim.Session.step, []

    def failing_step(self):
        calls.append(1)
        if len(calls) == 50:
            raise sim._backend_module("libsumo").TraCIException("connection lost")
        real_step(self)

    monkeypatch.setattr(sim.Session, "step", failing_step)
    code = main(["run", "--duration", "20", "--out", "o"])
    err = capsys.readouterr().err
    assert code == 1 and "simulation stage failed" in err and "step at t = 4.9 s" in err
    marker = quiet_dir / "o" / INCOMPLETE
    assert marker.exists() and "connection lost" in marker.read_text()
    assert not (quiet_dir / "o" / RESULT).exists()


@pytest.mark.sumo
def test_a_finished_run_is_complete_and_strict_passes(quiet_dir, capsys):
    assert main(["run", "--duration", "60", "--out", "o", "--strict", "--json"]) == 0
    assert not (quiet_dir / "o" / INCOMPLETE).exists()
    result = load_result(quiet_dir / "o")
    assert result["invariant_violations"] == 0


@pytest.mark.sumo
def test_strict_turns_a_counted_invariant_violation_into_exit_code_3(quiet_dir, capsys, monkeypatch):
    """The plumbing from the count to the exit code; the counting itself is
    tests/unit/test_invariants.py."""
    from sumo_hov.experiments import runner

    real = runner.invariants

    def broken(scenario, ctrl, collisions):
        return {**real(scenario, ctrl, collisions + 1), "invariant_violations": 1}

    monkeypatch.setattr(runner, "invariants", broken)
    assert main(["run", "--duration", "30", "--out", "o", "--strict"]) == 3
    assert "invariant violation" in capsys.readouterr().err


@pytest.mark.sumo
def test_a_killed_run_leaves_nothing_that_reads_as_complete(quiet_dir):
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "sumo_hov", "run", "--duration", "3000", "--out", "o"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 60
    while time.time() < deadline and not (quiet_dir / "o" / "hov.sumocfg").exists():
        time.sleep(0.1)
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (quiet_dir / "o" / INCOMPLETE).exists()
    with pytest.raises(IncompleteRunError):
        load_result(quiet_dir / "o")
