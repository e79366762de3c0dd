"""The AV lane's line-up (vehicles in increasing s) and each AV's state."""

from __future__ import annotations

from sumo_hov.control.records import VehicleState


class LineUp:
    """Who is on the AV lane, in order, with each vehicle's :class:`VehicleState`, and which
    vehicles are *active*: those whose last update was not an exact no-op. Every other AV
    cruises at v_max with no acceleration at equilibrium spacing or more, and stays so
    exactly until its leader is active, so it is neither read nor computed
    (docs/PERFORMANCE.md)."""

    def __init__(self) -> None:
        self.ids: tuple[str, ...] = ()
        self.index: dict[str, int] = {}
        self.state: dict[str, VehicleState] = {}
        self.active: set[str] = set()

    def realign(self, ids: tuple[str, ...], ramp: dict[str, VehicleState]) -> None:
        """Carry each vehicle's state over to a new line-up (departures, merges, arrivals).

        A vehicle new to the lane (a departure, or a merged ramp vehicle with its state from
        ``ramp``) is active; a departure starts with no acceleration, no speed commanded yet,
        and no speed seen yet (so it adds nothing to Eqs. 6-7 in its first step).
        """
        state, active = self.state, self.active
        index = {vid: i for i, vid in enumerate(ids)}
        for vid in [vid for vid in state if vid not in index]:  # left the AV lane
            del state[vid]
            active.discard(vid)
        if len(state) < len(ids):
            for vid in ids:
                if vid not in state:
                    merged = ramp.get(vid)
                    state[vid] = merged.copy() if merged is not None else VehicleState()
                    active.add(vid)
        self.ids = ids
        self.index = index
