"""Roads from SUMO networks: build a motorway with ``netconvert`` from lcpersona's own description,
and read any SUMO ``.net.xml`` route into lcpersona's road model.

**The road a route gives.** A route is a chain of edges (``--net`` with a start and an end edge,
or the longest path of the network). Its *through lanes* are the lanes every edge of the route
has: the leftmost ``n`` lanes of each edge, where ``n`` is the smallest lane count along the route
(motorway lanes are added and dropped on the right: acceleration lanes, deceleration lanes). The
road's reference line is the centre of the rightmost through lane, edge after edge, joined through
the junctions' internal lanes (:class:`~lcpersona.sim.road.PolylineLine`); lane ``k`` is ``k`` lane
widths to its left. Lanes to the right of the through lanes (the extra lane of a junction) are not
the ego's to drive (the road edge is the through lanes' right border), but the vehicles on them are
seen, so a merging car is a cut-in from the right. Speed limits come per edge (the lowest of its
through lanes).
"""

from __future__ import annotations

import itertools
import math
import os
import shutil
import subprocess
import sys
import tempfile
import xml.sax
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from lcpersona.errors import NetworkError
from lcpersona.files import atomic_write_bytes, read_text
from lcpersona.sim.road import PolylineLine, Road
from lcpersona.sim.sumo_entry import VCLASS, car_lanes, entry_end, split_entry, upstream_chain, upstream_lanes
from lcpersona.sim.sumo_lanes import lane_maps, merging_lanes

__all__ = [
    "DEFAULT_DESCRIPTION",
    "MotorwayDescription",
    "RampSpec",
    "Route",
    "build_network",
    "default_network",
    "load_description",
    "load_route",
    "netconvert_binary",
    "resolve_network",
    "shipped_networks",
]

FloatArray = npt.NDArray[np.float64]
KMH = 1 / 3.6
SHAPE_STEP = 10.0  # [m] spacing of the points of a built edge's shape (chord error < 2 cm at R >= 800 m)
RAMP_SWING = 60.0  # [m] how far from the carriageway a ramp starts / ends
RAMP_KINDS = ("entry", "exit", "lane")
DEFAULT_DESCRIPTION = "motorway.yaml"
DEFAULT_NETWORK = "motorway.net.xml"


@dataclass(frozen=True)
class RampSpec:
    """A ramp on the right: ``kind`` "entry" (on-ramp), "exit" (off-ramp) or "lane" (a lane added on
    the right and dropped again, no ramp road: from ``at`` = 0 it is a lane drop); the extra lane runs
    from ``at`` for ``lane_length`` metres (along the carriageway's left edge); the ramp road is
    ``length`` long."""

    kind: str
    at: float
    lane_length: float
    length: float
    speed: float  # [m/s]


@dataclass(frozen=True)
class MotorwayDescription:
    """A one-direction motorway: ``lanes`` through lanes of ``lane_width`` at ``speed`` [m/s], an
    alignment of (length [m], curvature [1/m]) pieces for the carriageway's left edge, and ramps."""

    name: str
    lanes: int
    lane_width: float
    speed: float
    alignment: tuple[tuple[float, float], ...]
    ramps: tuple[RampSpec, ...]

    @property
    def length(self) -> float:
        return float(sum(p[0] for p in self.alignment))


