"""A SUMO network file read with sumolib: the network queries of site resolution without a simulation."""

from __future__ import annotations

from pathlib import Path

from sumo_hov.control.geometry import SiteError
from sumo_hov.sumo.queries import NetworkQueries

__all__ = ["SumolibQueries", "load_net"]


def load_net(net):
    """A ``sumolib.net.Net`` with its junction internal lanes, from a ``Net`` or a path.

    Raises:
        FileNotFoundError: no file at the path.
        SiteError: the file is not a SUMO network.
    """
    if not isinstance(net, str | Path):
        return net
    import sumolib

    path = Path(net)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        loaded = sumolib.net.readNet(str(path), withInternal=True)
    except Exception as err:  # noqa: BLE001 - lxml and sax raise unrelated types
        reason = " ".join(str(err).split()[:20])
        raise SiteError(f"{path}: not a readable SUMO network ({type(err).__name__}: {reason})") from None
    if not loaded.getEdges():
        raise SiteError(f"{path}: not a SUMO network (no edges)")
    return loaded


class SumolibQueries(NetworkQueries):
    """The network queries of site resolution (:class:`sumo_hov.sumo.queries.NetworkQueries`) on a
    ``sumolib`` network read with its internal lanes, instead of a running simulation."""

    def __init__(self, net):
        super().__init__(None)
        self.net = load_net(net)

    def lane(self, lane_id: str):
        """The sumolib lane, or None if the network has no such lane."""
        try:
            return self.net.getLane(lane_id)
        except (KeyError, ValueError, IndexError):
            return None

    def lane_length(self, lane: str) -> float | None:
        found = self.lane(lane)
        return None if found is None else float(found.getLength())

    def lane_edge(self, lane: str) -> str:
        return self.net.getLane(lane).getEdge().getID()

    def lane_max_speed(self, lane: str) -> float:
        return float(self.net.getLane(lane).getSpeed())

    def internal_lanes(self, lane: str, target: str) -> list[str] | None:
        source = self.lane(lane)
        if source is None:
            return None
        for conn in source.getOutgoing():
            if conn.getToLane().getID() != target:
                continue
            chain, via = [], conn.getViaLaneID()
            while via and via.startswith(":") and via != target and len(chain) < 10:
                internal = self.lane(via)
                if internal is None:
                    raise SiteError(
                        f"junction lane {via!r} (from {lane!r} to {target!r}) is not in the network: "
                        "read it with sumolib.net.readNet(path, withInternal=True)"
                    )
                chain.append(via)  # an internal lane leads on through a single connection
                outgoing = internal.getOutgoing()
                via = (outgoing[0].getViaLaneID() or outgoing[0].getToLane().getID()) if outgoing else ""
            return chain
        return None
