"""The tables of docs/REPRODUCTION.md from the result tables in this folder:
``python docs/results/tables.py`` prints them as Markdown (run from the checkout)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

HERE = Path(__file__).parent


def pm(mean: float, half: float, fmt: str) -> str:
    return f"{mean:{fmt}} ± {half:{fmt}}" if not math.isnan(half) else f"{mean:{fmt}}"


def point_table(summary: pd.DataFrame, keys: list[str]) -> str:
    cols = [("t_ave_s", ".4f"), ("a_tot", ".4f"), ("d_tot", ".4f"), ("merge_rate_per_s", ".4f"), ("mean_wait_s", ".1f")]
    head = [*keys, "n", "t_ave [s]", "a_tot [m/s²]", "d_tot [m/s²]", "merge rate [1/s]", "wait [s]", "v_m [m/s]",
            "inflow [veh/s]", "App. A / run", "collisions", "failed / run"]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in summary.sort_values(keys).iterrows():
        cells = [f"{r[k]:g}" for k in keys] + [str(int(r["n"]))]
        cells += [pm(r[m], r[f"{m}_ci95"], f) for m, f in cols]
        cells += [f"{r['entry_speed_mps']:.2f}", pm(r["inflow_veh_per_s"], r["inflow_veh_per_s_ci95"], ".4f"),
                  f"{r['appendix_a_brakings']:.1f}", f"{r['collisions']:.0f}", f"{r['failed_merges']:.2f}"]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def before_after(old: pd.DataFrame, new: pd.DataFrame, t_vs=(0.0, 2.5, 3.0)) -> str:
    lines = ["| T_v [s] | | t_ave [s] | a_tot [m/s²] | d_tot [m/s²] | merge rate [1/s] | wait [s] | v_m [m/s] |",
             "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for t_v in t_vs:
        for name, frame in (("before", old), ("after", new)):
            r = frame[frame["t_v"] == t_v].iloc[0]
            cells = [pm(r[m], r[f"{m}_ci95"], f) for m, f in
                     (("t_ave_s", ".4f"), ("a_tot", ".4f"), ("d_tot", ".4f"), ("merge_rate_per_s", ".4f"),
                      ("mean_wait_s", ".1f"))]  # fmt: skip
            lines.append(f"| {t_v:g} | {name} | " + " | ".join(cells) + f" | {r['entry_speed_mps']:.2f} |")
    return "\n".join(lines) + "\n"


def paired_vs(results: pd.DataFrame, ref_tv: float, metric: str) -> str:
    """Paired mean difference (and its standard deviation) of each T_v against ref_tv."""
    done = results[results["status"] == "done"]
    ref = done[done["t_v"] == ref_tv].set_index("seed")[metric]
    out = []
    for t_v in sorted(done["t_v"].unique()):
        if t_v == ref_tv:
            continue
        d = (done[done["t_v"] == t_v].set_index("seed")[metric] - ref).dropna()
        out.append(
            f"T_v = {t_v:g}: {d.mean():+.5f} (sd {d.std(ddof=1):.5f}, se {d.std(ddof=1) / math.sqrt(len(d)):.5f})"
        )
    return "; ".join(out)


def ratio_table(summary: pd.DataFrame) -> str:
    """Per v_max: T_v = 2.5 over T_v = 0 for t_ave, d_tot, a_tot (paired means)."""
    lines = ["| v_max | t_ave(2.5)/t_ave(0) | d_tot(2.5)/d_tot(0) | a_tot(2.5)/a_tot(0) |", "|---|---|---|---|"]
    for v in sorted(summary["v_max"].unique()):
        s = summary[summary["v_max"] == v].set_index("t_v")
        ratios = [f"{s.loc[2.5, m] / s.loc[0.0, m]:.3f}" for m in ("t_ave_s", "d_tot", "a_tot")]
        lines.append(f"| {v:g} | " + " | ".join(ratios) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    new3 = pd.read_csv(HERE / "fig3_summary.csv")
    print("## Fig. 3\n\n" + point_table(new3, ["t_v"]))
    old = HERE / "before" / "fig3_summary.csv"
    if old.exists():
        print("## before / after\n\n" + before_after(pd.read_csv(old), new3))
    r3 = pd.read_csv(HERE / "fig3_results.csv")
    for metric in ("t_ave_s", "d_tot", "a_tot", "merge_rate_per_s"):
        print(f"paired vs 2.5, {metric}: {paired_vs(r3, 2.5, metric)}\n")
    for fig in ("fig4", "fig5"):
        path = HERE / f"{fig}_summary.csv"
        if path.exists():
            s = pd.read_csv(path)
            print(f"## {fig}\n\n" + point_table(s, ["v_max", "t_v"]) + "\n" + ratio_table(s))
