"""Static network data from a running simulation (lanes, links, speeds)."""

from __future__ import annotations


class NetworkQueries:
    """Static network data over a running libsumo/TraCI API (what site resolution needs)."""

    def __init__(self, api):
        self.api = api

    @classmethod
    def of(cls, api_or_queries) -> NetworkQueries:
        return api_or_queries if isinstance(api_or_queries, NetworkQueries) else cls(api_or_queries)

    def lane_length(self, lane: str) -> float | None:
        """Length of a lane [m]; None if the network has no such lane."""
        try:
            return float(self.api.lane.getLength(lane))
        except Exception:  # noqa: BLE001 - libsumo and TraCI raise different types
            return None

    def lane_edge(self, lane: str) -> str:
        return self.api.lane.getEdgeID(lane)

    def lane_max_speed(self, lane: str) -> float:
        """Speed limit of a lane [m/s]."""
        return float(self.api.lane.getMaxSpeed(lane))

    def internal_lanes(self, lane: str, target: str) -> list[str] | None:
        """Junction internal lanes from ``lane`` to ``target`` (empty without internal links;
        None if ``lane`` has no connection to ``target``)."""
        for link in self.api.lane.getLinks(lane):
            if link[0] != target:
                continue
            chain, via = [], link[4]
            while via and via.startswith(":") and via != target and len(chain) < 10:
                chain.append(via)  # an internal lane leads on through a single link
                links = self.api.lane.getLinks(via)
                via = links[0][0] if links else ""
            return chain
        return None
