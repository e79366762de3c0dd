"""One run end to end: network, demand, SUMO, controller, metrics, output folder.

The output folder holds everything needed to inspect or repeat the run: the plain-XML
network and the built net, the route file, a ``.sumocfg`` that opens the scenario in
sumo-gui, SUMO's tripinfo and collision outputs, the controller's events, the resolved
scenario (``scenario.toml``) and ``result.json``. ``result.json`` is written last and
atomically, so a folder without it is an incomplete run.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from sumo_hov import __version__
from sumo_hov.analysis.events import write_events
from sumo_hov.analysis.tables import clean_row
from sumo_hov.analysis.trajectory_files import fcd_options, queue_kinds, write_trace
from sumo_hov.control.controller import HovController
from sumo_hov.control.geometry import MergeSite
from sumo_hov.files import IncompleteRunError, RunFolder
from sumo_hov.model.gate import min_merge_spacing
from sumo_hov.model.stats import mean_or_nan, normalised_rms
from sumo_hov.scenario.config import Scenario, to_toml
from sumo_hov.scenario.demand import (
    PlatoonSchedule,
    expected_flow,
    platoon_schedule,
    ramp_arrivals,
    streams,
    sumo_seed,
    write_routes,
)
from sumo_hov.scenario.ids import AV_TYPE, MAIN_PREFIX
from sumo_hov.scenario.network import NET_FILE, NetworkSpec, build_network, merge_site
from sumo_hov.sumo.gui import net_viewport
from sumo_hov.sumo.outputs import count_collisions, first_collision, read_trips, trip_tables
from sumo_hov.sumo.session import Session, SumoError, sumo_version

ROUTES, CONFIG, TRIPINFO, COLLISIONS = RunFolder.ROUTES, RunFolder.CONFIG, RunFolder.TRIPINFO, RunFolder.COLLISIONS
RESULT, EVENTS, INCOMPLETE = RunFolder.RESULT, RunFolder.EVENTS, RunFolder.INCOMPLETE
"""The run folder's file names (:class:`sumo_hov.files.RunFolder` owns the layout)."""

__all__ = [
    "COLLISIONS", "CONFIG", "EVENTS", "INCOMPLETE", "RESULT", "ROUTES", "TRIPINFO", "IncompleteRunError",
    "collect_metrics", "load_result", "prepare", "run_scenario", "simulate",
]  # fmt: skip


def load_result(folder: Path) -> dict[str, Any]:
    """The result of a finished run folder; refuses folders of failed or unfinished runs."""
    return RunFolder(Path(folder)).result()


def sumo_options(scenario: Scenario) -> dict[str, str]:
    """SUMO options of a run (also written into the .sumocfg)."""
    run = scenario.run
    return {
        "net-file": NET_FILE,
        "route-files": ROUTES,
        "begin": "0",
        "end": f"{run.duration:g}",
        "step-length": f"{run.step_length:g}",
        "step-method.ballistic": "true",
        "seed": str(sumo_seed(run.seed)),
        "time-to-teleport": "-1",
        "collision.action": "warn",
        "collision.mingap-factor": "0",
        "collision.check-junctions": "true",
        "collision-output": COLLISIONS,
        "tripinfo-output": TRIPINFO,
        "precision": "6",
        "no-step-log": "true",
        "duration-log.disable": "true",
    }


def write_sumocfg(folder: Path, options: dict[str, str]) -> Path:
    """A .sumocfg with the run's options, so the scenario opens in sumo-gui as run."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<configuration>"]
    lines += [f'    <{key} value="{value}"/>' for key, value in options.items()]
    lines.append("</configuration>")
    path = folder / CONFIG
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


EMISSIONS_OPTIONS = ("--device.emissions.probability", "1")
"""SUMO's emissions device (its default model) on every vehicle."""

GUI_OPTIONS = ("--start", "true", "--quit-on-end", "true", "--gui-settings-file")
"""sumo-gui starts at once and quits at the end, with the view of :func:`write_gui_settings`."""


def write_gui_settings(spec: NetworkSpec, folder: Path) -> Path:
    """sumo-gui settings: a view on the merge region (from x_g to L, :func:`sumo_hov.sumo.gui.merge_box`
    on the built network) and a delay that lets a person follow it."""
    zoom, x, y = net_viewport(folder / NET_FILE, merge_site(spec))
    path = folder / "hov.gui.xml"
    path.write_text(
        "<viewsettings>\n"
        '    <scheme name="real world"/>\n'
        f'    <viewport zoom="{zoom:.0f}" x="{x:.1f}" y="{y:.1f}"/>\n'
        '    <delay value="40"/>\n'
        "</viewsettings>\n",
        encoding="utf-8",
    )
    return path


