"""``sumo-hov compare``: sumo-hov against SUMO's own merging, on the same network and demand.

Cases, each run on the same seeds (common random numbers: a seed fixes the mainline platoons
and the ramp demand, so every case sees the same demand):

1. SUMO's own merging (sumo_hov.experiments.baseline): one case per SUMO configuration;
2. the paper's method at T_v = 0;
3. at the scenario's T_v, and at every T_v of a short grid; the best of the grid (lowest mean
   t_ave) is marked, chosen on the same seeds (optimistic) or on ``select_seeds`` other seeds.

Every metric of every case comes from the same code over the same SUMO outputs: tripinfo for
t_ave and the ramp delay, SUMO's collision output and statistic output, and the observe-only
:class:`sumo_hov.analysis.observe.LaneAccounting` for a_tot, d_tot, merges, failed merges, the smallest
gap and brakings over d_max (fed through ``Session.lane_states``, for sumo-hov's runs after the
controller's step). The controller's own a_tot, d_tot, merges and smallest gap are kept too
(``hov_*`` columns), as a check.

Runs are independent processes through the sweep's executors (local pool or Dask), each
committed as a row file, so a killed comparison started again runs only the missing runs.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sumo_hov.model.params import ConfigError
from sumo_hov.scenario.config import Scenario, scenario_from_mapping
from sumo_hov.scenario.ids import MAIN_PREFIX, RAMP_PREFIX

SCENARIO_TV = "scenario"
DEFAULT_GRID = (0.0, 1.0, 2.0, 2.5, 3.0, 4.0)
DEFAULT_SUMO = ("sumo_krauss", "sumo_acc", "sumo_cacc")
STATISTICS = "statistics.xml"
RESULTS, TABLE, FIGURE = "results.parquet", "table.parquet", "compare"
SELECT_SEED_OFFSET = 1_000_003
"""Selection seeds are derived from base_seed + this (disjoint from the evaluation seeds)."""

METRICS: tuple[tuple[str, str, str], ...] = (
    ("t_ave_s", "t_ave [s]", ".3f"),
    ("a_tot", "a_tot [m/s²]", ".4f"),
    ("d_tot", "d_tot [m/s²]", ".4f"),
    ("merge_rate_per_s", "merge rate [1/s]", ".4f"),
    ("ramp_delay_s", "ramp delay [s]", ".1f"),
    ("failed_merges", "failed merges", ".1f"),
    ("collisions", "collisions", ".1f"),
    ("emergency_brakings", "SUMO emergency brakings", ".1f"),
    ("hard_brakings", "brakings > d_max", ".1f"),
    ("min_gap_m", "smallest gap [m]", ".2f"),
    ("mainline_not_inserted", "mainline not inserted", ".1f"),
)
"""The compared metrics: key, column label, format (docs/BASELINES.md defines each)."""
BULKY = ("tripinfo.xml", "hov.rou.xml", "ramp.rou.xml", "collisions.xml", STATISTICS)


@dataclass(frozen=True)
class Case:
    """One compared method."""

    name: str
    kind: str
    """``sumo`` (SUMO's own merging) or ``hov`` (the paper's method)."""
    method: str = ""
    """The SUMO configuration (sumo_hov.experiments.baseline.METHODS) of a ``sumo`` case."""
    t_v: float = math.nan
    """T_v of a ``hov`` case [s]."""


@dataclass(frozen=True)
class Comparison:
    """A validated comparison: the base scenario, the cases and the seeds."""

    base: Scenario
    seeds: int
    base_seed: int = 1
    grid: tuple[float, ...] = DEFAULT_GRID
    sumo: tuple[str, ...] = DEFAULT_SUMO
    select_seeds: int = 0
    """0: the best T_v is chosen on the evaluation seeds (biased optimistically)."""
    keep_runs: bool = False
    """Keep every file of the first evaluation seed's run of each case."""
    fcd: bool = False
    """With keep_runs: SUMO's FCD of the ramp and the merge region in those runs."""
    cases: tuple[Case, ...] = field(init=False)

    def __post_init__(self) -> None:
        from sumo_hov.experiments.baseline import METHODS

        if isinstance(self.seeds, bool) or not isinstance(self.seeds, int) or self.seeds < 1:
            raise ConfigError(f"--seeds: expected a whole number >= 1, got {self.seeds!r}")
        if isinstance(self.base_seed, bool) or not isinstance(self.base_seed, int) or self.base_seed < 0:
            raise ConfigError(f"--base-seed: expected a whole number >= 0, got {self.base_seed!r}")
        if self.select_seeds < 0:
            raise ConfigError(f"--select-seeds: expected a whole number >= 0, got {self.select_seeds}")
        unknown = [m for m in self.sumo if m not in METHODS]
        if unknown:
            raise ConfigError(f"--sumo: unknown configuration {unknown[0]!r} (known: {', '.join(METHODS)})")
        grid = sorted({float(v) for v in (*self.grid, 0.0, self.base.model.t_v)})
        for t_v in grid:
            try:
                self.base.with_values({"model.t_v": t_v})  # validated: range, the release rule's reach
            except ConfigError as err:
                raise ConfigError(f"--tv-grid: {err}") from None
        cases = [Case(name, "sumo", method=name) for name in dict.fromkeys(self.sumo)]
        cases += [Case(f"hov_tv{t_v:g}", "hov", t_v=t_v) for t_v in grid]
        object.__setattr__(self, "grid", tuple(grid))
        object.__setattr__(self, "cases", tuple(cases))

    def seed_list(self, role: str = "evaluation") -> list[int]:
        from sumo_hov.experiments.sweep import derive_seeds

        if role == "evaluation":
            return derive_seeds(self.base_seed, self.seeds)
        chosen = derive_seeds(self.base_seed + SELECT_SEED_OFFSET, self.select_seeds + self.seeds)
        evaluation = set(self.seed_list())
        return [s for s in chosen if s not in evaluation][: self.select_seeds]

    def scenario(self, case: Case, seed: int) -> Scenario:
        values: dict[str, Any] = {"run.seed": seed}
        if case.kind == "hov":
            values["model.t_v"] = case.t_v
        return self.base.with_values(values)

    def specs(self, out: Path) -> list[dict[str, Any]]:
        """Every run: its spec for the sweep's executors (``sumo_hov.experiments.worker``)."""
        specs = []
        roles = [("evaluation", self.seed_list())]
        if self.select_seeds:
            roles.append(("selection", self.seed_list("selection")))
        for role, seeds in roles:
            for case in self.cases:
                if role == "selection" and case.kind != "hov":
                    continue
                for index, seed in enumerate(seeds):
                    scenario = self.scenario(case, seed)
                    rid = case_run_id(case, scenario)
                    keep = self.keep_runs and role == "evaluation" and index == 0
                    specs.append({
                        "scenario": scenario.to_dict(),
                        "out": str(out / "runs" / rid),
                        "keep_files": keep,
                        "compare": {"kind": case.kind, "method": case.method, "fcd": keep and self.fcd},
                        "row": {"run_id": rid, "case": case.name, "kind": case.kind, "method": case.method,
                                "t_v": case.t_v, "role": role, "seed_index": index, "seed": seed},
                    })  # fmt: skip
        return specs


