"""The controller's results: the AV lane's figures, each site's, as dicts and tidy frames.

:func:`lane_summary` is a_tot and d_tot (Eqs. 6-7) from the two integrals, the merges and
T_max: every metric dict of the package starts with it (the controller's lane and sites, the
observe-only accounting of ``sumo-hov compare``). The functions take plain records;
:class:`ResultMethods` gives them to the controller as its public result methods.
"""

from __future__ import annotations

import math
from typing import Protocol

from sumo_hov.control.acc_loop import AccLoop
from sumo_hov.control.records import LaneStats
from sumo_hov.model.stats import max_or_nan, mean_or_nan, normalised_rms, quantile_or_nan


class Clock(Protocol):
    def time(self) -> float:
        """The simulation time [s]."""


def lane_summary(acc_sq: float, dec_sq: float, merges: int, t_max: float) -> dict[str, float]:
    """{"a_tot", "d_tot"}: Eqs. (6)-(7), the integrals ``acc_sq`` of theta(a) a^2 and ``dec_sq``
    of theta(-a) a^2 normalised by M T_max (NaN without merges)."""
    return {"a_tot": normalised_rms(acc_sq, merges, t_max), "d_tot": normalised_rms(dec_sq, merges, t_max)}


def merge_rate(merges: int, t_max: float) -> float:
    """Merges per second over T_max (NaN for an empty run)."""
    return merges / t_max if t_max > 0 else math.nan


def lane_metrics(stats: LaneStats, merges: int, t_max: float) -> dict[str, float]:
    """a_tot and d_tot (Eqs. 6-7, normalised by M T_max) and the AV-lane safety figures."""
    return {
        **lane_summary(stats.acc_sq, stats.dec_sq, merges, t_max),
        "t_max_s": t_max,
        "merges": merges,
        "min_gap_m": stats.min_gap,
        "max_decel_mps2": stats.max_decel,
        "negative_gaps": stats.negative_gaps,
        "speed_violations": stats.speed_violations,
        "emergency_steps": stats.emergency_steps,
        "emergency_max_decel_mps2": stats.emergency_max,
    }


def site_metrics(sites: list, site_sq: dict[int, list[float]], t_max: float) -> dict[str, dict]:
    """Per-site results (docs/PLUGIN.md, *Per-site results*) of the controller's ``sites``
    (:class:`sumo_hov.control.site_logic.SiteLogic`), by site name: see :func:`site_summary`.
    ``site_sq``: site index -> its [integral of theta(a) a^2, of theta(-a) a^2]."""
    return {logic.site.name: site_summary(logic, site_sq.get(logic.index, (0.0, 0.0)), t_max) for logic in sites}


def site_summary(logic, sq: tuple[float, float] | list[float], t_max: float) -> dict[str, float]:
    """One site's merges, releases, failed merges, late merges and their wait at L, merge rate,
    head-of-queue wait and time in queue (mean, 95th percentile, largest), queue length (time
    mean, largest), queue spill-back, vehicles SUMO could not insert, entry speed, and a_tot/d_tot of the AV-lane
    accelerations this site's merges caused (``sq``; Eqs. 6-7 normalised by this site's
    merges and T_max)."""
    st, samples, demand = logic.stats, logic.stats.queue_samples, not logic.queue.managed
    acc_sq, dec_sq = sq
    return {
        "merges": st.merges,
        "releases": st.releases,
        "failed_merges": st.failed_merges,
        "late_merges": st.late_merges,
        "mean_late_wait_s": mean_or_nan(st.late_waits),
        "merge_rate_per_s": merge_rate(st.merges, t_max),
        "mean_wait_s": mean_or_nan(st.waits),
        "p95_wait_s": quantile_or_nan(st.waits, 0.95),
        "max_wait_s": max_or_nan(st.waits),
        "mean_queue_time_s": mean_or_nan(st.queue_times),
        "p95_queue_time_s": quantile_or_nan(st.queue_times, 0.95),
        "max_queue_time_s": max_or_nan(st.queue_times),
        "mean_queue_length": st.queue_sum / samples if samples else math.nan,
        "max_queue_length": st.queue_max if samples else math.nan,
        "spillback_share": st.spill_samples / samples if samples and demand else math.nan,
        "not_inserted": st.pending if demand else math.nan,
        "max_not_inserted": st.pending_max if demand else math.nan,
        "entry_speed_mps": mean_or_nan(st.entry_speeds),
        **lane_summary(acc_sq, dec_sq, st.merges, t_max),
    }


def metrics_frame(site_metrics: dict[str, dict]):
    """Per-site metrics (:func:`site_metrics`) as a tidy pandas DataFrame: one row per site and metric."""
    import pandas as pd

    rows = [
        {"site": site, "metric": name, "value": float(value)}
        for site, metrics in site_metrics.items()
        for name, value in metrics.items()
    ]
    return pd.DataFrame(rows, columns=["site", "metric", "value"])


def events_frame(events: list[dict]):
    """The events (release, merge, failed, appendix_a_start/end) as a pandas DataFrame."""
    import pandas as pd

    return pd.DataFrame(events)


class ResultMethods:
    """The result methods of :class:`sumo_hov.control.controller.HovController`, on its ACC
    loop's sums (``acc``), its ``sites``, its ``events`` and its ``session``'s clock."""

    acc: AccLoop
    sites: list
    events: list[dict]
    session: Clock

    @property
    def stats(self) -> LaneStats:
        """The AV lane's running sums (Eqs. 6-7) and safety figures."""
        return self.acc.stats

    @property
    def updates(self) -> int:
        """AV updates computed so far (vehicle-steps; the rest were exact no-ops, skipped)."""
        return self.acc.updates

    @property
    def merges(self) -> int:
        return sum(site.stats.merges for site in self.sites)

    @property
    def failed_merges(self) -> int:
        return sum(site.stats.failed_merges for site in self.sites)

    def events_frame(self):
        """The events (release, merge, failed, appendix_a_start/end) as a pandas DataFrame."""
        return events_frame(self.events)

    def write_events(self, path) -> None:
        """Write the events table to ``path`` (CSV)."""
        self.events_frame().to_csv(path, index=False)

    def lane_metrics(self, t_max: float | None = None) -> dict[str, float]:
        """a_tot and d_tot (Eqs. 6-7, normalised by M T_max) and the AV-lane safety figures;
        ``t_max`` defaults to the simulation time."""
        return lane_metrics(self.stats, self.merges, self._t_max(t_max))

    def site_metrics(self, t_max: float | None = None) -> dict[str, dict]:
        """Per-site results by site name (docs/PLUGIN.md, *Per-site results*; :func:`site_summary`)."""
        return site_metrics(self.sites, self.acc.site_sq, self._t_max(t_max))

    def metrics_frame(self, t_max: float | None = None):
        """:meth:`site_metrics` as a tidy pandas DataFrame: one row per site and metric."""
        return metrics_frame(self.site_metrics(t_max))

    def _t_max(self, t_max: float | None) -> float:
        return t_max if t_max is not None else self.session.time()
