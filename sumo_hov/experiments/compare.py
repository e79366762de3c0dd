"""``sumo-hov compare``: sumo-hov against SUMO's own merging, on the same network and demand.

Cases, each run on the same seeds (common random numbers: a seed fixes the mainline platoons
and the ramp demand, so every case sees the same demand):

1. SUMO's own merging (sumo_hov.experiments.baseline): one case per SUMO configuration;
2. the paper's method at T_v = 0;
3. at the scenario's T_v, and at every T_v of a short grid; the best of the grid (lowest mean
   trip delay) is marked, chosen on the same seeds (optimistic) or on ``select_seeds`` other seeds.

Every metric of every case comes from the same code over the same SUMO outputs: tripinfo for
the trip delay (``trip_delay_s``: timeLoss + departDelay, as SUMO may delay an insertion) and
the ramp delay, SUMO's collision output and statistic output, and the observe-only
:class:`sumo_hov.analysis.observe.LaneAccounting` for a_tot, d_tot, merges, failed merges, the
smallest gap and brakings over d_max (fed through ``Session.lane_states``, for sumo-hov's runs
after the controller's step). The controller's own a_tot, d_tot, merges and smallest gap are kept too
(``hov_*`` columns), as a check.

Runs are independent processes through the sweep's executor loop (:mod:`sumo_hov.experiments.execute`:
local pool or Dask), each committed as a row file, so a killed comparison started again runs
only the missing runs. The cases and seeds are :mod:`sumo_hov.experiments.comparison`'s, the
tables and the figure :mod:`sumo_hov.experiments.compare_tables`'.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sumo_hov.analysis.observe import LaneAccounting
from sumo_hov.analysis.tables import clean_row
from sumo_hov.analysis.trajectory_files import fcd_options, write_sumo_sites
from sumo_hov.experiments import baseline
from sumo_hov.experiments.compare_tables import write_outputs
from sumo_hov.experiments.comparison import DEFAULT_GRID, DEFAULT_SUMO, Case, Comparison, case_run_id, parse_list
from sumo_hov.experiments.delay_totals import WRITE_UNFINISHED, delay_totals
from sumo_hov.experiments.execute import claimed, executor_for, expected_run_s, recorded, run_rows
from sumo_hov.experiments.runner import COLLISIONS, TRIPINFO, drop_files, run_scenario
from sumo_hov.files import RunFolder
from sumo_hov.model.stats import mean_or_nan
from sumo_hov.scenario.config import Scenario, scenario_from_mapping
from sumo_hov.scenario.demand import platoon_schedule, ramp_arrivals, streams
from sumo_hov.scenario.ids import MAIN_PREFIX, RAMP_PREFIX
from sumo_hov.scenario.network import NetworkSpec, merge_site
from sumo_hov.sumo.outputs import count_collisions, read_trips, sumo_statistics
from sumo_hov.sumo.session import Session, sumo_version

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "BULKY", "DEFAULT_GRID", "DEFAULT_SUMO", "STATISTICS", "Case", "Comparison", "case_run_id", "common_metrics",
    "observer_for", "parse_list", "ramp_delays", "run_case", "run_comparison", "scenario_from_mapping",
]  # fmt: skip

STATISTICS = "statistics.xml"
BULKY = ("tripinfo.xml", "hov.rou.xml", "ramp.rou.xml", "collisions.xml", STATISTICS)
"""Run files deleted after the metrics are read unless the run is kept."""


# --- one run (in the worker process) ----------------------------------------------------------
def observer_for(scenario: Scenario) -> tuple[LaneAccounting, Callable[[Session], None]]:
    """The observe-only accounting of a run on the generated network, and the per-step call
    that feeds it from a session."""
    site = merge_site(NetworkSpec(scenario.geometry))
    p = scenario.model
    av = dict(site.av_lanes)
    lanes = {**av, **{lane: x + site.s0 for lane, x in site.ramp_lanes.items()}}
    accounting = LaneAccounting(scenario.run.step_length, p.vehicle_length, p.d_max, frozenset(site.accel_lanes),
                                ramp_prefix=RAMP_PREFIX)  # fmt: skip

    def observe(session: Session) -> None:
        rows = session.lane_states(lanes)
        accounting.step([(v, s, u) for v, lane, s, u in rows if lane in av],
                        [(v, lane, u) for v, lane, s, u in rows if lane not in av])  # fmt: skip

    return accounting, observe


def ramp_delays(scenario: Scenario, ramp: list[tuple[str, float, float, float]]) -> list[float]:
    """Each completed ramp trip's delay: its timeLoss from standing at x_g, plus, for finite
    ramp demand, the time from its arrival at the ramp (the same Poisson arrivals under every
    case; ``ramp.<i>`` is the i-th) to its departure at x_g. An unlimited queue has no arrival
    times: there the delay is the timeLoss alone."""
    run, demand = scenario.run, scenario.demand
    if demand.ramp_veh_per_h <= 0:
        return [loss for _, loss, _, _ in ramp]
    arrivals = ramp_arrivals(run.duration, demand.ramp_veh_per_h, streams(run.seed)["ramp"])
    return [loss + max(0.0, depart - float(arrivals[int(vid.rpartition(".")[2])])) for vid, loss, depart, _ in ramp]


def common_metrics(scenario: Scenario, out: Path, accounting: LaneAccounting) -> dict[str, Any]:
    """The compared metrics of a finished run, by one code path for every case."""
    t_max, v_max = scenario.run.duration, scenario.model.v_max
    schedule = platoon_schedule(t_max, scenario.demand, scenario.model, streams(scenario.run.seed)["mainline"])
    inserted = sum(vid.startswith(MAIN_PREFIX) for vid in accounting.seen.av_ids)
    main = read_trips(out / TRIPINFO, MAIN_PREFIX, v_max).completed()
    ramp = read_trips(out / TRIPINFO, RAMP_PREFIX, v_max).completed().records()
    return {
        "trip_delay_s": mean_or_nan(main.time_loss + main.depart_delay),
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
        **delay_totals(scenario, out / TRIPINFO),
        "sumo_version": sumo_version(),
    }


def _sumo_args(out: Path) -> list[str]:
    return ["--statistic-output", str(out / STATISTICS), *WRITE_UNFINISHED]


def _sumo_fcd(scenario: Scenario, out: Path) -> list[str]:
    """SUMO's FCD of a SUMO case's window (the edges ``up``, ``merge`` and ``ramp``, as under
    ``run --fcd``) at every step: without a controller trace, the FCD is all ``show`` has to
    find the lane change and b's braking (sumo_hov.analysis.trajectories.fcd_events)."""
    site = merge_site(NetworkSpec(scenario.geometry))
    step = scenario.run.step_length
    write_sumo_sites(out, [site], step, scenario.model, step)
    return fcd_options(out, [site], period=step)