def _num(data: dict[str, Any], key: str, where: str, source: str, lo: float, hi: float) -> float:
    if key not in data:
        raise NetworkError(f"{source}: missing field '{where}{key}'.")
    v = data[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or not lo <= v <= hi:
        raise NetworkError(f"{source}: '{where}{key}' must be a number in [{lo:g}, {hi:g}]. Got {v!r} instead.")
    return float(v)


def _mapping(data: Any, allowed: set[str], where: str, source: str) -> dict[str, Any]:
    if not isinstance(data, dict):
        raise NetworkError(f"{source}: '{where or 'the file'}' must be a mapping. Got {type(data).__name__} instead.")
    extra = sorted(set(data) - allowed)
    if extra:
        raise NetworkError(f"{source}: unknown field '{where}{extra[0]}'; allowed: {', '.join(sorted(allowed))}.")
    return data


def parse_description(data: Any, source: str = "<memory>") -> MotorwayDescription:
    """A :class:`MotorwayDescription` from parsed YAML (every field checked, one-line errors)."""
    top = _mapping(data, {"name", "lanes", "lane_width", "speed_kmh", "alignment", "ramps"}, "", source)
    lanes = _num(top, "lanes", "", source, 1, 8)
    if lanes != int(lanes):
        raise NetworkError(f"{source}: 'lanes' must be an integer in [1, 8]. Got {top['lanes']!r} instead.")
    width = _num(top, "lane_width", "", source, 2.5, 6.0)
    speed = _num(top, "speed_kmh", "", source, 10.0, 300.0) * KMH
    pieces_raw = top.get("alignment")
    if not isinstance(pieces_raw, list) or not pieces_raw:
        raise NetworkError(f"{source}: 'alignment' must be a non-empty list of straight / arc pieces.")
    pieces: list[tuple[float, float]] = []
    for i, raw in enumerate(pieces_raw):
        piece = _mapping(raw, {"straight", "arc"}, f"alignment[{i}].", source)
        if len(piece) != 1:
            raise NetworkError(f"{source}: 'alignment[{i}]' must be one of {{straight: m}} or {{arc: {{...}}}}.")
        if "straight" in piece:
            pieces.append((_num(piece, "straight", f"alignment[{i}].", source, 1.0, 1e5), 0.0))
        else:
            arc = _mapping(piece["arc"], {"radius", "angle"}, f"alignment[{i}].arc.", source)
            radius = _num(arc, "radius", f"alignment[{i}].arc.", source, 50.0, 1e5)
            angle = _num(arc, "angle", f"alignment[{i}].arc.", source, -180.0, 180.0)
            if angle == 0:
                raise NetworkError(f"{source}: 'alignment[{i}].arc.angle' must not be 0.")
            pieces.append((radius * math.radians(abs(angle)), math.copysign(1.0 / radius, angle)))
    total = sum(p[0] for p in pieces)
    ramps: list[RampSpec] = []
    for i, raw in enumerate(top.get("ramps") or []):
        r = _mapping(raw, {"kind", "at", "lane_length", "length", "speed_kmh"}, f"ramps[{i}].", source)
        kind = r.get("kind")
        if kind not in RAMP_KINDS:
            raise NetworkError(
                f"{source}: 'ramps[{i}].kind' must be one of {', '.join(RAMP_KINDS)}. Got {kind!r} instead."
            )
        where = f"ramps[{i}]."
        if kind == "lane":  # an added lane and its drop: no ramp road
            extra = sorted(set(r) & {"length", "speed_kmh"})
            if extra:
                raise NetworkError(f"{source}: '{where}{extra[0]}' is for ramps; a 'lane' has only at and lane_length.")
            spec = RampSpec(
                kind=kind,
                at=_num(r, "at", where, source, 0.0, total),
                lane_length=_num(r, "lane_length", where, source, 50.0, 1e5),
                length=0.0,
                speed=0.0,
            )
        else:
            spec = RampSpec(
                kind=kind, at=_num(r, "at", where, source, 1.0, total),
                lane_length=_num(r, "lane_length", where, source, 50.0, 2000.0),
                length=_num(r, "length", where, source, 100.0, 5000.0),
                speed=_num(r, "speed_kmh", where, source, 10.0, 300.0) * KMH,
            )  # fmt: skip
        if spec.at + spec.lane_length > total - 50.0 or (kind == "entry" and spec.at < spec.length * 0.5):
            raise NetworkError(f"{source}: 'ramps[{i}]' does not fit on the {total:g} m alignment.")
        ramps.append(spec)
    ramps.sort(key=lambda r: r.at)
    for a, b in itertools.pairwise(ramps):
        if b.at < a.at + a.lane_length + 50.0:
            raise NetworkError(f"{source}: the ramps at {a.at:g} m and {b.at:g} m overlap (keep 50 m between them).")
    name = top.get("name", Path(source).stem)
    return MotorwayDescription(str(name), int(lanes), width, speed, tuple(pieces), tuple(ramps))


def load_description(path: str | Path) -> MotorwayDescription:
    """Read a motorway description (YAML)."""
    from lcpersona.sim.scenario import load_yaml

    text = read_text(path, what="the motorway description", error=NetworkError)
    try:
        data = load_yaml(text)
    except Exception as exc:  # yaml's errors have no common base worth naming
        raise NetworkError(f"{path}: not valid YAML ({str(exc).splitlines()[0]}).") from None
    return parse_description(data, str(path))


# ---------------------------------------------------------------------------------------- building
def netconvert_binary() -> str:
    """The ``netconvert`` of the SUMO installed with lcpersona (the interpreter's bin/ first)."""
    local = Path(sys.executable).parent / "netconvert"
    if local.exists():
        return str(local)
    found = shutil.which("netconvert")
    if found is None:
        raise NetworkError("netconvert was not found: install SUMO with lcpersona (pip install eclipse-sumo).")
    return found


def _pts(points: list[tuple[float, float]]) -> str:
    return " ".join(f"{x:.3f},{y:.3f}" for x, y in points)


def _plain_xml(desc: MotorwayDescription) -> tuple[str, str, str]:
    """(nodes, edges, connections) plain-XML files of the description."""
    left = PolylineLine.from_arcs(desc.alignment, step=2.0)
    n, w = desc.lanes, desc.lane_width
    total = left.length
    # main-line cut points: where an extra lane starts and ends
    cuts = [(0.0, "start")]
    for i, r in enumerate(desc.ramps):
        cuts += [(r.at, f"{r.kind}{i}a")] if r.at > 0 else []  # a lane from the start: the start node
        cuts.append((r.at + r.lane_length, f"{r.kind}{i}b"))
    cuts.append((total, "end"))
    nodes = [
        f'  <node id="{name}" x="{left.to_xy(s, 0.0)[0]:.3f}" y="{left.to_xy(s, 0.0)[1]:.3f}"/>' for s, name in cuts
    ]
    edges: list[str] = []
    cons: list[str] = []

    def shape(s0: float, s1: float, offset: Any = None) -> list[tuple[float, float]]:
        k = max(math.ceil((s1 - s0) / SHAPE_STEP), 1)
        ss = np.linspace(s0, s1, k + 1)
        return [left.to_xy(float(s), 0.0 if offset is None else float(offset(s))) for s in ss]

    border = w * n  # the through lanes' right border: a ramp's left border meets it
    main_ids: list[tuple[str, int]] = []
    for j in range(len(cuts) - 1):
        (s0, a), (s1, b) = cuts[j], cuts[j + 1]
        # one extra lane where a ramp's (or an added) lane runs
        lanes = n + sum(1 for r in desc.ramps if r.at - 1e-6 <= s0 < r.at + r.lane_length - 1e-6)
        eid = f"main{j}"
        main_ids.append((eid, lanes))
        edges.append(
            f'  <edge id="{eid}" from="{a}" to="{b}" numLanes="{lanes}" speed="{desc.speed:.3f}" width="{w:g}" '
            f'priority="10" shape="{_pts(shape(s0, s1))}"/>'
        )
    for i, r in enumerate(desc.ramps):
        if r.kind == "lane":
            continue
        rid = f"{r.kind}ramp{i}"
        entry = r.kind == "entry"
        # an on-ramp swings in to the carriageway's right border at `at`; an off-ramp swings out after its lane
        s_beg = max(r.at - r.length, 0.0) if entry else r.at + r.lane_length
        s_end = r.at if entry else min(s_beg + r.length, total)
        near = s_end if entry else s_beg  # where the ramp meets the extra lane

        def offset(s: float, near: float = near, span: float = s_end - s_beg) -> float:
            return -border - RAMP_SWING * ((s - near) / span) ** 2

        pts = shape(s_beg, s_end, offset)
        free = f"{rid}_from" if entry else f"{rid}_to"  # the ramp's node away from the carriageway
        x, y = pts[0] if entry else pts[-1]
        nodes.append(f'  <node id="{free}" x="{x:.3f}" y="{y:.3f}"/>')
        frm, to = (free, f"{r.kind}{i}a") if entry else (f"{r.kind}{i}b", free)
        edges.append(
            f'  <edge id="{rid}" from="{frm}" to="{to}" numLanes="1" speed="{r.speed:.3f}" '
            f'width="{w:g}" priority="5" shape="{_pts(pts)}"/>'
        )
    # lane-to-lane connections: through lanes keep their place counted from the left
    for j in range(len(main_ids) - 1):
        (e0, n0), (e1, n1) = main_ids[j], main_ids[j + 1]
        for k in range(n):
            cons.append(f'  <connection from="{e0}" to="{e1}" fromLane="{n0 - n + k}" toLane="{n1 - n + k}"/>')
        if n1 > n0 and cuts[j + 1][1].startswith(("exit", "lane")):  # a deceleration / added lane opens on the right
            cons.append(f'  <connection from="{e0}" to="{e1}" fromLane="0" toLane="0"/>')
    for i, r in enumerate(desc.ramps):
        if r.kind == "lane":
            continue
        rid = f"{r.kind}ramp{i}"
        j = next(k for k, (s, name) in enumerate(cuts) if name == f"{r.kind}{i}a")
        if r.kind == "entry":
            cons.append(f'  <connection from="{rid}" to="{main_ids[j][0]}" fromLane="0" toLane="0"/>')
        else:
            cons.append(f'  <connection from="{main_ids[j][0]}" to="{rid}" fromLane="0" toLane="0"/>')
    head = '<?xml version="1.0" encoding="UTF-8"?>\n'
    return (
        head + "<nodes>\n" + "\n".join(nodes) + "\n</nodes>\n",
        head + "<edges>\n" + "\n".join(edges) + "\n</edges>\n",
        head + "<connections>\n" + "\n".join(cons) + "\n</connections>\n",
    )


def build_network(desc: MotorwayDescription | str | Path, out: str | Path) -> Path:
    """Build the SUMO network of a motorway description with netconvert; written atomically."""
    if not isinstance(desc, MotorwayDescription):
        desc = load_description(desc)
    out = Path(out)
    nod, edg, con = _plain_xml(desc)
    with tempfile.TemporaryDirectory(prefix="lcpersona-net-") as tmp:
        d = Path(tmp)
        (d / "m.nod.xml").write_text(nod, encoding="utf-8")
        (d / "m.edg.xml").write_text(edg, encoding="utf-8")
        (d / "m.con.xml").write_text(con, encoding="utf-8")
        cmd = [
            netconvert_binary(), "--node-files", str(d / "m.nod.xml"), "--edge-files", str(d / "m.edg.xml"),
            "--connection-files", str(d / "m.con.xml"), "--output-file", str(d / "m.net.xml"),
            "--offset.disable-normalization", "true", "--no-turnarounds", "true", "--no-warnings", "true",
            "--output.street-names", "false",
        ]  # fmt: skip
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env={**os.environ, "LC_ALL": "C"})
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or ["no message"])[-1]
            raise NetworkError(f"netconvert failed on the description '{desc.name}': {last}")
        atomic_write_bytes(out, (d / "m.net.xml").read_bytes())
    return out