def case_run_id(case: Case, scenario: Scenario) -> str:
    """A stable id of a run: the hash of its case and resolved scenario (neutral keys at their
    defaults left out, as for sweep runs, so a key added later keeps recorded runs valid)."""
    text = json.dumps({"kind": case.kind, "method": case.method, "scenario": scenario.identity()}, sort_keys=True)
    return "c" + hashlib.sha256(text.encode()).hexdigest()[:15]


# --- one run (in the worker process) ----------------------------------------------------------
def observer_for(scenario: Scenario):
    """The observe-only accounting of a run on the generated network, and the per-step call
    that feeds it from a session."""
    from sumo_hov.analysis.observe import LaneAccounting
    from sumo_hov.scenario.network import NetworkSpec, merge_site

    site = merge_site(NetworkSpec(scenario.geometry))
    p = scenario.model
    av = dict(site.av_lanes)
    lanes = {**av, **{lane: x + site.s0 for lane, x in site.ramp_lanes.items()}}
    accounting = LaneAccounting(scenario.run.step_length, p.vehicle_length, p.d_max, frozenset(site.accel_lanes),
                                ramp_prefix=RAMP_PREFIX)  # fmt: skip

    def observe(session) -> None:
        rows = session.lane_states(lanes)
        accounting.step([(v, s, u) for v, lane, s, u in rows if lane in av],
                        [(v, lane, u) for v, lane, s, u in rows if lane not in av])  # fmt: skip

    return accounting, observe