def run_case(spec: dict[str, Any]) -> dict[str, Any]:
    """Run one case of a comparison (its spec from :meth:`Comparison.specs`); return its row."""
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
    row = clean_row(row)
    if info["kind"] == "sumo":
        RunFolder(out).finish({k: v for k, v in row.items()})
    if not spec.get("keep_files"):
        drop_files(out, BULKY)
    return row


# --- the comparison ---------------------------------------------------------------------------
def run_comparison(
    comparison: Comparison, out: Path, jobs: int | None = None, dask: str | None = None, dask_local: bool = False,
    retry_failed: bool = False, progress: bool = True,
) -> tuple[pd.DataFrame, str, pd.DataFrame]:  # fmt: skip
    """Run every missing run into ``out`` and write the tables and the figure; return the table,
    its Markdown and every run's row."""
    out = Path(out)
    execute = executor_for(jobs, dask, dask_local, default_jobs=1)
    with claimed(out):
        specs = comparison.specs(out)
        done = recorded(out, [s["row"]["run_id"] for s in specs], retry_failed)
        todo = [s for s in specs if s["row"]["run_id"] not in done]
        timeout = max(600.0, 40 * expected_run_s(comparison.base))
        run_rows(out, todo, timeout, execute, kept=len(specs) - len(todo), desc="compare", progress=progress)
        return write_outputs(comparison, out, specs)