def default_network() -> Path:
    """The shipped default motorway network (built from ``motorway.yaml``)."""
    return Path(str(resources.files("lcpersona") / "data" / "roads" / DEFAULT_NETWORK))


def shipped_networks() -> dict[str, Path]:
    """The networks shipped with lcpersona by name (``motorway``, ``three_lane``, ``lane_drop``),
    each built by netconvert from the description of the same name next to it."""
    roads = default_network().parent
    return {p.name.removesuffix(".net.xml"): p for p in sorted(roads.glob("*.net.xml"))}


def resolve_network(name: str) -> Path:
    """A shipped network's name, or a path to any SUMO network (a bare name that is neither is refused)."""
    shipped = shipped_networks()
    if name in shipped:
        return shipped[name]
    path = Path(name)
    if not path.exists() and path.suffix == "" and len(path.parts) == 1:
        raise NetworkError(
            f"no network '{name}': give a .net.xml path or one of the shipped ones: {', '.join(shipped)}."
        )
    return path


# ----------------------------------------------------------------------------------------- reading
@dataclass(frozen=True, eq=False)
class Route:
    """A route through a SUMO network and the road it gives the ego.

    Attributes:
        net_path: the network file.
        edges: the route's edge ids, in driving order.
        road: the through lanes as a :class:`Road` (curved reference line, lanes, speed limits).
        edge_starts: station of each route edge's start on the road [m].
        n_lanes: lane count of each route edge (through lanes plus extra ones on the right).
        on_ramps: (ramp edge, route edge it joins) for every edge outside the route that feeds it.
        off_ramps: (route edge, ramp edge) for every edge outside the route that leaves it.
        lane_shapes: every non-internal lane of the network as an (N, 2) polyline, for maps.
        speed_limit: the highest limit along the route [m/s].
        lane_index: SUMO lane id -> the road's lane for every lane of a route edge and every junction
            lane between two route edges (0: the rightmost through lane; -1, -2: extra lanes to its
            right, such as an acceleration lane); perception places vehicles by it, not by position.
        off_route: the lanes of every other edge, and the junction lanes towards them: a vehicle there
            is beside the road (a ramp) or not on it (a crossing road), whatever its position says. A
            junction lane from a ramp onto the route is in neither: a vehicle there is merging.
        entry_from: the on-ramp edges a route that enters the motorway starts on (empty: it starts on
            the carriageway). The road then starts at the acceleration lane the ramp runs into (lane
            -1, ``road.entry_end`` long), where the ego starts: the ramp itself is not driven.
        upstream: on such a route, the carriageway before the road's start (the through lanes that
            run beside the ramp into the road's first edge, and their junction lanes, followed back
            UPSTREAM_REACH metres): SUMO lane id -> (the road's lane, the station of the lane's
            start [m], < 0). A vehicle there is behind the ego in that lane, at the station of its
            position along its SUMO lane plus that start (the reference line begins at the road's
            start, so its position there would say nothing).
        upstream_edges: those lanes' edges, in driving order, each with the station of its start
            [m], < 0: the background traffic of an entering route comes from there (it would
            otherwise appear from nowhere beside the acceleration lane at the road's start).
        entry_speed: on such a route, the speed limit of the ramp's last edge [m/s]: the ego
            arrives on the acceleration lane no faster.
        merging: the SUMO lanes of the route whose vehicles must move into lane 0 before their lane
            ends (an acceleration lane after an on-ramp, a lane that drops), with their junction
            lanes: extra lanes on the right that do not lead off the route. An extra lane that leads
            onto an off-ramp (an exit lane), or runs into one further on, is not among them
            (:func:`merging_lanes`).
    """

    net_path: Path
    edges: tuple[str, ...]
    road: Road
    edge_starts: tuple[float, ...]
    n_lanes: tuple[int, ...]
    on_ramps: tuple[tuple[str, str], ...]
    off_ramps: tuple[tuple[str, str], ...]
    lane_shapes: tuple[FloatArray, ...]
    speed_limit: float
    lane_index: dict[str, int] = field(default_factory=dict)
    off_route: frozenset[str] = frozenset()
    entry_from: tuple[str, ...] = ()
    upstream: dict[str, tuple[int, float]] = field(default_factory=dict)
    upstream_edges: tuple[tuple[str, float], ...] = ()
    entry_speed: float | None = None
    merging: frozenset[str] = frozenset()

    @property
    def length(self) -> float:
        return self.road.length