def ramp_delays(scenario: Scenario, ramp: list[tuple[str, float, float, float]]) -> list[float]:
    """Each completed ramp trip's delay: its timeLoss from standing at x_g, plus, for finite
    ramp demand, the time from its arrival at the ramp (the same Poisson arrivals under every
    case; ``ramp.<i>`` is the i-th) to its departure at x_g. An unlimited queue has no arrival
    times: there the delay is the timeLoss alone."""
    from sumo_hov.scenario.demand import ramp_arrivals, streams

    run, demand = scenario.run, scenario.demand
    if demand.ramp_veh_per_h <= 0:
        return [loss for _, loss, _, _ in ramp]
    arrivals = ramp_arrivals(run.duration, demand.ramp_veh_per_h, streams(run.seed)["ramp"])
    return [loss + max(0.0, depart - float(arrivals[int(vid.rpartition(".")[2])])) for vid, loss, depart, _ in ramp]


def common_metrics(scenario: Scenario, out: Path, accounting) -> dict[str, Any]:
    """The compared metrics of a finished run, by one code path for every case."""
    from sumo_hov.experiments.runner import COLLISIONS, TRIPINFO
    from sumo_hov.model.stats import mean_or_nan
    from sumo_hov.scenario.demand import platoon_schedule, streams
    from sumo_hov.sumo.outputs import count_collisions, read_trips, sumo_statistics

    t_max, v_max = scenario.run.duration, scenario.model.v_max
    schedule = platoon_schedule(t_max, scenario.demand, scenario.model, streams(scenario.run.seed)["mainline"])
    inserted = sum(vid.startswith(MAIN_PREFIX) for vid in accounting.seen.av_ids)
    main = read_trips(out / TRIPINFO, MAIN_PREFIX, v_max).completed()
    ramp = read_trips(out / TRIPINFO, RAMP_PREFIX, v_max).completed().records()
    return {
        "t_ave_s": mean_or_nan(main.time_loss + main.depart_delay),
        "completed_trips": len(main.ids),
        "max_depart_delay_s": float(main.depart_delay.max()) if main.depart_delay.size else 0.0,
        "mainline_not_inserted": len(schedule.times) - inserted,
        "ramp_delay_s": mean_or_nan(ramp_delays(scenario, ramp)),
        "ramp_trips": len(ramp),
        "collisions": count_collisions(out / COLLISIONS),
        **sumo_statistics(out / STATISTICS),
        **accounting.metrics(t_max),
        "acc_sq": accounting.seen.acc_sq,
        "dec_sq": accounting.seen.dec_sq,
    }


def _sumo_args(out: Path) -> list[str]:
    return ["--statistic-output", str(out / STATISTICS)]


