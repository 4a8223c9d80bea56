"""A route that enters the motorway from an on-ramp (:func:`lcpersona.sim.sumo_net.load_route`):
the ramp edges it starts on, the acceleration lane they run into (the road's lane -1, to its
``entry_end``), and the carriageway behind the road's start, which the ego's perception and the
background traffic need (the road's reference line begins at the acceleration lane).

SUMO facts used: an on-ramp with a parallel acceleration lane runs into a lane to the right of the
next edge's through lanes (lanes are added and dropped on the right); its vehicles must change
left before that lane ends. A vehicle's position along a lane (``getLanePosition``) is its front
bumper's distance from the lane's start; junction ("internal", ``:``-prefixed) lanes connect the
edges' lanes.
"""

from __future__ import annotations

from typing import Any

from lcpersona.sim.road import PolylineLine

__all__ = ["UPSTREAM_REACH", "VCLASS", "car_lanes", "entry_end", "split_entry", "upstream_chain", "upstream_lanes"]
#: The SUMO vehicle class whose lanes a route follows.
VCLASS = "passenger"


def car_lanes(edge: Any) -> list[Any]:
    return [ln for ln in edge.getLanes() if ln.allows(VCLASS)]


def split_entry(chain: list[Any]) -> tuple[list[Any], list[Any], Any]:
    """(ramp edges, the rest, the acceleration lane) of a route that starts on an on-ramp: leading
    edges every car lane of which runs only into lanes to the right of the next edge's through lanes
    (the through lanes: the leftmost ``n`` of each edge after it, ``n`` their smallest count).
    A route that starts on the carriageway: ([], chain, None)."""
    for j in range(len(chain) - 1):
        rest = chain[j + 1 :]
        n_main = min(len(car_lanes(e)) for e in rest)
        nxt = rest[0]
        first = len(nxt.getLanes()) - n_main  # index of the next edge's rightmost through lane
        into = [c.getToLane() for ln in car_lanes(chain[j]) for c in ln.getOutgoing() if c.getTo() is nxt]
        if not into or any(t.getIndex() >= first for t in into):
            return [], chain, None  # it runs into the through lanes (or nowhere): not a ramp
        if len(rest) == 1 or all(len(car_lanes(e)) >= n_main for e in rest):
            return chain[: j + 1], rest, min(into, key=lambda t: t.getIndex())
    return [], chain, None


def entry_end(lane: Any, ref: PolylineLine, n_through: int) -> float:
    """The station [m] where the acceleration lane ``lane`` ends: its last point (followed on through
    the edges it continues on to the right of their ``n_through`` through lanes), on the road's
    reference line."""
    end = lane
    seen = {lane.getID()}
    while True:
        nxt = [c.getToLane() for c in end.getOutgoing() if c.getToLane().getID() not in seen]
        onward = [t for t in nxt if t.getIndex() < len(t.getEdge().getLanes()) - n_through]
        if not onward:
            break
        end = onward[0]
        seen.add(end.getID())
    x, y = end.getShape()[-1]
    s, _ = ref.to_sl(x, y)
    ref.seek(0.0)
    return float(s)


#: How far back [m] the carriageway before an entering route's start is perceived (Route.upstream).
UPSTREAM_REACH = 400.0


def upstream_lanes(net: Any, first: Any, n_through: int, ramp: set[str]) -> dict[str, tuple[int, float]]:
    """Route.upstream for a road whose first edge is ``first``: the lanes of the edges (other than
    the ramp's) that run into its through lanes, and their junction lanes, followed back up to
    UPSTREAM_REACH metres, each with its road lane and the station where it starts."""
    out: dict[str, tuple[int, float]] = {}
    base = len(first.getLanes()) - n_through  # index of the first edge's through lane 0
    stack: list[tuple[Any, int, float]] = []  # (lane, road lane, station of its end)
    for e in first.getIncoming():
        if e.getID() in ramp:
            continue
        for ln in e.getLanes():
            for con in ln.getOutgoing():
                to = con.getToLane()
                if con.getTo() is not first or to.getIndex() < base:
                    continue
                k, end = to.getIndex() - base, 0.0
                if con.getViaLaneID():
                    via = net.getLane(con.getViaLaneID())
                    end = -via.getLength()
                    out[via.getID()] = (k, end)
                stack.append((ln, k, end))
    while stack:
        ln, k, end = stack.pop()
        if ln.getID() in out or end < -UPSTREAM_REACH:
            continue
        start = end - ln.getLength()
        out[ln.getID()] = (k, start)
        stack.extend((prev, k, start) for prev in ln.getIncoming() if prev.getEdge().getID() not in ramp)
    return out


def upstream_chain(net: Any, first: Any, upstream: dict[str, tuple[int, float]]) -> tuple[tuple[str, float], ...]:
    """Route.upstream_edges from Route.upstream: the edges of those lanes that lead into ``first``
    one after the other, in driving order, each with the station of its start (a carriageway that
    branches upstream is followed along its nearest edge's predecessor only)."""
    starts: dict[str, float] = {}
    for lane_id, (_k, lane_start) in upstream.items():
        if not lane_id.startswith(":"):
            edge_id = net.getLane(lane_id).getEdge().getID()
            starts[edge_id] = min(starts.get(edge_id, 0.0), lane_start)
    out: list[tuple[str, float]] = []
    nxt = first
    for edge_id, start in sorted(starts.items(), key=lambda item: -item[1]):
        edge = net.getEdge(edge_id)
        if nxt not in edge.getOutgoing():
            break
        out.append((edge_id, start))
        nxt = edge
    return tuple(reversed(out))
