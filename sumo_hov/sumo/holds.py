"""Holding a user's ramp vehicle at x_g with a SUMO stop, whatever speed it arrives with.

SUMO refuses a stop that a vehicle cannot reach braking at its vType's ``decel`` ("too close to
brake"). A ramp vehicle of a user's demand is given its stop at x_g when it departs; one that
departs fast (``departSpeed="max"`` with a ``speedFactor`` above 1, a ``speedDev`` > 0 draws them)
on a short ramp may need more than ``decel`` to stop there. It then gets the deceleration it
needs (times :data:`MARGIN`, at most its ``emergencyDecel``) until it is released
(docs/PLUGIN.md, *Errors and warnings*); one that cannot stop there even at its
``emergencyDecel``, or whose stop SUMO refuses for another reason, is a ControlError naming it.
"""

from __future__ import annotations

from sumo_hov.control.policing import ControlError

MARGIN = 1.1
"""The raised deceleration is the one needed to stop exactly at x_g, times this."""


class Holds:
    """The stops at x_g of one simulation (``vehicle``: libsumo's or TraCI's vehicle domain)."""

    def __init__(self, vehicle):
        self._vehicle = vehicle
        self.raised: dict[str, tuple[float, float]] = {}
        """Vehicle -> (its vType's decel, the deceleration it was given to stop at x_g) [m/s^2]."""
        self.count = 0
        """Vehicles that were given more than their decel to stop at x_g."""
        self.max_decel = 0.0
        """The largest deceleration given [m/s^2]."""

    def stop_at(self, vid: str, lane: str, pos: float) -> None:
        """Stop ``vid`` with its front at ``pos`` on ``lane`` until it is resumed."""
        edge, _, index = lane.rpartition("_")
        try:
            self._vehicle.setStop(vid, edge, pos=pos, laneIndex=int(index), duration=1e7)
            return
        except Exception as err:  # noqa: BLE001 - libsumo and TraCI raise different types
            refused = err
        need = self._needed(vid, lane, pos)
        decel, emergency = self._vehicle.getDecel(vid), self._vehicle.getEmergencyDecel(vid)
        where = f"hold: ramp vehicle {vid!r} cannot stop at x_g, {pos:.1f} m on {lane!r}"
        if need is None or need <= decel:  # refused for another reason than braking
            raise ControlError(f"{where}: {refused}") from None
        if need > emergency:
            raise ControlError(f"{where} (it needs {need:.1f} m/s², its emergencyDecel is {emergency:g}): {refused}; "
                               "move x_g downstream or let it depart slower") from None  # fmt: skip
        given = min(need * MARGIN, emergency)
        self._vehicle.setDecel(vid, given)
        try:
            self._vehicle.setStop(vid, edge, pos=pos, laneIndex=int(index), duration=1e7)
        except Exception as err:  # noqa: BLE001 - as above
            self._vehicle.setDecel(vid, decel)
            raise ControlError(f"{where} even at {given:.1f} m/s²: {err}") from None
        self.raised[vid] = (decel, given)
        self.count += 1
        self.max_decel = max(self.max_decel, given)

    def _needed(self, vid: str, lane: str, pos: float) -> float | None:
        """v^2 / (2 d) to stop at ``pos`` on ``lane`` from where ``vid`` is (None: not on the way there
        on that lane; SUMO's own route distance is used)."""
        edge, _, index = lane.rpartition("_")
        distance = self._vehicle.getDrivingDistance(vid, edge, pos, int(index))
        if not 0.0 < distance < 1e12:
            return None
        return self._vehicle.getSpeed(vid) ** 2 / (2.0 * distance)

    def resumed(self, vid: str) -> None:
        """``vid`` left its stop: its vType's deceleration is back."""
        raised = self.raised.pop(vid, None)
        if raised is not None:
            self._vehicle.setDecel(vid, raised[0])
