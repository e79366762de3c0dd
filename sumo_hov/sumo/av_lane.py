"""The AV lane from what a researcher knows of it: one of its lanes, or the vehicle class it alone
admits (``sumo-hov sites --av-lane-from`` / ``--av-class``; docs/PLUGIN.md, *Your OSM corridor*).

The AV lane is a chain of normal lanes joined by the network's connections, each admitting only
the AV class. Where a lane of it leads to two such lanes (an exit's deceleration lane beside the
through lane, both reserved to AVs), the chain goes on along the one from which it runs furthest;
two that run equally far are an error naming both.
"""

from __future__ import annotations

from sumo_hov.control.geometry import SiteError
from sumo_hov.sumo.netfile import load_net

_TIE = 1e-6
"""[m] Two continuations whose lengths differ by less than this run equally far."""


def _reserved(lane, av_class: str) -> bool:
    """Whether a sumolib lane is a normal lane that admits ``av_class`` and nothing else."""
    return lane.getID()[:1] != ":" and lane.getPermissions() == {av_class}


def _next_lanes(lane, av_class: str) -> list:
    """The reserved lanes a reserved lane leads to by its connections."""
    return [c.getToLane() for c in lane.getOutgoing() if _reserved(c.getToLane(), av_class)]


class _Chains:
    """The longest reserved chain from each lane (memoised; a loop of reserved lanes ends a chain)."""

    def __init__(self, av_class: str):
        self.av_class = av_class
        self._reach: dict[str, float] = {}

    def reach(self, lane) -> float:
        """Length [m] of the longest chain of reserved lanes starting with ``lane`` (found without
        recursion: a corridor's AV lane may have thousands of lanes)."""
        stack, on_path = [(lane, False)], set()
        while stack:
            node, expanded = stack.pop()
            lid = node.getID()
            if lid in self._reach:
                continue
            nxt = _next_lanes(node, self.av_class)
            if expanded:
                on_path.discard(lid)
                self._reach[lid] = node.getLength() + max((self._reach.get(n.getID(), 0.0) for n in nxt), default=0.0)
                continue
            on_path.add(lid)
            stack.append((node, True))
            stack += [(n, False) for n in nxt if n.getID() not in self._reach and n.getID() not in on_path]
        return self._reach[lane.getID()]

    def follow(self, first) -> list[str]:
        """The chain from ``first``: at each lane the reserved successor that runs furthest."""
        chain, lane = [first.getID()], first
        while nxt := _next_lanes(lane, self.av_class):
            ranked = sorted(nxt, key=self.reach, reverse=True)
            if len(ranked) > 1 and self.reach(ranked[0]) - self.reach(ranked[1]) < _TIE:
                first, second = ranked[0].getID(), ranked[1].getID()
                raise SiteError(
                    f"the AV lane splits after {lane.getID()} into {first} and {second}, which run equally far: "
                    "give the lanes with --av-lanes"
                )
            lane = ranked[0]
            if lane.getID() in chain:
                break
            chain.append(lane.getID())
        return chain


def trace_av_lane(net, first: str, av_class: str) -> list[str]:
    """The AV lane's normal lanes from ``first`` downstream (docs of the module).

    Raises:
        SiteError: ``first`` is no lane of the network, or does not admit only ``av_class``, or
            the chain splits into two that run equally far.
    """
    net = load_net(net)
    try:
        lane = net.getLane(first)
    except (KeyError, ValueError, IndexError):
        raise SiteError(f"--av-lane-from: no lane {first!r} in the network") from None
    if not _reserved(lane, av_class):
        allowed = sorted(lane.getPermissions())
        allowed = (
            " ".join(allowed[:4]) + (f" and {len(allowed) - 4} more classes" if len(allowed) > 4 else "") or "nothing"
        )
        raise SiteError(f"--av-lane-from: lane {first!r} admits {allowed}, not only {av_class!r}")
    return _Chains(av_class).follow(lane)


def av_lane_of_class(net, av_class: str) -> list[str]:
    """The AV lane as the longest chain of normal lanes that admit only ``av_class`` (ramps and
    acceleration lanes reserved to AVs too are shorter chains that end).

    Raises:
        SiteError: no lane admits only ``av_class``, or two chains that do not share a lane run
            equally far.
    """
    net = load_net(net)
    chains = _Chains(av_class)
    lanes = [lane for edge in net.getEdges() for lane in edge.getLanes() if _reserved(lane, av_class)]
    fed = {n.getID() for lane in lanes for n in _next_lanes(lane, av_class)}
    starts = sorted((lane for lane in lanes if lane.getID() not in fed), key=chains.reach, reverse=True)
    if not starts:
        raise SiteError(f"--av-class: no lane of the network admits only {av_class!r}")
    if len(starts) > 1 and chains.reach(starts[0]) - chains.reach(starts[1]) < _TIE:
        raise SiteError(f"--av-class: two AV lanes of {av_class!r} run equally far, from {starts[0].getID()} "
                        f"and {starts[1].getID()}: give one with --av-lane-from")  # fmt: skip
    return chains.follow(starts[0])
