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

    def newcomers(self, ids: tuple[str, ...]) -> list[str]:
        """The vehicles of the line-up ``ids`` that have no state yet, in line-up order."""
        new = set(ids).difference(self.state)
        return sorted(new, key=ids.index) if len(new) > 1 else list(new)

    def realign(self, ids: tuple[str, ...], new: list[str], ramp: dict[str, VehicleState]) -> None:
        """Carry each vehicle's state over to a new line-up (departures, merges, arrivals);
        ``new``: its :meth:`newcomers`.

        A vehicle new to the lane (a departure, or a merged ramp vehicle with its state from
        ``ramp``) is active; a departure starts with no acceleration, no speed commanded yet,
        and no speed seen yet (so it adds nothing to Eqs. 6-7 in its first step).
        """
        state, active = self.state, self.active
        index = dict(zip(ids, range(len(ids)), strict=True))
        if len(state) + len(new) != len(ids):  # some left the AV lane
            for vid in state.keys() - index.keys():
                del state[vid]
                active.discard(vid)
        for vid in new:
            merged = ramp.get(vid)
            state[vid] = merged.copy() if merged is not None else VehicleState()
            active.add(vid)
        self.ids = ids
        self.index = index
