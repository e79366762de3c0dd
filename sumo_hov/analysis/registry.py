"""Every metric of a run, once: key, labels, unit, format, meaning, and where it appears.

The CLI table (``sumo-hov run``), the sweep columns (``results.parquet``), the report
(``sumo-hov report``), the comparison's table and figure (``sumo-hov compare``), the plots'
axis labels, the README's metrics table and the tests' list of required keys are all drawn
from :data:`METRICS`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Metric:
    key: str
    label: str
    """Long label (the CLI table)."""
    unit: str
    fmt: str
    """Format of a value in the CLI table and the report."""
    description: str
    """What it is and how it is computed (the README table)."""
    short: str = ""
    """Column label of the report (default: the key)."""
    plot: str = ""
    """Axis label of the plots (default: the short label)."""
    cli: bool = True
    """Shown in the CLI table."""
    sweep: bool = True
    """A column of the sweep results table."""
    report: bool = False
    """A column of ``sumo-hov report``."""
    required: bool = False
    """Every run's result must have it (the core list)."""
    compare: bool = False
    """A column of the comparison's table and a panel of its figure (``sumo-hov compare``)."""
    column: str = ""
    """Label in the comparison (default: the short label)."""
    result: bool = True
    """A key of a run's result (the README's table); False: a metric of the comparison only."""
    corridor: bool = False
    """A column of a corridor sweep's results only (sumo_hov.experiments.corridor_sweep)."""
    group: str = "main"
    """Which of the comparison's tables shows it: ``main``, ``totals`` (over every scheduled
    vehicle) or ``balance`` (the vehicle balance at T_max)."""


CORRIDOR_ONLY = {"cli": False, "sweep": False, "result": False, "corridor": True}
"""The flags of a column of a corridor sweep's rows only."""

COMPARED_ONLY = {"cli": False, "sweep": False, "compare": True, "result": False}
"""The flags of a metric of the comparison's runs only (docs/BASELINES.md defines each)."""