def _read_net(path: Path) -> Any:
    import sumolib  # imported here: SUMO's Python tools are only needed for networks

    read_text(path, what="the SUMO network", error=NetworkError)  # missing / binary / empty: one line
    try:
        # the SAX reader: sumolib's lxml path leaves the file open when a network is malformed
        return sumolib.net.readNet(str(path), withInternal=True, lxml=False)
    except (xml.sax.SAXException, ValueError, KeyError, AttributeError, TypeError, IndexError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise NetworkError(f"{path}: not a SUMO network ({msg}).") from None


def _drivable(edge: Any) -> bool:
    return not edge.isSpecial() and any(lane.allows(VCLASS) for lane in edge.getLanes())


def _longest_path(net: Any) -> list[Any]:
    """The longest simple path of drivable edges (by length; a DAG search with a visited guard)."""
    edges = [e for e in net.getEdges(withInternal=False) if _drivable(e)]
    if not edges:
        raise NetworkError("the network has no edge a passenger car may drive.")
    memo: dict[str, tuple[float, list[Any]]] = {}

    def best(e: Any, stack: frozenset[str]) -> tuple[float, list[Any]]:
        if e.getID() in memo:
            return memo[e.getID()]
        tail: tuple[float, list[Any]] = (0.0, [])
        for nxt in e.getOutgoing():
            if nxt.getID() in stack or not _drivable(nxt):
                continue
            cand = best(nxt, stack | {e.getID()})
            if cand[0] > tail[0]:
                tail = cand
        out = (e.getLength() + tail[0], [e, *tail[1]])
        memo[e.getID()] = out
        return out

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(edges) + 100))
    try:
        return max((best(e, frozenset()) for e in edges), key=lambda c: c[0])[1]
    finally:
        sys.setrecursionlimit(limit)


