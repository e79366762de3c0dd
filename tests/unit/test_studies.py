"""Sweep variants and the paired studies (convergence, ablation), from synthetic tables."""

import math

import pandas as pd
import pytest
from helpers import VARIANTS

from sumo_hov.analysis.studies import ablation_table, convergence_markdown, convergence_table, paired_effect
from sumo_hov.analysis.tables import RESULTS
from sumo_hov.experiments.sweep import VARIANT, load_sweep
from sumo_hov.model.params import ConfigError


def _write(tmp_path, text):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return path


def test_variants_are_crossed_with_the_grid_and_labelled(tmp_path):
    sweep = load_sweep(_write(tmp_path, VARIANTS))
    runs = sweep.runs()
    assert len(runs) == 2 * 3 * 2
    assert {(r.scenario.model.t_v, r.variant) for r in runs} == {
        (t, v) for t in (0.0, 2.5) for v in ("default", "printed", "late_refill")
    }
    late = [r for r in runs if r.variant == "late_refill"]
    assert all(r.scenario.demand.refill == "merged" and r.scenario.model.brake_factor == 2.0 for r in late)
    assert all(r.scenario.model.eq14_with_d for r in runs if r.variant != "printed")
    assert sweep.table_keys() == ["t_v", VARIANT]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ('same = { refill = "gate" }', "same scenario"),  # the default value: a duplicate of `default`
        ("bad = { nope = 1 }", "variants.bad.nope: unknown key"),
        ("grid_too = { t_v = 1.0 }", "also a grid key"),
        ("not_a_table = 3", "table of tables"),
    ],
)
def test_invalid_or_duplicate_variants_are_rejected_up_front(tmp_path, extra, message):
    with pytest.raises(ConfigError, match=message):
        load_sweep(_write(tmp_path, VARIANTS + extra + "\n"))


def test_duplicate_grid_points_are_rejected_rather_than_run_into_one_folder(tmp_path):
    text = VARIANTS.split("[variants]")[0].replace("t_v = [0.0, 2.5]", "t_v = [1.0, 1.0]")
    with pytest.raises(ConfigError, match="same scenario"):
        load_sweep(_write(tmp_path, text))


def test_paired_effect_is_the_mean_of_per_seed_differences_with_its_standard_error():
    ref = pd.Series([1.0, 2.0, 3.0, 10.0], index=[11, 12, 13, 99])
    case = pd.Series([1.5, 2.1, 3.4], index=[11, 12, 13])  # seed 99 missing: not paired
    eff = paired_effect(ref, case)
    diffs = [0.5, 0.1, 0.4]
    assert eff.n == 3 and eff.reference == pytest.approx(2.0)
    assert eff.diff == pytest.approx(sum(diffs) / 3)
    assert eff.se == pytest.approx(pd.Series(diffs).std(ddof=1) / math.sqrt(3))
    assert eff.rel == pytest.approx(eff.diff / 2.0)


def _synthetic(step_effect: dict[float, float]) -> pd.DataFrame:
    """Runs whose metrics scale by (1 + step_effect[step]) with per-seed noise that pairs out."""
    rows = []
    for t_v in (0.0, 2.5):
        for seed, base in ((1, 1.0), (2, 1.3), (3, 0.8)):
            for step, eff in step_effect.items():
                scale = base * (1 + eff)
                rows.append({"t_v": t_v, "step_length": step, "seed": seed, "status": "done",
                             "t_ave_s": 0.05 * scale, "d_tot": 0.02 * scale, "a_tot": 0.04,
                             "merge_rate_per_s": 0.058})  # fmt: skip
    return pd.DataFrame(rows)


def test_convergence_holds_for_changes_within_the_limits_and_fails_beyond_them():
    table, ok = convergence_table(_synthetic({0.1: 0.0, 0.05: 0.04, 0.025: 0.06}))
    assert ok
    first = table[(table.t_v == 0.0) & (table.from_step_s == 0.1)].iloc[0]
    assert first["t_ave_s_rel"] == pytest.approx(0.04) and first["t_ave_s_limit"] == 0.05
    second = table[(table.t_v == 0.0) & (table.from_step_s == 0.05)].iloc[0]
    assert second["t_ave_s_rel"] == pytest.approx(1.06 / 1.04 - 1) and second["t_ave_s_limit"] == 0.03
    _, ok = convergence_table(_synthetic({0.1: 0.0, 0.05: 0.04, 0.025: 0.08}))  # 3.8% > 3%
    assert not ok
    assert "FAIL" in convergence_markdown(*convergence_table(_synthetic({0.1: 0.0, 0.05: 0.06, 0.025: 0.06})))


def test_ablation_gives_each_variant_against_the_default_at_each_t_v():
    frame = _synthetic({0.1: 0.0}).drop(columns="step_length")
    frame["variant"] = "default"
    other = frame.copy()
    other["variant"] = "printed"
    other["t_ave_s"] *= 1.1
    frame["appendix_a_brakings"] = other["appendix_a_brakings"] = 3
    frame["failed_merges"] = other["failed_merges"] = 0
    table = ablation_table(pd.concat([frame, other]))
    assert list(table["variant"]) == ["printed", "printed"] and list(table["t_v"]) == [0.0, 2.5]
    assert table["t_ave_s_rel"].tolist() == pytest.approx([0.1, 0.1])
    assert table["d_tot_rel"].tolist() == pytest.approx([0.0, 0.0])


def test_reproduce_writes_and_prints_the_study_table_of_a_sweep_folder(tmp_path, capsys):
    from sumo_hov.cli.reproduce import _write_study

    _synthetic({0.1: 0.0, 0.05: 0.01, 0.025: 0.012}).to_parquet(tmp_path / RESULTS)
    _write_study("convergence", tmp_path)
    printed = capsys.readouterr().out
    assert "| 2.5 | 0.05 → 0.025 | 3 |" in printed and "Criteria hold" in printed
    assert (tmp_path / "convergence.md").read_text() == printed
    assert len(pd.read_csv(tmp_path / "convergence.csv")) == 4
