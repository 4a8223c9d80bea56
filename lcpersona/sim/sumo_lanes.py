"""The lanes of a route through a SUMO network, by SUMO lane id: which road lane each route lane is
(:attr:`~lcpersona.sim.sumo_net.Route.lane_index`), which lanes are beside the road
(:attr:`~lcpersona.sim.sumo_net.Route.off_route`), and which extra lanes end into lane 0
(:attr:`~lcpersona.sim.sumo_net.Route.merging`). Perception places and marks vehicles by them
(:mod:`lcpersona.sim.sumo_bridge`)."""

from __future__ import annotations

from typing import Any

__all__ = ["lane_maps", "merging_lanes"]


def merging_lanes(chain: list[Any], n_through: int) -> frozenset[str]:
    """The route's extra right lanes (and their junction lanes) that end into lane 0 (see
    :attr:`~lcpersona.sim.sumo_net.Route.merging`): walked from the route's end back, an extra lane
    is an exit lane when one of its connections leaves the route or runs into an exit lane of the
    next edge; every other one ends, and its vehicles merge into lane 0."""
    route_ids = {e.getID() for e in chain}
    exits: set[str] = set()
    merging: set[str] = set()
    for e in reversed(chain):
        lanes = e.getLanes()
        for ln in lanes[: len(lanes) - n_through]:
            cons = ln.getOutgoing()
            leaves = any(c.getTo().getID() not in route_ids or c.getToLane().getID() in exits for c in cons)
            (exits if leaves else merging).add(ln.getID())
            if not leaves:
                merging.update(c.getViaLaneID() for c in cons if c.getViaLaneID())
    return frozenset(merging)


def lane_maps(net: Any, chain: list[Any], n_through: int) -> tuple[dict[str, int], frozenset[str]]:
    """The route's lanes by SUMO lane id (see :class:`~lcpersona.sim.sumo_net.Route`) and the lanes beside it."""
    on_route = {e.getID(): len(e.getLanes()) - n_through for e in chain}  # edge -> index of through lane 0
    index: dict[str, int] = {}
    off: set[str] = set()
    for e in net.getEdges(withInternal=False):
        first = on_route.get(e.getID())
        for ln in e.getLanes():
            if first is None:
                off.add(ln.getID())
            else:
                index[ln.getID()] = ln.getIndex() - first
            for con in ln.getOutgoing():
                via = con.getViaLaneID()
                if not via:
                    continue
                to_first = on_route.get(con.getTo().getID())
                if first is not None and to_first is not None:
                    index[via] = con.getToLane().getIndex() - to_first
                elif to_first is None:
                    off.add(via)  # towards another road (an exit); a junction lane onto the route is
                    # neither: a vehicle on it is merging, placed by its position (a cut-in as it comes)
    return index, frozenset(off)
