"""No path to a traceback from malformed input (issue #13): Hypothesis generates scenario and
sweep files (random keys, types, non-finite numbers, wrong tables, random bytes) and ``--set``
values, and every command must exit 0 or 2 — 2 with one line on stderr and nothing written.

The simulation itself is replaced by a stub (these tests check the input stage, not SUMO): a
valid input reaches it and exits 0."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sumo_hov.cli import app as cli
from sumo_hov.cli import run as run_command
from sumo_hov.cli import sweep as sweep_command

KEYS = ["t_v", "v_max", "alpha", "h", "k", "tau", "d_max", "a_max", "l_plat", "n_plat", "duration", "seed",
        "step_length", "merge_length", "hold_x", "ramp_veh_per_h", "backend", "refill", "speed"]  # fmt: skip
SECTIONS = ["model", "demand", "geometry", "run", "modle"]

scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.booleans(),
    st.text(max_size=30),
    st.sampled_from([0.0, -1.0, 2.5, 1e308, -1e-308, 20.0, 0.1]),
)
values = st.one_of(scalars, st.lists(scalars, max_size=4))


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    return "[" + ", ".join(_toml_value(v) for v in value) + "]"


@st.composite
def toml_documents(draw, top_keys=()):
    """TOML text: bare keys, tables (known and unknown), sometimes a table given as a value."""
    lines = []
    for key in draw(st.lists(st.sampled_from([*KEYS, *top_keys]), max_size=3, unique=True)):
        lines.append(f"{key} = {_toml_value(draw(values))}")
    for section in draw(st.lists(st.sampled_from([*SECTIONS, "grid", "set", "quick"]), max_size=3, unique=True)):
        if draw(st.booleans()):
            lines.append(f"{section} = {_toml_value(draw(values))}")
            continue
        lines.append(f"[{section}]")
        for key in draw(st.lists(st.sampled_from(KEYS), max_size=3, unique=True)):
            lines.append(f"{key} = {_toml_value(draw(values))}")
    return "\n".join(lines) + "\n"


raw_files = st.one_of(toml_documents(), st.binary(max_size=200).map(lambda b: b.decode("latin-1")))


def _run(argv, monkeypatch, capsys, tmp_path: Path) -> tuple[int, str]:
    import sumo_hov.experiments.batch
    import sumo_hov.experiments.runner

    monkeypatch.setattr(sumo_hov.experiments.runner, "run_scenario", _stub_run)
    monkeypatch.setattr(sumo_hov.experiments.batch, "run_sweep", _stub_sweep)
    monkeypatch.chdir(tmp_path)
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    return code, capsys.readouterr().err


def _stub_run(scenario, out, **kw):
    return {"backend": "stub", "invariant_violations": 0}


def _stub_sweep(sweep, out, **kw):
    sweep.runs()  # every run's scenario is valid
    return {"runs": 0, "ran": 0, "kept": 0, "failed": 0}


SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@SETTINGS
@given(text=raw_files)
def test_run_on_any_scenario_file_exits_0_or_2_and_writes_nothing_on_2(text, tmp_path, monkeypatch, capsys):
    folder = Path(tempfile.mkdtemp(dir=tmp_path))  # a fresh folder per example
    (folder / "s.toml").write_bytes(text.encode("utf-8", "surrogateescape"))
    out = folder / "out"
    monkeypatch.setattr(run_command, "format_table", lambda result: "")
    code, err = _run(["run", "s.toml", "--out", str(out)], monkeypatch, capsys, folder)
    assert code in (0, 2), err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and len(err) < 600 and not out.exists()


@SETTINGS
@given(pairs=st.lists(st.tuples(st.sampled_from([*KEYS, "model.t_v", "run.seed", "x.y"]), values), max_size=3))
def test_run_with_any_set_values_exits_0_or_2(pairs, tmp_path, monkeypatch, capsys):
    out = Path(tempfile.mkdtemp(dir=tmp_path)) / "out"
    monkeypatch.setattr(run_command, "format_table", lambda result: "")
    argv = ["run", "--out", str(out)]
    for key, value in pairs:
        argv += ["--set", f"{key}={_toml_value(value)}"]
    code, err = _run(argv, monkeypatch, capsys, tmp_path)
    assert code in (0, 2), err
    if code == 2:
        assert len(err.strip().splitlines()) <= 3 and len(err) < 800 and not out.exists()


@SETTINGS
@given(text=st.one_of(toml_documents(top_keys=("base", "seeds", "base_seed", "timeout_s", "figure")), raw_files))
def test_sweep_on_any_sweep_file_exits_0_or_2_and_writes_nothing_on_2(text, tmp_path, monkeypatch, capsys):
    folder = Path(tempfile.mkdtemp(dir=tmp_path))  # a fresh folder per example
    (folder / "s.toml").write_bytes(text.encode("utf-8", "surrogateescape"))
    out = folder / "out"
    monkeypatch.setattr(sweep_command, "sweep_and_plot", lambda sweep, out, args: 0)
    code, err = _run(["sweep", "s.toml", "--out", str(out)], monkeypatch, capsys, folder)
    assert code in (0, 2), err
    if code == 2:
        assert len(err.strip().splitlines()) == 1 and len(err) < 600 and not out.exists()


@SETTINGS
@given(files=st.dictionaries(st.sampled_from(["summary.parquet", "results.parquet", "sweep.toml", "plan.json",
                                              "rows/a.json"]),
                             st.one_of(st.binary(max_size=300),
                                       st.sampled_from([b'{"keys": ["t_v"], "runs": [{"run_id": "a", "t_v": 1}]}',
                                                        b'{"run_id": "a", "status": "done", "t_v": "x"}',
                                                        b"[grid]\nt_v = [1.0]\n", b"{}", b"[]"])),
                             max_size=5))  # fmt: skip
@pytest.mark.parametrize("command", ["plot", "report"])
def test_plot_and_report_on_any_folder_exit_2_without_a_traceback(command, files, tmp_path, monkeypatch, capsys):
    folder = Path(tempfile.mkdtemp(dir=tmp_path))  # a fresh folder per example
    for name, data in files.items():
        (folder / name).parent.mkdir(exist_ok=True)
        (folder / name).write_bytes(data)
    code, err = _run([command, str(folder)], monkeypatch, capsys, tmp_path)
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and len(err) < 600


WORDS = ["run", "sweep", "plot", "report", "reproduce", "keys", "networks", "sites", "optimise", "--param", "t_v",
         "--range", "--metric", "fig3", "all", "ablation",
         "--jobs", "-1", "0", "2", "--seeds", "--out", "out", "--set", "t_v=nan", "--dask", "tcp://x:1", "htp://x",
         "--quick", "--av-lanes", "lane_0", "nope.net.xml", "--duration", "-5", "--seed", "x", "--backend", "gui",
         "--json", "--strict", "--csv", "\x00", "é" * 3, "s.toml"]  # fmt: skip


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=st.lists(st.sampled_from(WORDS), min_size=1, max_size=6))
def test_any_command_line_exits_0_1_or_2_and_never_raises(argv, tmp_path, monkeypatch, capsys):
    """Random command lines over every command: a usage error is exit 2; nothing raises.
    (The stubs stand in for SUMO runs, sweeps and network builds.)"""
    import sumo_hov.scenario.network

    folder = Path(tempfile.mkdtemp(dir=tmp_path))
    (folder / "s.toml").write_text("[grid]\nt_v = [1.0]\n")
    monkeypatch.setattr(sweep_command, "sweep_and_plot", lambda sweep, out, args: 0)
    monkeypatch.setattr(run_command, "format_table", lambda result: "")
    monkeypatch.setattr(sumo_hov.scenario.network, "build_network", lambda spec, out: out / "hov.net.xml")
    code, err = _run(argv, monkeypatch, capsys, folder)
    assert code in (0, 1, 2), err
    assert "Traceback" not in err
