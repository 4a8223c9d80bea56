"""Random one-direction motorway networks for evaluation, built with SUMO's netconvert.

Self-contained (stdlib + numpy + the netconvert binary); it knows nothing of lcpersona.
All draws come from ``numpy.random.default_rng(seed)`` in this order, so one seed always
writes byte-identical plain XML (nodes, edges, connections):

* ``L``, main carriageway length: uniform [3000, 6000] m.
* lanes: 2 or 3 (even odds); lane width: uniform [3.25, 3.75] m; speed limit: one of
  100/110/120/130 km/h (even odds; m/s in the XML).
* heading of the first point: uniform [0, 360) degrees.
* alignment, a chain of elements until ``L + 600`` m are covered (ramps may run past the end):
  each a straight (p 0.5, length uniform [200, 1000] m) or a circular arc (radius uniform
  [700, 3000] m, deflection uniform [5, 25] degrees, left or right with even odds); no clothoids.
* on-ramps: 1 or 2 (even odds). Each is (a) a parallel acceleration lane (p 0.5): the main edge
  after the merge node has one extra lane on the right for uniform [150, 350] m, then that lane
  ends (no successor, its vehicles must change left); or (b) a direct merge: the ramp lane and
  the rightmost main lane both connect into the rightmost lane across a 30 m long node, where
  SUMO's priority rules (ramp priority < main) decide.
* off-ramps: 0, 1 or 2 (p 1/3 each): a deceleration lane (extra right lane) of uniform
  [100, 250] m whose only successor is the ramp.
* every ramp: 1 lane, length uniform [250, 500] m (the polyline length), speed 60/70/80 km/h
  (even odds), far end uniform [40, 80] m right of the carriageway's right edge. Its left border
  sits ``D * u**2`` right of that edge (u: 0 at the nose, 1 at the far end), so it meets the
  carriageway tangentially and never overlaps it before the nose.
* lane drop, p 0.4: with 3 lanes the rightmost lane ends at a node (2 lanes onward); with 2 lanes
  a lane gain + drop section of uniform [300, 800] m instead.
* placement: the features in a random order (up to 30 permutations tried) with >= 400 m between
  their main-line extents, and also >= 50 m between the ramps' own spans (so ramps never cross);
  the first extent starts >= 600 m, the last ends <= L - 400 m; the slack is split with a
  Dirichlet(1, ..., 1) draw. If no order fits, one random optional feature (an off-ramp, the
  drop, or the second on-ramp) is removed and placement is retried.

Main edges are ``main_0`` .. ``main_<k>`` (priority 10), ramps ``on_<i>``/``off_<i>``
(priority 5). Edge shapes are the carriageway's LEFT border (spreadType right), and every main
lane-to-lane connection is explicit with lanes aligned from the left: lanes are only ever added
or dropped on the right. Points are at most 10 m apart. Edges disallow pedestrians and bicycles.
netconvert trims edges by a few metres at their nodes, so net lengths run slightly under the drawn ones
(a 250 m ramp comes out at about 248 m). Run this file with the netconvert path as its argument for a self-check.
"""

from __future__ import annotations

import itertools
import math
import subprocess
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

STEP = 9.5  # largest distance between shape points (m); <= 10 after rounding and cuts
JUNCTION = 30.0  # length of a direct-merge node (m)
MAIN_PRIO, RAMP_PRIO = 10, 5
Point = tuple[float, float]


class Alignment:
    """The carriageway's left border: straights and arcs chained by station."""

    def __init__(self, rng: np.random.Generator, length: float, heading: float) -> None:
        self.elems: list[tuple[float, float, float, float, float, float]] = []  # s0 x0 y0 h0 k len
        s, x, y, h = 0.0, 0.0, 0.0, heading
        while s < length:
            if rng.random() < 0.5:
                k, ln = 0.0, float(rng.uniform(200.0, 1000.0))
            else:
                radius, defl = rng.uniform(700.0, 3000.0), math.radians(rng.uniform(5.0, 25.0))
                k = float(rng.choice([-1.0, 1.0])) / radius
                ln = float(defl * radius)
            self.elems.append((s, x, y, h, k, ln))
            x, y, h = self._at(self.elems[-1], ln)
            s += ln

    @staticmethod
    def _at(e: tuple[float, ...], t: float) -> tuple[float, float, float]:
        _, x0, y0, h0, k, _ = e
        if k == 0.0:
            return x0 + t * math.cos(h0), y0 + t * math.sin(h0), h0
        h = h0 + k * t
        return x0 + (math.sin(h) - math.sin(h0)) / k, y0 - (math.cos(h) - math.cos(h0)) / k, h

    def point(self, s: float, right: float = 0.0) -> Point:
        """The point ``right`` metres to the right of the left border at station ``s``."""
        e = next((e for e in self.elems if s <= e[0] + e[5]), self.elems[-1])
        x, y, h = self._at(e, s - e[0])
        return x + right * math.sin(h), y - right * math.cos(h)

    def line(self, s0: float, s1: float, right: Callable[[float], float] = lambda u: 0.0) -> list[Point]:
        """Points from station s0 to s1, ``right(u)`` m right of the border (u runs 0 -> 1), <= STEP apart."""
        n = max(1, math.ceil(abs(s1 - s0) / STEP))
        pts = [self.point(s0 + (s1 - s0) * float(u), right(float(u))) for u in np.linspace(0.0, 1.0, n + 1)]
        out = [pts[0]]
        for p in pts[1:]:  # offset curves are slightly longer than the stations: keep <= STEP
            q = out[-1]
            m = math.ceil(math.dist(p, q) / STEP)
            out += [(q[0] + (p[0] - q[0]) * i / m, q[1] + (p[1] - q[1]) * i / m) for i in range(1, m + 1)]
        return out


