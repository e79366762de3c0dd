"""The merging controller: the paper's method as the phases of a step on a SUMO session.

After every SUMO step, :meth:`HovController.step` runs:

1. ``_register``: take control of departed AVs (SUMO's speed checks and lane changes
   off), hold placed ramp heads at x_g, hand ramp vehicles of a user's demand to their
   site, forget arrived ones;
2. ``_read``: the AV lane's line-up, lane by lane, as a lazy view
   (:class:`sumo_hov.sim.LaneView`), and each site's ramp vehicle m in the site's x;
3. every decision interval, each site's :meth:`SiteLogic.decide` (queue, release,
   approach, region rules and gate, Appendix A), whose commands are applied at once;
4. the ACC loop (:class:`sumo_hov.control.acc_loop.AccLoop`) for every AV whose update
   is not known to be a no-op, then each site's ramp-vehicle speed.

The controller owns each AV's acceleration state; SUMO's car-following never moves an AV.
The parts live in :mod:`sumo_hov.control`; this module is the only one of them that talks
to the :class:`sumo_hov.sim.Session` (docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import numpy as np

from sumo_hov.config import ModelParams
from sumo_hov.control.acc_loop import AccLoop
from sumo_hov.control.commands import apply
from sumo_hov.control.lineup import LineUp
from sumo_hov.control.records import Phase, StepTiming, VehicleState
from sumo_hov.control.site import SiteLogic
from sumo_hov.metrics import mean_or_nan, normalised_rms
from sumo_hov.sim import LaneView, Session
from sumo_hov.site import MergeSite

__all__ = ["HovController", "SiteLogic"]

_NONE: frozenset[str] = frozenset()
_MERGING = Phase.MERGING  # a module constant: checked every step


class HovController:
    """The paper's method on a running simulation: ACC for every AV on the AV lane, and the
    merging rules at each merge site. Call :meth:`step` after every SUMO step (or attach it
    as a ``traci.StepListener`` with :meth:`step_listener`)."""

    def __init__(
        self,
        session: Session,
        sites: list[MergeSite],
        params: ModelParams,
        step_length: float,
        decision_interval: float = 0.1,
        av_types: tuple[str, ...] = ("av", "ramp_av"),
        ramp_arrivals: dict[str, np.ndarray] | None = None,
        skip_settled: bool = True,
        refill: str = "gate",
    ):
        if not sites:
            raise ValueError("at least one merge site is needed")
        if refill not in ("gate", "merged"):
            raise ValueError(f"refill: {refill!r} is not 'gate' or 'merged'")
        av_lanes = sites[0].av_lanes
        if any(dict(site.av_lanes) != dict(av_lanes) for site in sites):
            raise ValueError("all merge sites must share one AV lane (the same lanes and offsets)")
        self.session, self.p, self.dt, self.refill = session, params, step_length, refill
        self.timing = StepTiming.of(step_length, decision_interval, params.tau)
        self._every = self.timing.every
        self._av_types = frozenset(av_types)
        self._av_lanes = tuple(av_lanes)
        self._av_offsets = tuple(float(av_lanes[lane]) for lane in self._av_lanes)
        self.lineup = LineUp()
        self._ramp_state: dict[str, VehicleState] = {}  # ramp vehicles of every site
        self._skip_settled = skip_settled
        getters = session.getters()  # the adapter's cheapest per-step calls
        self._view_getters, self._set_speed = getters, getters[2]
        self.acc = AccLoop(params, self.timing, self._set_speed, skip_settled)
        # the line-up changes only by departures, arrivals, merges, and vehicles driving on
        # from lanes outside the AV lane: when none of these happened, the per-lane counts
        # tell all (vehicles keep their order along the lanes)
        self._entry_lanes = session.entry_lanes(self._av_lanes)
        self._entered: tuple = ()
        self._lineup_may_change = True
        self.events: list[dict] = []
        arrivals = ramp_arrivals or {}
        self.sites = [
            SiteLogic(
                site, params, self.timing, session, self._ramp_state, self.events, refill, arrivals.get(site.name)
            )
            for site in sites
        ]
        self._demand_sites = [logic for logic in self.sites if not logic.queue.managed]
        self._ramp_types = frozenset(t for logic in self._demand_sites for t in logic.site.ramp_types)
        self._foreign: set[str] = set()  # vehicles that are not AVs: must never be on the AV lane
        self._overrides: dict[str, float] = {}
        self.departed_by_type: dict[str, int] = {}

    # --- the pipeline --------------------------------------------------------------------
    def step(self) -> None:
        """Run all phases once; call after every SUMO step."""
        self.session.refresh()
        t = self.session.time()
        self._register(t)
        view = self._read()
        if round(t / self.dt) % self._every == 0:  # decisions at multiples of the interval, whatever the step
            self._overrides = {}
            for site in self.sites:
                commands = site.decide(t, view, self._overrides)
                if commands:
                    apply(self.session, commands)
        self._command(view)

    def step_listener(self):
        """A ``traci.StepListener`` (also accepted by libsumo) that calls :meth:`step`."""
        from traci import StepListener

        ctrl = self

        class _Listener(StepListener):
            def step(self, t=0):
                ctrl.step()
                return True

        return _Listener()

    def _register(self, t: float) -> None:
        departed, arrived = self.session.departed(), self.session.arrived()
        self._lineup_may_change = bool(departed or arrived)
        for vid in departed:
            vtype = self.session.vehicle_type(vid)
            self.departed_by_type[vtype] = self.departed_by_type.get(vtype, 0) + 1
            if vtype in self._ramp_types and self._register_ramp(vid, vtype, t):
                continue  # SUMO drives it to x_g; control starts at release
            if vtype not in self._av_types:
                self._foreign.add(vid)
                continue
            self.session.take_control(vid)
            for logic in self.sites:
                held = logic.head_departed(vid, t)
                if held is not None:
                    apply(self.session, held)
        for vid in arrived:
            self._foreign.discard(vid)
            for logic in self._demand_sites:
                logic.forget(vid)

    def _register_ramp(self, vid: str, vtype: str, t: float) -> bool:
        """Hand a ramp vehicle of the user's demand to the site whose hold point is on its route."""
        edges = set(self.session.route(vid))
        for logic in self._demand_sites:
            site = logic.site
            if vtype in site.ramp_types and site.hold_lane.rpartition("_")[0] in edges:
                apply(self.session, logic.register_ramp_vehicle(vid, t))
                return True
        return False

    def _read(self) -> LaneView:
        session, lanes, lineup = self.session, self._av_lanes, self.lineup
        counts = session.lane_counts(lanes)
        entered = tuple(map(session.lane_ids, self._entry_lanes))
        if (
            not self._skip_settled
            or self._lineup_may_change
            or entered != self._entered
            or sum(counts) != len(lineup.ids)
            or self._merging()
        ):
            ids, counts = session.lane_vehicles(lanes)
        else:
            ids = lineup.ids
        self._entered = entered
        if ids != lineup.ids:
            if self._foreign and not self._foreign.isdisjoint(ids):
                intruder = sorted(self._foreign.intersection(ids))[0]
                raise RuntimeError(f"vehicle {intruder!r}, not an AV, is on the AV lane: restrict its permissions")
            lineup.realign(ids, self._ramp_state)
        active = (set(lineup.active) if lineup.active else _NONE) if self._skip_settled else None
        view = LaneView(lineup.ids, lineup.index, counts, self._av_offsets, self._view_getters, self.p.v_max, active)
        for site in self.sites:
            site.read_m()
            if site.m is not None:  # its speed, for Eqs. (6)-(7) once it is on the AV lane
                self._ramp_state[site.attempt.vid].v_seen = site.m[1]
        return view

    def _command(self, view: LaneView) -> None:
        """The ACC loop for every AV that is active, follows an active AV, or is overridden
        (every other AV's update is exactly a no-op), then each site's ramp vehicle."""
        if not self._skip_settled or view.active_ids or self._overrides or self._any_episode():
            index = view.index
            overrides = {index[vid]: demand for vid, demand in self._overrides.items() if vid in index}
            braking = {index[b] for site in self.sites for b in site.braking() if b in index}
            self.acc.run(view, self.lineup, overrides, braking)
        for site in self.sites:
            cmd = site.command()
            if cmd is not None:
                self._set_speed(cmd.vid, cmd.speed)

    def _any_episode(self) -> bool:
        for site in self.sites:  # noqa: SIM110 - per step: a loop is cheaper than any() of a generator
            if site.appendix_a.episodes:
                return True
        return False

    def _merging(self) -> bool:
        """Whether a ramp vehicle was told to change into the AV lane at the last step."""
        for site in self.sites:  # noqa: SIM110 - as in _any_episode
            if site.attempt is not None and site.attempt.phase is _MERGING:
                return True
        return False

    # --- results -------------------------------------------------------------------------
    @property
    def stats(self):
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
        import pandas as pd

        return pd.DataFrame(self.events)

    def write_events(self, path) -> None:
        """Write the events table to ``path`` (CSV)."""
        self.events_frame().to_csv(path, index=False)

    def lane_metrics(self, t_max: float | None = None) -> dict[str, float]:
        """a_tot and d_tot (Eqs. 6-7, normalised by M T_max) and the AV-lane safety figures."""
        t_max = t_max if t_max is not None else self.session.time()
        s, m = self.stats, self.merges
        return {
            "a_tot": normalised_rms(s.acc_sq, m, t_max),
            "d_tot": normalised_rms(s.dec_sq, m, t_max),
            "t_max_s": t_max,
            "merges": m,
            "min_gap_m": s.min_gap,
            "max_decel_mps2": s.max_decel,
            "negative_gaps": s.negative_gaps,
            "speed_violations": s.speed_violations,
        }

    def site_metrics(self, t_max: float | None = None) -> dict[str, dict]:
        """Per-site merges, merge rate, failed merges, mean wait and entry speed."""
        t_max = t_max if t_max is not None else self.session.time()
        out = {}
        for logic in self.sites:
            st = logic.stats
            out[logic.site.name] = {
                "merges": st.merges,
                "merge_rate_per_s": st.merges / t_max if t_max > 0 else float("nan"),
                "failed_merges": st.failed_merges,
                "mean_wait_s": mean_or_nan(st.waits),
                "entry_speed_mps": mean_or_nan(st.entry_speeds),
            }
        return out