METRICS: tuple[Metric, ...] = (
    Metric("t_ave_s", "t_ave, mean delay of mainline vehicles", "s", ".4f",
           "mean delay of the mainline vehicles over completed trips (SUMO `timeLoss`)",
           short="t_ave [s]", plot="$t_{ave}$ [s]", report=True, required=True),
    Metric("trip_delay_s", "mean mainline trip delay with insertion delay", "s", ".3f",
           "mean over completed mainline trips of SUMO's timeLoss + departDelay (tripinfo); departDelay is 0 "
           "under sumo-hov", short="trip delay [s]", **COMPARED_ONLY),
    Metric("a_tot", "a_tot (Eq. 6)", "m/s^2", ".4f",
           "Eq. (6), normalised by M·T_max as in the paper: scales with 1/√T_max, so always quote `t_max_s`",
           short="a_tot [m/s²]", plot="$a_{tot}$, $d_{tot}$ [m/s$^2$]", report=True, required=True, compare=True),
    Metric("d_tot", "d_tot (Eq. 7)", "m/s^2", ".4f", "Eq. (7), normalised as a_tot",
           short="d_tot [m/s²]", report=True, required=True, compare=True),
    Metric("t_max_s", "T_max", "s", ".0f", "simulated time T_max", required=True),
    Metric("merges", "merges M", "", "d", "merges M", required=True),
    Metric("merge_rate_per_s", "merge rate M / T_max", "1/s", ".4f", "merge rate M/T_max",
           short="merge rate [1/s]", plot="merge rate [1/s]", report=True, required=True, compare=True),
    Metric("ramp_delay_s", "mean ramp trip delay", "s", ".1f",
           "mean over completed ramp trips of timeLoss (from standing at x_g); for finite demand plus the wait "
           "from arrival to x_g", short="ramp delay [s]", **COMPARED_ONLY),
    Metric("failed_merges", "failed merges", "", "d", "ramp vehicles that reached x = L unmerged (removed)",
           short="failed", column="failed merges", report=True, required=True, compare=True),
    Metric("mean_wait_s", "mean head-of-queue wait at x_g", "s", ".2f",
           "mean head-of-queue wait at x_g (release time minus the time m stood there)",
           short="wait [s]", plot="head-of-queue wait [s]", report=True, required=True),
    Metric("mean_queue_time_s", "mean time in the ramp queue", "s", ".2f",
           "mean release time minus the time the vehicle joined the queue (finite ramp demand)", cli=False),
    Metric("entry_speed_mps", "mean entry speed v_m at x = 0", "m/s", ".2f",
           "mean speed v_m of the ramp vehicles at the first decision with x ≥ 0",
           short="v_m [m/s]", report=True, required=True),
    Metric("inflow_veh_per_s", "measured mainline inflow", "veh/s", ".4f",
           "mainline AVs inserted per second of T_max", short="inflow [veh/s]", report=True, required=True),
    Metric("expected_inflow_veh_per_s", "Eq. (19) inflow", "veh/s", ".4f", "the inflow of Eq. (19)"),
    Metric("completed_trips", "completed mainline trips", "", "d", "mainline trips t_ave averages over", cli=False),
    Metric("collisions", "collisions (SUMO)", "", "d", "collisions in SUMO's collision output (physical overlaps)",
           short="collisions", report=True, required=True, compare=True),
    Metric("first_collision_s", "time of the first collision", "s", ".1f",
           "time of the first collision in SUMO's output (empty: none); after it vehicles overlap, so counts and "
           "t_ave of such a run measure how broken it is: report runs with a collision and this time", cli=False),
    Metric("emergency_brakings", "SUMO emergency brakings", "", "d",
           "SUMO's statistic output, `<safety emergencyBraking>`: braking harder than decel by SUMO's own models",
           short="SUMO emergency brakings", **COMPARED_ONLY),
    Metric("hard_brakings", "brakings > d_max", "", "d",
           "episodes in which an AV-lane vehicle's speed fell by more than (d_max + 0.01 m/s²) Δt in one step",
           short="brakings > d_max", **COMPARED_ONLY),
    Metric("min_gap_m", "smallest AV-lane gap", "m", ".2f", "smallest bumper-to-bumper gap on the AV lane",
           column="smallest gap [m]", compare=True),
    Metric("mainline_not_inserted", "mainline AVs not inserted", "", "d",
           "scheduled mainline AVs never seen on the AV lane by T_max (their delay is missing from trip_delay_s)",
           short="mainline not inserted", **COMPARED_ONLY),
    Metric("total_delay_veh_s", "total delay of every scheduled vehicle", "veh s", ".0f",
           "Σ over every vehicle due by T_max, mainline and ramp, of its timeLoss up to its arrival, T_max or its "
           "removal plus its wait from due to inserted; T_max minus due if never inserted (NaN: unlimited ramp)",
           short="total delay [veh s]", group="totals", **COMPARED_ONLY),
    Metric("main_delay_veh_s", "total delay of the mainline", "veh s", ".0f",
           "the total delay of the mainline AVs alone (due at their scheduled entry)",
           short="mainline [veh s]", group="totals", **COMPARED_ONLY),
    Metric("ramp_delay_veh_s", "total delay of the ramp", "veh s", ".0f",
           "the total delay of the ramp vehicles alone (due at their arrival; NaN: unlimited ramp)",
           short="ramp [veh s]", group="totals", **COMPARED_ONLY),
    Metric("acc_sq", "Σ θ(a) a² Δt", "m^2/s^3", ".1f",
           "the integral of Eq. (6) before any normalisation: over every AV-lane vehicle and step",
           short="Σθ(a)a²Δt [m²/s³]", group="totals", **COMPARED_ONLY),
    Metric("dec_sq", "Σ θ(−a) a² Δt", "m^2/s^3", ".1f", "the integral of Eq. (7) before any normalisation",
           short="Σθ(−a)a²Δt [m²/s³]", group="totals", **COMPARED_ONLY),
    *(Metric(f"{stream}_{count}", f"{stream} vehicles {count}", "", "d",
             f"vehicle balance at T_max, {stream}: {count}", short=f"{stream} {count}", group="balance",
             **COMPARED_ONLY)
      for stream in ("main", "ramp") for count in ("scheduled", "arrived", "running", "removed", "waiting")),
    Metric("max_decel_mps2", "largest AV-lane deceleration", "m/s^2", ".2f",
           "largest deceleration of an AV-lane vehicle between two steps"),
    Metric("speed_violations", "speeds outside [0, v_max]", "", "d", "AV-lane samples with a speed outside [0, v_max]",
           cli=False),
    Metric("negative_gaps", "negative gaps", "", "d", "AV-lane samples with a negative gap", cli=False),
    Metric("appendix_a_brakings", "Appendix A brakings", "", "d", "episodes of Appendix A braking of b at d'_max"),
    Metric("invariant_violations", "safety invariant violations", "", "d",
           "collisions, negative gaps, speeds outside [0, v_max], merges outside 0 < x < L or inside a platoon",
           sweep=False),
    Metric("wall_time_s", "wall time", "s", ".1f", "wall time of the run", sweep=False),
    Metric("emergency_steps", "emergency-braking steps", "", "d",
           "AV-lane vehicle steps braked by the emergency layer (decision 26)", **CORRIDOR_ONLY),
    Metric("late_merges", "late merges", "", "d", "merges from a stop at the end of the merge region (decision 25)",
           **CORRIDOR_ONLY),
    Metric("total_time_loss_s", "total timeLoss of every trip", "veh s", ".1f",
           "SUMO's timeLoss summed over every completed trip, every class", **CORRIDOR_ONLY),
    Metric("total_depart_delay_s", "total departDelay of every trip", "veh s", ".1f",
           "SUMO's departDelay summed over every completed trip (the wait to be inserted)", **CORRIDOR_ONLY),
    Metric("co2_kg", "CO2 of every trip", "kg", ".1f", "SUMO's emissions device (default model), completed trips",
           **CORRIDOR_ONLY),
    Metric("fuel_kg", "fuel of every trip", "kg", ".1f", "SUMO's emissions device (default model), completed trips",
           **CORRIDOR_ONLY),
    *(Metric(f"{count}_vehicles", f"vehicles {count.replace('_', ' ')}", "", "d", f"vehicle balance: {count}",
             **CORRIDOR_ONLY) for count in ("inserted", "arrived", "running", "removed", "not_inserted")),
)  # fmt: skip