def _edge(net: Any, eid: str, path: Path) -> Any:
    if not net.hasEdge(eid) or net.getEdge(eid).isSpecial():
        ids = sorted(e.getID() for e in net.getEdges(withInternal=False))
        shown = ", ".join(ids[:8]) + (f", ... ({len(ids)} edges)" if len(ids) > 8 else "")
        raise NetworkError(f"edge '{eid}' does not exist in {path}; its edges: {shown}.")
    return net.getEdge(eid)


#: the largest coordinate a network may hold [m]: 10,000 km from its origin (UTM eastings are below 1e6)
MAX_COORDINATE = 1e7


def _check_numbers(net: Any, pts: list[tuple[float, float]]) -> None:
    """A network file's numbers are usable: finite node coordinates and lane shapes, every lane
    (0, 10] m wide and longer than 0, every speed limit in (0, 100] m/s."""
    for node in net.getNodes():
        if not all(math.isfinite(c) and abs(c) <= MAX_COORDINATE for c in node.getCoord()):
            raise NetworkError(
                f"junction '{node.getID()}' lies at {node.getCoord()}; allowed: finite coordinates within "
                f"{MAX_COORDINATE:g} m."
            )
    if not np.all(np.isfinite(np.asarray(pts, dtype=float))):
        raise NetworkError("the route's lane shapes hold a coordinate that is not a finite number.")
    for e in net.getEdges():
        for lane in e.getLanes():
            shape = np.asarray(lane.getShape(), dtype=float)
            if not (np.all(np.isfinite(shape)) and np.all(np.abs(shape) <= MAX_COORDINATE)):
                raise NetworkError(
                    f"lane '{lane.getID()}' has a shape point that is not a finite coordinate within "
                    f"{MAX_COORDINATE:g} m."
                )
            w, length, v = lane.getWidth(), lane.getLength(), lane.getSpeed()
            if not (math.isfinite(w) and 0.0 < w <= 10.0):
                raise NetworkError(f"lane '{lane.getID()}' is {w} m wide; allowed: (0, 10] m.")
            if not (math.isfinite(length) and length > 0.0):
                raise NetworkError(f"lane '{lane.getID()}' is {length} m long; allowed: > 0 m.")
            if not (math.isfinite(v) and 0.0 < v <= 100.0):
                raise NetworkError(f"lane '{lane.getID()}' allows {v} m/s; allowed: (0, 100] m/s.")