def _sumo_fcd(scenario: Scenario, out: Path) -> list[str]:
    """SUMO's FCD of a SUMO case's window (the edges ``up``, ``merge`` and ``ramp``, as under
    ``run --fcd``) at every step: without a controller trace, the FCD is all ``show`` has to
    find the lane change and b's braking (sumo_hov.analysis.trajectories.fcd_events)."""
    from sumo_hov.analysis.trajectories import fcd_options, write_sumo_sites
    from sumo_hov.scenario.network import NetworkSpec, merge_site

    site = merge_site(NetworkSpec(scenario.geometry))
    step = scenario.run.step_length
    write_sumo_sites(out, [site], step, scenario.model, step)
    return fcd_options(out, [site], period=step)


def run_case(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one case of a comparison (its spec from :meth:`Comparison.specs`); return its row."""
    from sumo_hov.experiments import baseline
    from sumo_hov.experiments.runner import run_scenario
    from sumo_hov.files import RunFolder

    scenario = scenario_from_mapping(spec["scenario"])
    info, out = spec["compare"], Path(spec["out"])
    accounting, observe = observer_for(scenario)
    extra = {}
    if info["kind"] == "hov":
        result = run_scenario(scenario, out, extra_args=_sumo_args(out), fcd=info["fcd"], observer=observe)
        extra = {"hov_a_tot": result["a_tot"], "hov_d_tot": result["d_tot"], "hov_merges": result["merges"],
                 "hov_failed_merges": result["failed_merges"], "hov_min_gap_m": result["min_gap_m"],
                 "hov_collisions": result["collisions"], "wall_time_s": result["wall_time_s"]}  # fmt: skip
    else:
        method = baseline.METHODS[info["method"]]
        try:
            _, cfg = baseline.prepare(scenario, method, out)
            fcd = _sumo_fcd(scenario, out) if info["fcd"] else []
            ran = baseline.simulate(scenario, method, cfg, observe, _sumo_args(out) + fcd)
        except BaseException as err:
            RunFolder(out).fail(err)
            raise
        extra = ran
    row = {**spec["row"], **common_metrics(scenario, out, accounting), **extra, "status": "done", "error": ""}
    row = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}
    if info["kind"] == "sumo":
        RunFolder(out).finish({k: v for k, v in row.items()})
    if not spec.get("keep_files"):
        for name in BULKY:
            (out / name).unlink(missing_ok=True)
    return row


# --- the comparison ---------------------------------------------------------------------------
def run_comparison(
    comparison: Comparison, out: Path, jobs: int | None = None, dask: str | None = None, dask_local: bool = False,
    retry_failed: bool = False, progress: bool = True,
):  # fmt: skip
    """Run every missing run into ``out`` and write the tables and the figure; return the table."""
    from sumo_hov.experiments.execute import claimed, executor_for, expected_run_s, recorded, run_rows

    out = Path(out)
    execute = executor_for(jobs, dask, dask_local, default_jobs=1)
    with claimed(out):
        specs = comparison.specs(out)
        done = recorded(out, [s["row"]["run_id"] for s in specs], retry_failed)
        todo = [s for s in specs if s["row"]["run_id"] not in done]
        timeout = max(600.0, 40 * expected_run_s(comparison.base))
        run_rows(out, todo, timeout, execute, kept=len(specs) - len(todo), desc="compare", progress=progress)
        return write_outputs(comparison, out, specs)


def load_results(out: Path, specs: list[dict[str, Any]]):
    """The rows of this comparison's runs, one per run (failed ones included)."""
    import pandas as pd

    from sumo_hov.analysis.tables import ROWS

    ids = {s["row"]["run_id"] for s in specs}
    rows = [json.loads(p.read_text(encoding="utf-8")) for p in sorted((out / ROWS).glob("*.json"))]
    frame = pd.DataFrame([r for r in rows if r["run_id"] in ids])
    order = {s["row"]["run_id"]: k for k, s in enumerate(specs)}
    frame["_order"] = frame["run_id"].map(order)
    return frame.sort_values("_order").drop(columns="_order").reset_index(drop=True)


def best_tv(results, use_role: str) -> float:
    """T_v of the grid with the lowest mean t_ave over the runs of ``use_role`` (ties: the lower)."""
    hov = results[(results["kind"] == "hov") & (results["role"] == use_role) & (results["status"] == "done")]
    means = hov.groupby("t_v")["t_ave_s"].mean().sort_index().dropna()
    return float(means.idxmin()) if len(means) else math.nan


def interval(values) -> tuple[float, float, float, int]:
    """Mean, standard deviation, 95% t-interval half-width and count of finite values."""
    import numpy as np
    from scipy import stats

    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    n = v.size
    if n == 0:
        return math.nan, math.nan, math.nan, 0
    sd = float(v.std(ddof=1)) if n > 1 else math.nan
    half = float(stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)) if n > 1 else math.nan
    return float(v.mean()), sd, half, n