@dataclass
class Feature:
    kind: str  # "on", "off", "drop" or "gain"
    extent: float  # length on the main line where the lane count differs (m)
    parallel: bool = False  # on-ramp: parallel acceleration lane (else direct merge)
    ramp_len: float = 0.0
    ramp_off: float = 0.0
    ramp_speed: float = 0.0
    at: float = 0.0  # station where the extent starts

    @property
    def pre(self) -> float:  # station span the ramp occupies before the extent (on-ramps)
        return 1.15 * self.ramp_len if self.kind == "on" else 0.0

    @property
    def post(self) -> float:  # ... and after it (off-ramps)
        return 1.15 * self.ramp_len if self.kind == "off" else 0.0


@dataclass
class Layout:
    seed: int
    length: float
    lanes: int
    width: float
    speed: float  # m/s
    alignment: Alignment
    features: list[Feature] = field(default_factory=list)

    def count(self, kind: str) -> int:
        return sum(f.kind == kind for f in self.features)


def _ramp(rng: np.random.Generator, kind: str, extent: float, parallel: bool = False) -> Feature:
    length, off, kmh = rng.uniform(250.0, 500.0), rng.uniform(40.0, 80.0), rng.choice([60.0, 70.0, 80.0])
    return Feature(kind, extent, parallel, float(length), float(off), float(kmh) / 3.6)