def prepare(scenario: Scenario, out: Path) -> tuple[NetworkSpec, Path]:
    """Write network, routes and .sumocfg of a scenario into ``out`` (marked incomplete)."""
    spec, schedule = start_folder(scenario, out)
    write_routes(out / ROUTES, scenario, spec, schedule)
    (out / "scenario.toml").write_text(to_toml(scenario), encoding="utf-8")
    cfg = write_sumocfg(out, sumo_options(scenario))
    return spec, cfg


def start_folder(scenario: Scenario, out: Path) -> tuple[NetworkSpec, PlatoonSchedule]:
    """Mark ``out`` incomplete, build the network there and draw the seed's mainline platoons
    (Eqs. 17-18), the same under the controller and under SUMO's own merging."""
    RunFolder(out).start()
    spec = NetworkSpec(scenario.geometry)
    build_network(spec, out)
    rng = streams(scenario.run.seed)["mainline"]
    return spec, platoon_schedule(scenario.run.duration, scenario.demand, scenario.model, rng)


def drop_files(out: Path, names: Iterable[str]) -> None:
    """Delete a finished run's bulky files once its metrics are read (a sweep keeps its rows)."""
    for name in names:
        (out / name).unlink(missing_ok=True)


def run_scenario(
    scenario: Scenario,
    out: Path,
    gui: bool = False,
    on_step: Callable[[float], None] | None = None,
    extra_args: list[str] | None = None,
    fcd: bool = False,
    observer: Callable[[Session], None] | None = None,
    emissions: bool = False,
) -> dict[str, Any]:
    """Run one scenario into folder ``out`` and return its metrics (also in result.json).

    ``on_step`` is called with the step length after every step (progress bars);
    ``extra_args`` are further SUMO options, e.g. ``["--fcd-output", "fcd.xml"]``;
    ``fcd`` writes the trajectories of the merge site's window (:mod:`sumo_hov.analysis.trajectories`),
    with results identical to a run without.
    ``observer`` is called with the session after every step, after the controller
    (observe-only accounting, ``sumo-hov compare``).
    """
    out = Path(out)
    started = time.perf_counter(), time.process_time()
    try:
        spec, cfg = prepare(scenario, out)
        backend = "traci" if gui else scenario.run.backend
        extra_args = [*(extra_args or []), *(EMISSIONS_OPTIONS if emissions else ())]
        ctrl = simulate(scenario, spec, cfg, backend, gui=gui, on_step=on_step, extra_args=extra_args, fcd=fcd,
                        observer=observer)  # fmt: skip
        if ctrl.trace is not None:
            sites = [logic.site for logic in ctrl.sites]
            write_trace(out, ctrl.trace, sites, scenario.run.step_length, scenario.model, queue_kinds(ctrl))
        result = collect_metrics(scenario, out, ctrl)
        if emissions:
            result.update(trip_tables(out / TRIPINFO, [out / ROUTES]))
    except BaseException as err:
        RunFolder(out).fail(err)
        raise
    result.update(
        wall_time_s=time.perf_counter() - started[0],
        cpu_time_s=time.process_time() - started[1],
        backend=backend,
        sumo_version=sumo_version(),
        sumo_hov_version=__version__,
    )
    write_events(out / EVENTS, ctrl.events)
    result = clean_row(result)  # NaN and inf as None: valid JSON
    RunFolder(out).finish(result)
    return result


def simulate(
    scenario: Scenario,
    spec: NetworkSpec,
    cfg: Path,
    backend: str,
    gui: bool = False,
    on_step: Callable[[float], None] | None = None,
    extra_args: list[str] | None = None,
    skip_settled: bool = True,
    fcd: bool = False,
    observer: Callable[[Session], None] | None = None,
) -> HovController:
    """Run SUMO on prepared files under the controller; return the controller (its sums and events).

    ``skip_settled=False`` reads and computes every AV every step (for tests: the results
    must be bit-identical to the default); ``fcd`` records the trajectories of the site's
    window (SUMO's FCD into the run folder, the controller's states into ``ctrl.trace``).
    """
    run = scenario.run
    site = merge_site(spec)
    settings = write_gui_settings(spec, cfg.parent)  # in every run folder, to open the run in sumo-gui later
    args = ["-c", str(cfg)] + ([*GUI_OPTIONS, str(settings)] if gui else []) + list(extra_args or [])
    if fcd:
        args += fcd_options(cfg.parent, [site])
    with Session(args, backend=backend, gui=gui) as session:
        ctrl = controller(scenario, session, site, skip_settled)
        session.show_merge(ctrl)  # sumo-gui only: the view on the merge region, vehicles coloured by role
        if fcd:
            ctrl.record_trajectories()
        phases = [ctrl.step]
        if observer is not None:
            phases.append(lambda: observer(session))
        if on_step is not None:
            phases.append(lambda: on_step(run.step_length))
        advance(session, round(run.duration / run.step_length), phases)
    return ctrl