def summary_table(results, reference: str):
    """Tidy: one row per case and metric, with the mean, sd, 95% half-width over the evaluation
    seeds, and the paired difference to ``reference`` (same seed) with its 95% half-width."""
    import pandas as pd

    ev = results[(results["role"] == "evaluation") & (results["status"] == "done")]
    ref = ev[ev["case"] == reference].set_index("seed")
    rows = []
    for case, group in ev.groupby("case", sort=False):
        g = group.set_index("seed")
        for key, _, _ in METRICS:
            mean, sd, half, n = interval(pd.to_numeric(g[key], errors="coerce").tolist())
            paired = pd.to_numeric(g[key], errors="coerce") - pd.to_numeric(ref[key], errors="coerce")
            d_mean, _, d_half, d_n = interval(paired.dropna().tolist())
            rows.append({"case": case, "kind": g["kind"].iloc[0], "method": g["method"].iloc[0],
                         "t_v": g["t_v"].iloc[0], "metric": key, "n": n, "mean": mean, "sd": sd, "ci95": half,
                         "reference": reference, "diff_mean": d_mean, "diff_ci95": d_half,
                         "n_pairs": d_n})  # fmt: skip
    return pd.DataFrame(rows)


def _cell(mean: float, half: float, fmt: str) -> str:
    if not math.isfinite(mean):
        return "n/a"
    return format(mean, fmt) + ("" if not math.isfinite(half) else f" ± {format(half, fmt)}")


def markdown(table, comparison: Comparison, best: float, reference: str) -> str:
    """The table (mean ± 95% half-width) and the paired differences to the reference case."""
    labels = {key: (label, fmt) for key, label, fmt in METRICS}
    best_case = f"hov_tv{best:g}"
    biased = "the same seeds (optimistic)" if not comparison.select_seeds else f"{comparison.select_seeds} other seeds"
    head = "| case | " + " | ".join(labels[k][0] for k, _, _ in METRICS) + " |"
    chosen = f"{best:g} s (`{best_case}`), chosen on {biased}" if math.isfinite(best) else "none (no run finished)"
    lines = [f"{comparison.seeds} seeds x {comparison.base.run.duration:g} s; mean ± 95% half-width over the seeds; "
             f"best T_v of the grid = {chosen}.", "", head,
             "|---" * (len(METRICS) + 1) + "|"]  # fmt: skip
    for case, group in table.groupby("case", sort=False):
        g = group.set_index("metric")
        name = f"**{case}** (best)" if case == best_case else case
        cells = [_cell(g.loc[k, "mean"], g.loc[k, "ci95"], labels[k][1]) for k, _, _ in METRICS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", f"Paired differences to `{reference}` (same seeds; mean ± 95% half-width):", "", head,
              "|---" * (len(METRICS) + 1) + "|"]  # fmt: skip
    for case, group in table.groupby("case", sort=False):
        if case == reference:
            continue
        g = group.set_index("metric")
        cells = [_cell(g.loc[k, "diff_mean"], g.loc[k, "diff_ci95"], labels[k][1]) for k, _, _ in METRICS]
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