def load_route(net_path: str | Path, start: str | None = None, end: str | None = None) -> Route:
    """The route from edge ``start`` to edge ``end`` of a SUMO network (both None: the longest
    path), with the road of its through lanes."""
    path = Path(net_path)
    net = _read_net(path)
    if (start is None) != (end is None):
        raise NetworkError("give both a start edge and an end edge, or neither (the longest path).")
    if start is None:
        chain = _longest_path(net)
    else:
        a, b = _edge(net, start, path), _edge(net, str(end), path)
        found, _cost = net.getShortestPath(a, b, vClass=VCLASS)
        if not found:
            raise NetworkError(f"no route for a passenger car from edge '{start}' to edge '{end}' in {path}.")
        chain = list(found)
    ramp, chain, entry_lane = split_entry(chain)
    n_through = min(sum(1 for ln in e.getLanes() if ln.allows(VCLASS)) for e in chain)
    if n_through < 1:
        raise NetworkError(f"the route {chain[0].getID()} -> {chain[-1].getID()} has an edge with no car lane.")
    pts: list[tuple[float, float]] = []
    widths: list[float] = []
    starts_xy: list[tuple[float, float]] = []
    limits: list[float] = []
    for i, e in enumerate(chain):
        lanes = e.getLanes()
        right = lanes[len(lanes) - n_through]
        shape = right.getShape()
        starts_xy.append(shape[0])
        pts.extend(shape)
        widths.extend(lanes[k].getWidth() for k in range(len(lanes) - n_through, len(lanes)))
        limits.append(min(lanes[k].getSpeed() for k in range(len(lanes) - n_through, len(lanes))))
        if i + 1 < len(chain):
            nxt = chain[i + 1]
            target = nxt.getLanes()[len(nxt.getLanes()) - n_through]
            if not any(c.getToLane() is target for c in right.getOutgoing()):
                raise NetworkError(
                    f"the route's lanes do not continue from edge '{e.getID()}' to edge '{nxt.getID()}': lcpersona "
                    "drives routes whose through lanes run from start to end (lanes added and dropped on the "
                    "right); a route may enter by a ramp that runs into an acceleration lane, not by one that "
                    "merges straight into the through lanes, and may not leave by a ramp (start on the "
                    "carriageway or on such a ramp, end on the carriageway)."
                )
            vias = [c.getViaLaneID() for c in right.getOutgoing() if c.getToLane() is target and c.getViaLaneID()]
            for via in vias[:1]:
                with_internal = net.getLane(via)
                pts.extend(with_internal.getShape())
    if len(chain) == 1 and len(pts) < 2:
        raise NetworkError(f"edge '{chain[0].getID()}' has no lane shape to drive along.")
    _check_numbers(net, pts)
    width = float(np.median(widths))
    if not 2.5 <= width <= 6.0:
        raise NetworkError(f"the route's lanes are {width:.2f} m wide; lcpersona drives lanes of 2.5-6.0 m.")
    ref = PolylineLine([p[0] for p in pts], [p[1] for p in pts])
    edge_starts = tuple(round(ref.to_sl(x, y)[0], 3) if k else 0.0 for k, (x, y) in enumerate(starts_xy))
    ref.seek(0.0)
    distinct = len(set(limits)) > 1
    road = Road(
        n_lanes=n_through, lane_width=width, length=ref.length, reference=ref,
        limit_s=edge_starts if distinct else (), limit_v=tuple(limits) if distinct else (),
        entry_end=entry_end(entry_lane, ref, n_through) if entry_lane is not None else None,
    )  # fmt: skip
    route_ids = {e.getID() for e in chain}
    on = tuple(
        (inc.getID(), e.getID())
        for e in chain[1:]
        for inc in e.getIncoming()
        if inc.getID() not in route_ids and _drivable(inc)
    )
    off = tuple(
        (e.getID(), out.getID())
        for e in chain[:-1]
        for out in e.getOutgoing()
        if out.getID() not in route_ids and _drivable(out)
    )
    shapes = tuple(
        np.asarray(ln.getShape(), dtype=np.float64) for e in net.getEdges(withInternal=False) for ln in e.getLanes()
    )
    lane_index, off_route = lane_maps(net, chain, n_through)
    upstream = upstream_lanes(net, chain[0], n_through, {e.getID() for e in ramp}) if ramp else {}
    off_route = off_route - upstream.keys()
    return Route(
        net_path=path, edges=tuple(e.getID() for e in chain), road=road, edge_starts=edge_starts,
        n_lanes=tuple(len(e.getLanes()) for e in chain), on_ramps=on, off_ramps=off, lane_shapes=shapes,
        speed_limit=max(limits), lane_index=lane_index, off_route=off_route,
        entry_from=tuple(e.getID() for e in ramp), upstream=upstream,
        upstream_edges=upstream_chain(net, chain[0], upstream),
        entry_speed=max(ln.getSpeed() for ln in car_lanes(ramp[-1])) if ramp else None,
        merging=merging_lanes(chain, n_through),
    )  # fmt: skip