def controller(scenario: Scenario, session: Session, site: MergeSite, skip_settled: bool = True) -> HovController:
    """The paper's controller on one merge site, its ramp fed by the run's Poisson arrivals
    (none for an unlimited queue at x_g)."""
    run, demand = scenario.run, scenario.demand
    arrivals = None
    if demand.ramp_veh_per_h > 0:
        arrivals = {site.name: ramp_arrivals(run.duration, demand.ramp_veh_per_h, streams(run.seed)["ramp"])}
    return HovController(session, [site], scenario.model, run.step_length, run.decision_interval,
                         ramp_arrivals=arrivals, skip_settled=skip_settled, refill=demand.refill,
                         comms=scenario.comms, comms_seed=run.seed, integration=run.integration,
                         sensing=scenario.sensing)  # fmt: skip


def advance(session: Session, steps: int, phases: Sequence[Callable[[], object]]) -> None:
    """Step SUMO ``steps`` times, running ``phases`` in order after each step; a step SUMO
    fails is a SumoError that names the simulated time."""
    for _ in range(steps):
        try:
            session.step()
        except Exception as err:  # noqa: BLE001 - libsumo and TraCI raise several types
            raise SumoError(f"step at t = {session.time():.1f} s: {err}") from err
        for phase in phases:
            phase()


def collect_metrics(scenario: Scenario, out: Path, ctrl: HovController) -> dict[str, Any]:
    """The metrics of a finished run, from SUMO's outputs and the controller's sums."""
    p, t_max = scenario.model, scenario.run.duration
    trips = read_trips(out / TRIPINFO, MAIN_PREFIX, p.v_max)
    s = ctrl.stats
    site = ctrl.sites[0].stats
    m = ctrl.merges
    collisions = count_collisions(out / COLLISIONS)
    return {
        "t_ave_s": mean_or_nan(trips.time_loss),
        "t_ave_step_s": mean_or_nan(trips.step_delay),
        "a_tot": normalised_rms(s.acc_sq, m, t_max),
        "d_tot": normalised_rms(s.dec_sq, m, t_max),
        "merge_rate_per_s": m / t_max,
        "merges": m,
        "failed_merges": ctrl.failed_merges,
        "collisions": collisions,
        "first_collision_s": first_collision(out / COLLISIONS),
        "mean_wait_s": mean_or_nan(site.waits),
        "mean_queue_time_s": mean_or_nan(site.queue_times),
        "mean_queue_length": site.queue_sum / site.queue_samples if site.queue_samples else math.nan,
        "max_queue_length": site.queue_max if site.queue_samples else math.nan,
        "entry_speed_mps": mean_or_nan(site.entry_speeds),
        "inflow_veh_per_s": ctrl.departed_by_type.get(AV_TYPE, 0) / t_max,
        "expected_inflow_veh_per_s": expected_flow(scenario.demand, p),
        "completed_trips": int(trips.time_loss.size),
        "max_depart_delay_s": float(trips.depart_delay.max()) if trips.depart_delay.size else 0.0,
        "min_gap_m": s.min_gap,
        "max_decel_mps2": s.max_decel,
        "speed_violations": s.speed_violations,
        "negative_gaps": s.negative_gaps,
        "appendix_a_brakings": sum(e["event"] == "appendix_a_start" for e in ctrl.events),
        **invariants(scenario, ctrl, collisions),
        "t_max_s": t_max,
        "seed": scenario.run.seed,
        "params": scenario.to_dict(),
        **({"comms_messages": ctrl.channel.sent, "comms_lost": ctrl.channel.lost} if ctrl.channel else {}),
    }


def invariants(scenario: Scenario, ctrl: HovController, collisions: int) -> dict[str, Any]:
    """Safety invariants of a run: counts of violations and their total (0 for a sound run).

    Collisions (SUMO), negative gaps and speeds outside [0, v_max] on the AV lane, and merges
    outside 0 < x < L or into a gap narrower than 2 (h v_max + D), i.e. inside a platoon.
    """
    s, p, length = ctrl.stats, scenario.model, scenario.geometry.merge_length
    merges = [e for e in ctrl.events if e["event"] == "merge"]
    outside = sum(not (0.0 < e["x"] < length) for e in merges)
    min_spacing = min_merge_spacing(p)
    in_platoon = sum(e["spacing"] < min_spacing for e in merges)
    counts = {
        "collisions": collisions,
        "negative_gaps": s.negative_gaps,
        "speed_violations": s.speed_violations,
        "merges_outside_region": outside,
        "merges_inside_platoons": in_platoon,
    }
    return {"merges_outside_region": outside, "merges_inside_platoons": in_platoon,
            "invariant_violations": sum(counts.values())}  # fmt: skip