LOG_SCALE = {"t_ave_s": 0.01, "collisions": 1.0}
"""Panels on a symmetric log scale (sumo-hov's t_ave is ~0.01 s, SUMO's hundreds) and its linear range."""


def plot(table, out: Path, best: float) -> list[Path]:
    """Bars with 95% intervals of six metrics, one bar per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = ["t_ave_s", "a_tot", "d_tot", "merge_rate_per_s", "ramp_delay_s", "collisions"]
    labels = {key: label for key, label, _ in METRICS}
    cases = list(dict.fromkeys(table["case"]))
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    for ax, key in zip(axes.flat, keys, strict=True):
        sub = table[table["metric"] == key].set_index("case").reindex(cases)
        colors = ["tab:gray" if k == "sumo" else ("tab:red" if c == f"hov_tv{best:g}" else "tab:blue")
                  for c, k in zip(cases, sub["kind"], strict=True)]  # fmt: skip
        ax.bar(range(len(cases)), sub["mean"].fillna(0.0), yerr=sub["ci95"].fillna(0.0), color=colors, capsize=3)
        ax.set_xticks(range(len(cases)), cases, rotation=60, ha="right", fontsize=8)
        ax.set_title(labels[key])
        if key in LOG_SCALE and (sub["mean"] > 0).any():
            ax.set_yscale("symlog", linthresh=LOG_SCALE[key])
            ax.set_title(f"{labels[key]} (log above {LOG_SCALE[key]:g})")
    fig.suptitle("SUMO's own merging (grey) and sumo-hov (blue; best T_v red): mean and 95% interval")
    paths = [out / f"{FIGURE}.png", out / f"{FIGURE}.svg"]
    for path in paths:
        fig.savefig(path, dpi=120)
    plt.close(fig)
    return paths


def write_outputs(comparison: Comparison, out: Path, specs: list[dict[str, Any]]):
    """results.parquet/.csv (one row per run), table.parquet/.csv (tidy), table.md, the figure."""
    from sumo_hov.files import atomic_write, write_text_atomic

    results = load_results(out, specs)
    if results.empty or not (results["status"] == "done").any():
        raise ConfigError(f"{out}: no finished run to compare")
    reference = f"hov_tv{comparison.base.model.t_v:g}"
    best = best_tv(results, "selection" if comparison.select_seeds else "evaluation")
    table = summary_table(results, reference)
    table["best"] = table["case"] == f"hov_tv{best:g}"
    for frame, name in ((results, RESULTS), (table, TABLE)):
        atomic_write(out / name, frame.to_parquet)
        atomic_write(out / name.replace(".parquet", ".csv"), lambda p, f=frame: f.to_csv(p, index=False))
    text = markdown(table, comparison, best, reference)
    write_text_atomic(out / "table.md", text)
    plot(table, out, best)
    kept = results[(results["role"] == "evaluation") & (results["seed_index"] == 0)] if comparison.keep_runs else None
    if kept is not None:
        lines = [f"{case}\t{out / 'runs' / rid}" for case, rid in zip(kept["case"], kept["run_id"], strict=True)]
        write_text_atomic(out / "kept_runs.tsv", "case\trun_folder\n" + "\n".join(lines) + "\n")
    return table, text, results


def parse_list(text: str, what: str, kind=float) -> tuple:
    """A comma-separated list from the command line (``0,1,2.5``); ConfigError names ``what``."""
    items = [item.strip() for item in text.split(",") if item.strip()]
    if not items:
        raise ConfigError(f"{what}: expected a comma-separated list, got {text[:60]!r}")
    try:
        values = tuple(kind(item) for item in items)
    except ValueError:
        raise ConfigError(f"{what}: {text[:60]!r} is not a comma-separated list of numbers") from None
    if kind is float and not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{what}: values must be finite, got {text[:60]!r}")
    return values
