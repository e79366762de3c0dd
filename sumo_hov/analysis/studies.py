"""Paired comparisons over a sweep: the step-length convergence study and the ablation of
the paper's ambiguous passages (docs/MODEL.md, docs/REPRODUCTION.md).

Both compare runs that share a seed (the demand is the same), so the differences are
paired: for each seed the metric of a case minus that of its reference, then the mean
of those differences over the seeds with its standard error (sd / sqrt(n)). Relative
figures divide by the reference's mean.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

CONVERGENCE_METRICS = ("t_ave_s", "d_tot", "a_tot", "merge_rate_per_s")
CONVERGENCE_LIMITS = {
    # metric: (largest |relative change| from 0.1 to 0.05 s, from 0.05 to 0.025 s)
    "t_ave_s": (0.05, 0.03),
    "d_tot": (0.05, 0.03),
    "merge_rate_per_s": (0.005, 0.005),
}
"""The criteria of the convergence study (issue 10); a_tot is reported without a limit."""

ABLATION_METRICS = ("t_ave_s", "d_tot", "a_tot", "merge_rate_per_s", "appendix_a_brakings", "failed_merges")


@dataclass(frozen=True)
class PairedEffect:
    """Mean over seeds of (case - reference), its standard error, and both relative to the reference."""

    n: int
    reference: float
    diff: float
    se: float

    @property
    def rel(self) -> float:
        return self.diff / self.reference if self.reference else math.nan

    @property
    def rel_se(self) -> float:
        return self.se / abs(self.reference) if self.reference else math.nan


def paired_effect(ref: pd.Series, case: pd.Series) -> PairedEffect:
    """Paired effect of ``case`` against ``ref``, both indexed by seed (seeds in both only)."""
    both = pd.concat([ref.rename("ref"), case.rename("case")], axis=1).apply(pd.to_numeric, errors="coerce").dropna()
    n = len(both)
    d = both["case"] - both["ref"]
    se = float(d.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    return PairedEffect(n, float(both["ref"].mean()) if n else math.nan, float(d.mean()) if n else math.nan, se)


def _by_seed(results: pd.DataFrame, where: dict, metric: str) -> pd.Series:
    done = results[results["status"] == "done"]
    mask = pd.Series(True, index=done.index)
    for key, value in where.items():
        mask &= done[key] == value
    return done.loc[mask].set_index("seed")[metric]


def _pct(effect: PairedEffect) -> str:
    return f"{100 * effect.rel:+.2f} ± {100 * effect.rel_se:.2f}%"


def convergence_table(results: pd.DataFrame) -> tuple[pd.DataFrame, bool]:
    """Paired relative changes between successive step lengths, per T_v, and whether every
    criterion of ``CONVERGENCE_LIMITS`` holds (on the mean change)."""
    steps = sorted(results["step_length"].unique(), reverse=True)
    rows, ok = [], True
    for t_v in sorted(results["t_v"].unique()):
        for pair, (coarse, fine) in enumerate(zip(steps, steps[1:], strict=False)):
            row = {"t_v": t_v, "from_step_s": coarse, "to_step_s": fine}
            for metric in CONVERGENCE_METRICS:
                eff = paired_effect(
                    _by_seed(results, {"t_v": t_v, "step_length": coarse}, metric),
                    _by_seed(results, {"t_v": t_v, "step_length": fine}, metric),
                )
                row.update({"n": eff.n, f"{metric}": eff.reference, f"{metric}_rel": eff.rel,
                            f"{metric}_rel_se": eff.rel_se})  # fmt: skip
                limits = CONVERGENCE_LIMITS.get(metric)
                if limits is not None:
                    limit = limits[min(pair, 1)]  # the coarsest pair has the looser limit
                    row[f"{metric}_limit"] = limit
                    ok &= abs(eff.rel) < limit
            rows.append(row)
    return pd.DataFrame(rows), bool(ok)


def convergence_markdown(table: pd.DataFrame, ok: bool) -> str:
    """The convergence table as Markdown (relative paired change ± standard error)."""
    lines = [
        "| T_v [s] | step [s] | n | t_ave | d_tot | a_tot | merge rate |",
        "|---|---|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        cells = [
            f"{100 * r[f'{m}_rel']:+.2f} ± {100 * r[f'{m}_rel_se']:.2f}%"
            + (f" (< {100 * r[f'{m}_limit']:g}%)" if f"{m}_limit" in r and not pd.isna(r[f"{m}_limit"]) else "")
            for m in ("t_ave_s", "d_tot", "a_tot", "merge_rate_per_s")
        ]
        lines.append(
            f"| {r['t_v']:g} | {r['from_step_s']:g} → {r['to_step_s']:g} | {int(r['n'])} | " + " | ".join(cells) + " |"
        )
    lines.append("")
    lines.append(f"Criteria {'hold' if ok else 'FAIL'}: paired mean change within the limit in brackets; "
                 "± is the standard error of the paired mean.")  # fmt: skip
    return "\n".join(lines) + "\n"


def ablation_table(results: pd.DataFrame, reference: str = "default") -> pd.DataFrame:
    """Paired effect of each variant against ``reference`` at each T_v."""
    rows = []
    for t_v in sorted(results["t_v"].unique()):
        for variant in [v for v in dict.fromkeys(results["variant"]) if v != reference]:
            row = {"t_v": t_v, "variant": variant}
            for metric in ABLATION_METRICS:
                eff = paired_effect(
                    _by_seed(results, {"t_v": t_v, "variant": reference}, metric),
                    _by_seed(results, {"t_v": t_v, "variant": variant}, metric),
                )
                row["n"] = eff.n
                for name, value in (("ref", eff.reference), ("diff", eff.diff), ("se", eff.se),
                                    ("rel", eff.rel), ("rel_se", eff.rel_se)):  # fmt: skip
                    row[f"{metric}_{name}"] = value
            rows.append(row)
    return pd.DataFrame(rows)


def ablation_markdown(table: pd.DataFrame) -> str:
    """The ablation table as Markdown: relative paired effect ± standard error per metric."""
    lines = [
        "| variant | T_v [s] | n | t_ave | d_tot | a_tot | merge rate | App. A brakings / run | failed merges / run |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        rel = [f"{100 * r[f'{m}_rel']:+.2f} ± {100 * r[f'{m}_rel_se']:.2f}%" for m in ABLATION_METRICS[:4]]
        absolute = [
            f"{r[f'{m}_ref']:.1f} → {r[f'{m}_ref'] + r[f'{m}_diff']:.1f}"
            for m in ("appendix_a_brakings", "failed_merges")
        ]
        lines.append(f"| {r['variant']} | {r['t_v']:g} | {int(r['n'])} | " + " | ".join(rel + absolute) + " |")
    lines += ["", "Relative paired effect against the default; ± is the standard error of the paired mean."]
    return "\n".join(lines) + "\n"