BY_KEY = {m.key: m for m in METRICS}
PARAM_LABELS = {"t_v": "$T_v$ [s]", "v_max": "$v_{max}$ [m/s]"}
"""Axis labels of the swept parameters."""


def keys(where: str) -> tuple[str, ...]:
    """Keys of the metrics shown ``where``: "cli", "sweep", "report", "required", "compare", "result" or
    "corridor"."""
    return tuple(m.key for m in METRICS if getattr(m, where))


def mean_fmt(metric: Metric) -> str:
    """Format of a mean over seeds: a count's mean has one decimal."""
    return ".1f" if metric.fmt == "d" else metric.fmt


def compare_columns(group: str = "main") -> tuple[tuple[str, str, str], ...]:
    """The metrics of one of the comparison's tables in its order: key, label, format of a mean."""
    return tuple((m.key, m.column or m.short or m.key, mean_fmt(m)) for m in METRICS if m.compare and m.group == group)


def plot_label(key: str) -> str:
    """Axis label of a metric or swept parameter."""
    if key in PARAM_LABELS:
        return PARAM_LABELS[key]
    m = BY_KEY.get(key)
    return (m.plot or m.short or m.key) if m else key


def markdown_table() -> str:
    """The README's metrics table."""
    rows = ["| key | unit | meaning |", "|---|---|---|"]
    rows += [f"| `{m.key}` | {m.unit} | {m.description} |" for m in METRICS if m.result]
    return "\n".join(rows) + "\n"
