"""Scenario loading and validation."""

import dataclasses
import tomllib
from pathlib import Path

import pytest

from sumo_hov.model.params import ConfigError, ModelParams
from sumo_hov.scenario.config import (
    SECTIONS,
    Geometry,
    RunSettings,
    Scenario,
    key_docs,
    load_scenario,
    parse_assignment,
    resolve_key,
    scenario_from_mapping,
    to_toml,
)

ROOT = Path(__file__).resolve().parents[2]


def test_defaults_are_table_1_and_the_fig_3_setting():
    s = Scenario()
    m = s.model
    assert (m.alpha, m.h, m.k, m.tau, m.xi, m.d_max, m.a_max) == (2.0, 1.0, 1.0, 0.5, 0.6, 2.0, 3.0)
    assert m.D == 7.5
    assert (s.geometry.merge_length, s.geometry.hold_x) == (500.0, -150.0)
    assert (s.demand.l_plat, s.demand.n_plat, m.v_max, m.t_v) == (5.0, 6, 38.0, 2.5)


def test_shipped_default_scenario_file_equals_the_embedded_default():
    assert load_scenario(ROOT / "scenarios" / "default.toml") == Scenario()


def _is_sweep(path: Path) -> bool:
    return "grid" in tomllib.loads(path.read_text(encoding="utf-8"))


@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").glob("*.toml")), ids=lambda p: p.name)
def test_every_shipped_scenario_and_sweep_file_loads_with_every_run_valid(path):
    from sumo_hov.experiments.sweep import load_sweep

    if _is_sweep(path):
        sweep = load_sweep(path)
        runs = sweep.runs()
        assert len(runs) == len(sweep.labelled_points()) * sweep.seeds >= 2
        assert len({run.run_id for run in runs}) == len(runs)
    else:
        assert isinstance(load_scenario(path), Scenario)


def test_validation_runs_in_post_init():
    with pytest.raises(ConfigError, match=r"model.d_max"):
        ModelParams(d_max=-1.0)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"t_v": -0.5}, r"model.t_v: -0.5 s is out of range"),
        ({"t_v": "fast"}, r"model.t_v: expected float"),
        ({"n_plat": 1}, r"demand.n_plat"),
        ({"n_plat": 2.5}, r"demand.n_plat: expected int"),
        ({"merge_length": 0}, r"geometry.merge_length"),
        ({"hold_x": 10.0}, r"geometry.hold_x"),
        ({"hold_x": -1500.0}, r"geometry.hold_x"),
        ({"duration": 0}, r"run.duration"),
        ({"backend": "gui"}, r"run.backend"),
        ({"eq14_with_d": 1}, r"model.eq14_with_d: expected bool"),
        ({"decision_interval": 0.15}, r"run.decision_interval"),
        ({"bogus": 1}, r"bogus: unknown key"),
        ({"model.h2": 1}, r"model.h2: unknown key"),
    ],
)
def test_invalid_values_name_the_key(values, message):
    with pytest.raises(ConfigError, match=message):
        Scenario().with_values(values)


def test_integers_are_accepted_for_float_keys():
    assert Scenario().with_values({"t_v": 2}).model.t_v == 2.0


def test_bare_and_qualified_keys_resolve_alike():
    assert resolve_key("t_v") == resolve_key("model.t_v") == ("model", "t_v")
    assert resolve_key("merge_length") == ("geometry", "merge_length")


def test_no_bare_key_is_ambiguous_today():
    names = [f.name for cls in SECTIONS.values() for f in dataclasses.fields(cls)]
    assert len(names) == len(set(names))


def test_toml_tables_and_bare_keys_can_be_mixed():
    s = scenario_from_mapping({"t_v": 1.0, "demand": {"n_plat": 2}, "run": {"seed": 7}})
    assert (s.model.t_v, s.demand.n_plat, s.run.seed) == (1.0, 2, 7)


def test_unknown_table_is_an_error():
    with pytest.raises(ConfigError, match=r"\[modle\]: unknown table"):
        scenario_from_mapping({"modle": {"t_v": 1.0}})


