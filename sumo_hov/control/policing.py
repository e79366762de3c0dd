"""Who may be on the AV lane, and which vehicles SUMO must never teleport.

Only AVs and the ramp vehicles the controller merged may drive on the AV lane; a vehicle of
the controller's that SUMO teleports would reach the AV lane unmerged. Either stops the run
with a :class:`ControlError` that says what to change (docs/PLUGIN.md).
"""

from __future__ import annotations

from collections.abc import Callable, Container, Iterable

from sumo_hov.control.records import Phase

_MERGING = Phase.MERGING


class ControlError(RuntimeError):
    """The simulation did something the controller cannot go on from: a vehicle that is not
    an AV on the AV lane, a ramp vehicle there without a merge, a teleported vehicle."""


class Policing:
    """The checks on vehicles new to the AV lane and on SUMO's teleports.

    Args:
        sites: the controller's sites (:class:`sumo_hov.control.site_logic.SiteLogic`): their
            ramp vehicles and ramp types.
        av_types: vTypes that may drive on the AV lane.
        demand_ramp_types: vTypes of the ramp vehicles of the user's demand.
        vehicle_type: vehicle -> its vType (read from SUMO only to name an intruder).
    """

    def __init__(
        self, sites: list, av_types: frozenset[str], demand_ramp_types: frozenset[str],
        vehicle_type: Callable[[str], str],
    ):  # fmt: skip
        self._sites, self._av_types, self._ramp_types = sites, av_types, demand_ramp_types
        self._vehicle_type = vehicle_type

    def newcomer(self, vid: str, departed_type: str | None, foreign: bool, merged: bool) -> bool:
        """Raise ControlError unless ``vid``, new on the AV lane, may be there: an AV that
        departed there (``departed_type``) or came from another lane, or a ramp vehicle
        (``merged``: one of a site's) whose merge was ordered. True for an AV that joined."""
        if foreign:
            raise ControlError(self.intrusion(vid, self._vehicle_type(vid)))
        if merged:
            if not self._merged_now(vid):
                raise ControlError(f"ramp vehicle {vid!r} reached the AV lane without a merge by the controller")
            return False
        vtype, joined = departed_type, False
        if vtype is None:  # came from another lane: a join
            vtype = self._vehicle_type(vid)
            if vtype not in self._av_types:
                raise ControlError(self.intrusion(vid, vtype))
            joined = True
        if vtype in self._ramp_types or self._is_ramp_head(vid):
            raise ControlError(
                f"ramp vehicle {vid!r} (vType {vtype!r}) reached the AV lane without a merge by the controller"
            )
        return joined

    def intrusion(self, vid: str, vtype: str) -> str:
        """The message for a vehicle of a vType that may not be on the AV lane."""
        ramp = sorted({t for logic in self._sites for t in logic.site.ramp_types})
        return (
            f"vehicle {vid!r} of vType {vtype!r} is on the AV lane, and {vtype!r} is neither an AV type "
            f"({', '.join(sorted(self._av_types - set(ramp)))}) nor a ramp type ({', '.join(ramp)}): add it to "
            "av_types (mainline AVs) or to its site's ramp_types, or restrict the AV lane's permissions"
        )

    @staticmethod
    def teleports(teleports: Iterable[str], *watched: Container[str]) -> None:
        """No vehicle of the controller's (in any of ``watched``: on the AV lane, a site's ramp
        vehicle, queued at a site) may be teleported: it would reach the AV lane unmerged."""
        for vid in teleports:
            if any(vid in group for group in watched):
                raise ControlError(
                    f"SUMO teleported vehicle {vid!r} (a vehicle on the AV lane or queued at a site): run SUMO "
                    "with --time-to-teleport -1 (docs/PLUGIN.md)"
                )

    def _is_ramp_head(self, vid: str) -> bool:
        return any(
            att is not None and att.vid == vid for logic in self._sites for att in (logic.attempt, logic.next_attempt)
        )

    def _merged_now(self, vid: str) -> bool:
        return any(logic.attempt is not None and logic.attempt.vid == vid and logic.attempt.phase is _MERGING
                   for logic in self._sites)  # fmt: skip