def plan_motorway(seed: int) -> Layout:
    """Draw everything about the network of ``seed`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    length = float(rng.uniform(3000.0, 6000.0))
    lanes = int(rng.choice([2, 3]))
    width = float(rng.uniform(3.25, 3.75))
    speed = float(rng.choice([100.0, 110.0, 120.0, 130.0])) / 3.6
    lay = Layout(seed, length, lanes, width, speed, Alignment(rng, length + 600.0, rng.uniform(0.0, 2 * math.pi)))
    feats = []
    for _ in range(int(rng.integers(1, 3))):
        par = bool(rng.random() < 0.5)
        feats.append(_ramp(rng, "on", float(rng.uniform(150.0, 350.0)) if par else JUNCTION, par))
    feats += [_ramp(rng, "off", float(rng.uniform(100.0, 250.0))) for _ in range(int(rng.integers(0, 3)))]
    if rng.random() < 0.4:
        feats.append(Feature("drop", 0.0) if lanes == 3 else Feature("gain", float(rng.uniform(300.0, 800.0))))
    room = length - 1000.0
    while True:
        for _ in range(30):
            order = [feats[i] for i in rng.permutation(len(feats))]
            gaps = [max(400.0, a.post + b.pre + 50.0) for a, b in itertools.pairwise(order)]
            slack = room - sum(f.extent for f in order) - sum(gaps)
            if slack >= 0.0:
                parts = rng.dirichlet(np.ones(len(order) + 1)) * slack
                s = 600.0
                for f, g, p in zip(order, [0.0, *gaps], parts[:-1], strict=True):
                    f.at = s + g + float(p)
                    s = f.at + f.extent
                lay.features = order
                return lay
        optional = [f for f in feats if f.kind != "on"] or feats[1:]
        feats.remove(optional[int(rng.integers(len(optional)))])


def _ramp_points(al: Alignment, nose: float, sign: float, base: float, off: float, length: float) -> list[Point]:
    """Ramp left border from the nose (station ``nose``) away in direction ``sign``, ``length`` m long."""
    span = length
    for _ in range(6):  # fit the station span so that the polyline has the drawn length
        pts = al.line(nose, nose + sign * span, lambda u: base + off * u * u)
        span *= length / sum(math.dist(a, b) for a, b in itertools.pairwise(pts))
    return pts


def _shape(pts: list[Point]) -> str:
    return " ".join(f"{x:.2f},{y:.2f}" for x, y in pts)


def write_plain(lay: Layout, out_dir: Path) -> tuple[Path, Path, Path, str, str]:
    """Write the nodes, edges and connections files of ``lay``; return them and the start/end edges."""
    al, w = lay.alignment, lay.width
    # main nodes: (station, lanes after it, half the node's length, ramp feature or None)
    nodes: list[tuple[float, int, float, Feature | None]] = [(0.0, lay.lanes, 0.0, None)]
    n = lay.lanes
    for f in lay.features:
        if f.kind == "on" and f.parallel:
            nodes += [(f.at, n + 1, 0.0, f), (f.at + f.extent, n, 0.0, None)]
        elif f.kind == "on":
            nodes.append((f.at + f.extent / 2, n, f.extent / 2, f))
        elif f.kind == "off":
            nodes += [(f.at, n + 1, 0.0, None), (f.at + f.extent, n, 0.0, f)]
        elif f.kind == "drop":
            n -= 1
            nodes.append((f.at, n, 0.0, None))
        else:
            nodes += [(f.at, n + 1, 0.0, None), (f.at + f.extent, n, 0.0, None)]
    nodes.append((lay.length, 0, 0.0, None))
    nod, edg, con = ["<nodes>"], ["<edges>"], ["<connections>"]
    attrs = f'spreadType="right" disallow="pedestrian bicycle" width="{w:.2f}"'
    for i, (s, _, half, _) in enumerate(nodes):
        x, y = al.point(s)
        kind = ' type="priority"' if 0 < i < len(nodes) - 1 else ""
        nod.append(f'    <node id="m{i}" x="{x:.2f}" y="{y:.2f}"{kind}/>')
        if i + 1 < len(nodes):
            shape = al.line(s + half, nodes[i + 1][0] - nodes[i + 1][2])
            edg.append(
                f'    <edge id="main_{i}" from="m{i}" to="m{i + 1}" priority="{MAIN_PRIO}" '
                f'numLanes="{nodes[i][1]}" speed="{lay.speed:.2f}" {attrs} shape="{_shape(shape)}"/>'
            )
    n_on = n_off = 0
    for i in range(1, len(nodes) - 1):
        s, n_out, half, ramp = nodes[i]
        n_in = nodes[i - 1][1]
        for k in range(n_in):  # lanes count from the left: lane k keeps its distance to the left edge
            if 0 <= (j := k + n_out - n_in) < n_out:
                con.append(f'    <connection from="main_{i - 1}" to="main_{i}" fromLane="{k}" toLane="{j}"/>')
        if ramp is None:
            continue
        f = ramp
        base = min(n_in, n_out) * w  # right edge of the through lanes
        nose = s - half if f.kind == "on" else s + half
        sign = -1.0 if f.kind == "on" else 1.0
        pts = _ramp_points(al, nose, sign, base, f.ramp_off, f.ramp_len)
        far = pts[-1]
        if f.kind == "on":
            rid, fr, to, pts = f"on_{n_on}", f"r_on_{n_on}", f"m{i}", pts[::-1]
            con.append(f'    <connection from="{rid}" to="main_{i}" fromLane="0" toLane="0"/>')
            n_on += 1
        else:
            rid, fr, to = f"off_{n_off}", f"m{i}", f"r_off_{n_off}"
            con.append(f'    <connection from="main_{i - 1}" to="{rid}" fromLane="0" toLane="0"/>')
            n_off += 1
        nod.append(f'    <node id="{fr if f.kind == "on" else to}" x="{far[0]:.2f}" y="{far[1]:.2f}"/>')
        edg.append(
            f'    <edge id="{rid}" from="{fr}" to="{to}" priority="{RAMP_PRIO}" numLanes="1" '
            f'speed="{f.ramp_speed:.2f}" {attrs} shape="{_shape(pts)}"/>'
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for suffix, lines, tag in (("nod", nod, "nodes"), ("edg", edg, "edges"), ("con", con, "connections")):
        p = out_dir / f"motorway_{lay.seed}.{suffix}.xml"
        p.write_text("\n".join([*lines, f"</{tag}>", ""]), encoding="utf-8")
        paths.append(p)
    return paths[0], paths[1], paths[2], "main_0", f"main_{len(nodes) - 2}"


def random_motorway(seed: int, out_dir: Path, netconvert: str) -> tuple[Path, str, str]:
    """Build a random one-direction motorway .net.xml with netconvert; return (net path, start edge id, end edge id) of
    its main carriageway."""
    nod, edg, con, start, end = write_plain(plan_motorway(seed), Path(out_dir))
    net = Path(out_dir) / f"motorway_{seed}.net.xml"
    net.unlink(missing_ok=True)
    opts = {"--node-files": nod, "--edge-files": edg, "--connection-files": con, "--output-file": net}
    cmd = [netconvert, *(a for k, v in opts.items() for a in (k, str(v)))]
    cmd += ["--no-turnarounds", "true", "--no-warnings", "true", "--offset.disable-normalization", "true"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0 or not net.exists():
        lines = [ln for ln in res.stderr.splitlines() if ln.strip() and not ln.startswith("Quitting (on error)")]
        raise RuntimeError(lines[-1] if lines else f"netconvert exited with {res.returncode}")
    succ: dict[str, set[str]] = {}
    for c in ET.parse(net).getroot().iter("connection"):
        if not c.get("from", ":").startswith(":"):
            succ.setdefault(c.get("from", ""), set()).add(c.get("to", ""))
    seen, todo = {start}, [start]
    while todo:
        new = succ.get(todo.pop(), set()) - seen
        seen |= new
        todo += new
    missing = [f"main_{i}" for i in range(int(end.split("_")[1]) + 1) if f"main_{i}" not in seen]
    if missing:
        raise RuntimeError(f"main edges unreachable from {start}: {missing}")
    return net, start, end


if __name__ == "__main__":
    import shutil
    import sys
    import tempfile

    import sumolib  # only for this self-check

    nc = sys.argv[1] if len(sys.argv) > 1 else (shutil.which("netconvert") or "netconvert")
    sumo = str(Path(nc).with_name("sumo"))
    with tempfile.TemporaryDirectory() as tmp:
        a, b = Path(tmp, "a"), Path(tmp, "b")
        for d in (a, b):
            write_plain(plan_motorway(0), d)
        same = all((a / p.name).read_bytes() == p.read_bytes() for p in b.iterdir())
        print(f"seed 0 plain XML byte-identical on rebuild: {same}")
        print("seed  length_m  lanes  width  km/h  on(par/dir)  off  drop  gain  main_edges  route")
        built = {}
        for seed in range(10):
            net_path, start, end = random_motorway(seed, Path(tmp), nc)
            lay = plan_motorway(seed)
            net = sumolib.net.readNet(str(net_path), withInternal=True)
            path, _ = net.getShortestPath(net.getEdge(start), net.getEdge(end), vClass="passenger")
            par = sum(f.kind == "on" and f.parallel for f in lay.features)
            print(
                f"{seed:4d}  {lay.length:8.0f}  {lay.lanes:5d}  {lay.width:5.2f}  {lay.speed * 3.6:4.0f}  "
                f"{lay.count('on'):4d} ({par}/{lay.count('on') - par})  {lay.count('off'):3d}  "
                f"{lay.count('drop'):4d}  {lay.count('gain'):4d}  {int(end.split('_')[1]) + 1:10d}  "
                f"{'ok' if path else 'MISSING'}"
            )
            built[seed] = (net_path, start, end, lay)
        for seed in (3, 7):  # together: parallel + direct merges, an off-ramp, a gain+drop section
            net_path, start, end, lay = built[seed]
            flows = [("main", start, end, 1500)]
            flows += [(f"on_{i}", f"on_{i}", end, 400) for i in range(lay.count("on"))]
            flows += [(f"off_{i}", start, f"off_{i}", 300) for i in range(lay.count("off"))]
            body = "".join(
                f'  <flow id="{fid}" type="car" from="{fr}" to="{to}" vehsPerHour="{vph}" begin="0" end="120" '
                'departLane="best" departSpeed="max"/>\n'
                for fid, fr, to, vph in flows
            )
            rou = Path(tmp, f"motorway_{seed}.rou.xml")
            rou.write_text(f'<routes>\n  <vType id="car" vClass="passenger"/>\n{body}</routes>\n')
            cmd = [sumo, "-n", str(net_path), "-r", str(rou), "--end", "120", "--no-step-log"]
            res = subprocess.run([*cmd, "--duration-log.statistics", "true"], capture_output=True, text=True)
            out = (res.stdout + res.stderr).splitlines()
            notes = [ln for ln in out if "Warning" in ln or "Error" in ln or "eleport" in ln]
            print(f"sumo seed {seed}: rc={res.returncode}, {len(flows)} flows; " + ("; ".join(notes) or "no warnings"))