def test_resolved_scenario_round_trips_through_toml(tmp_path):
    s = Scenario().with_values({"t_v": 1.5, "seed": 9, "backend": "traci", "eq14_with_d": False})
    path = tmp_path / "s.toml"
    path.write_text(to_toml(s))
    assert load_scenario(path) == s


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t_v = ", "invalid TOML"),
        ("[model]\nt_v = 'x'", "model.t_v: expected float"),
        ("speed = 3", "speed: unknown key"),
    ],
)
def test_file_errors_name_the_file(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as err:
        load_scenario(path)
    assert str(path) in str(err.value)


def test_missing_file_and_directory_are_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="is a directory"):
        load_scenario(tmp_path)


def test_empty_file_is_an_error(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text("# nothing here\n")
    with pytest.raises(ConfigError, match="defines no keys"):
        load_scenario(path)


def test_upstream_must_be_long_enough_for_the_release_rule():
    with pytest.raises(ConfigError, match="geometry.upstream_length"):
        Scenario().with_values({"t_v": 20.0})
    Scenario().with_values({"t_v": 20.0, "upstream_length": 1500.0})


def test_set_assignments_parse_toml_values_and_bare_words():
    assert parse_assignment("t_v=2.5") == ("t_v", 2.5)
    assert parse_assignment("run.backend=traci") == ("run.backend", "traci")
    assert parse_assignment("eq14_with_d=false") == ("eq14_with_d", False)
    with pytest.raises(ConfigError, match="expected key=value"):
        parse_assignment("t_v")
    with pytest.raises(ConfigError, match="unknown key"):
        parse_assignment("tv=1")


def test_run_settings_reject_a_decision_interval_shorter_than_a_step():
    with pytest.raises(ConfigError):
        RunSettings(step_length=0.1, decision_interval=0.05)


def test_geometry_relations_are_checked():
    with pytest.raises(ConfigError, match="hold_x"):
        Geometry(hold_x=-600.0, upstream_length=500.0)


def test_key_documentation_is_complete_and_current():
    docs = key_docs()
    for section, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            assert f"`{section}.{f.name}`" in docs
    assert docs in (ROOT / "docs" / "SCENARIOS.md").read_text(), "regenerate with: sumo-hov keys"


def test_the_readme_metrics_table_is_the_registrys():
    from sumo_hov.analysis.registry import markdown_table

    assert markdown_table() in (ROOT / "README.md").read_text(), (
        "copy sumo_hov.analysis.registry.markdown_table() into README"
    )


def test_the_cli_table_the_sweep_columns_and_the_report_come_from_the_registry():
    from sumo_hov.analysis import plots
    from sumo_hov.analysis.registry import METRICS, keys
    from sumo_hov.cli import run as cli
    from sumo_hov.experiments import batch

    assert [row[0] for row in cli.TABLE] == [m.key for m in METRICS if m.cli]
    assert keys("sweep") == batch.METRICS and "t_ave_s" in batch.METRICS and "wall_time_s" not in batch.METRICS
    assert [key for key, _, _ in plots.REPORT_METRICS] == list(keys("report"))


def test_a_scenario_path_with_a_nul_byte_is_a_config_error_not_a_crash():
    with pytest.raises(ConfigError, match="cannot read"):
        load_scenario("s\x00.toml")


def test_the_ablation_switches_at_their_defaults_leave_every_run_id_as_it_was():
    """Decisions 1, 2, 14, 21 and the time integration: neutral keys, so sweeps recorded before
    they existed keep their rows."""
    identity = Scenario().identity()
    for section, key in (("model", "gap_reading"), ("model", "min_gap_with_d"), ("model", "region_pair"),
                         ("model", "open_lane_release"), ("run", "integration")):  # fmt: skip
        assert key not in identity.get(section, {})
        other = {"gap_reading": "spacing", "min_gap_with_d": False, "region_pair": "released",
                 "open_lane_release": False, "integration": "first_order"}[key]  # fmt: skip
        assert key in Scenario().with_values({f"{section}.{key}": other}).identity()[section]
