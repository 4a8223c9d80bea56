"""SUMO networks for the evaluation tests, built with the real netconvert."""

from __future__ import annotations

import itertools
import math
import subprocess
from pathlib import Path

import pytest

from lcpersona.sim.sumo_net import build_network, netconvert_binary, parse_description

SMALL = {
    "name": "small test motorway",
    "lanes": 2,
    "lane_width": 3.75,
    "speed_kmh": 130.0,
    "alignment": [{"straight": 900.0}, {"arc": {"radius": 1200.0, "angle": 20.0}}, {"straight": 1300.0}],
    "ramps": [{"kind": "entry", "at": 700.0, "lane_length": 250.0, "length": 300.0, "speed_kmh": 80.0}],
}


@pytest.fixture(scope="session")
def small_net(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2.6 km two-lane motorway with a curve and an on-ramp, from lcpersona's own description."""
    return build_network(parse_description(SMALL, "small.yaml"), tmp_path_factory.mktemp("nets") / "small.net.xml")


def _arc_points(x: float, y: float, th: float, radius: float, angle_deg: float, step: float = 10.0):
    """Points of an arc from (x, y) at heading th (left turn for a positive angle) and the end heading."""
    n = max(int(abs(math.radians(angle_deg)) * radius / step), 1)
    sign = 1.0 if angle_deg > 0 else -1.0
    pts = []
    cx, cy = x - sign * radius * math.sin(th), y + sign * radius * math.cos(th)
    for k in range(1, n + 1):
        a = th + sign * math.radians(abs(angle_deg)) * k / n
        pts.append((cx + sign * radius * math.sin(a), cy - sign * radius * math.cos(a)))
    return pts, th + math.radians(angle_deg)


@pytest.fixture(scope="session")
def unseen_net(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return unseen_network(tmp_path_factory.mktemp("unseen"))


def unseen_network(d: Path) -> Path:
    """A network written here as plain SUMO XML (not by lcpersona's builder): three 3.5 m lanes at
    120 km/h over S-curves (R 900 m and 1200 m), the right lane dropping after 1.8 km, then two lanes
    to the end of a 4.6 km carriageway with an off-ramp; edges with SUMO's own spread of lanes."""
    pts = [(0.0, 0.0), (800.0, 0.0)]
    arc1, th = _arc_points(800.0, 0.0, 0.0, 900.0, 14.0)
    pts += arc1
    x, y = pts[-1]
    pts.append((x + 600 * math.cos(th), y + 600 * math.sin(th)))
    arc2, th = _arc_points(*pts[-1], th, 1200.0, -22.0)
    pts += arc2
    x, y = pts[-1]
    pts.append((x + 2500 * math.cos(th), y + 2500 * math.sin(th)))
    # split the polyline at ~1800 m (lane drop) and ~3300 m (diverge)
    cum = [0.0]
    for (x0, y0), (x1, y1) in itertools.pairwise(pts):
        cum.append(cum[-1] + math.hypot(x1 - x0, y1 - y0))

    def cut(s: float) -> int:
        return min(range(len(cum)), key=lambda i: abs(cum[i] - s))

    a, b = cut(1800.0), cut(3300.0)
    nodes = {"n0": pts[0], "n1": pts[a], "n2": pts[b], "n3": pts[-1]}
    ex, ey = pts[b]
    nodes["r1"] = (ex + 250.0, ey - 120.0)
    fmt = lambda seq: " ".join(f"{x:.2f},{y:.2f}" for x, y in seq)  # noqa: E731
    (d / "u.nod.xml").write_text(
        "<nodes>\n"
        + "\n".join(f'<node id="{k}" x="{x:.2f}" y="{y:.2f}"/>' for k, (x, y) in nodes.items())
        + "\n</nodes>\n"
    )
    (d / "u.edg.xml").write_text(
        "<edges>\n"
        f'<edge id="A" from="n0" to="n1" numLanes="3" speed="33.33" width="3.5" shape="{fmt(pts[: a + 1])}"/>\n'
        f'<edge id="B" from="n1" to="n2" numLanes="2" speed="33.33" width="3.5" shape="{fmt(pts[a : b + 1])}"/>\n'
        f'<edge id="C" from="n2" to="n3" numLanes="2" speed="33.33" width="3.5" shape="{fmt(pts[b:])}"/>\n'
        '<edge id="X" from="n2" to="r1" numLanes="1" speed="22.0" width="3.5"/>\n'
        "</edges>\n"
    )
    (d / "u.con.xml").write_text(
        "<connections>\n"
        '<connection from="A" to="B" fromLane="1" toLane="0"/><connection from="A" to="B" fromLane="2" toLane="1"/>\n'
        '<connection from="B" to="C" fromLane="0" toLane="0"/><connection from="B" to="C" fromLane="1" toLane="1"/>\n'
        '<connection from="B" to="X" fromLane="0" toLane="0"/>\n'
        "</connections>\n"
    )
    out = d / "unseen.net.xml"
    subprocess.run(
        [netconvert_binary(), "-n", str(d / "u.nod.xml"), "-e", str(d / "u.edg.xml"), "-x", str(d / "u.con.xml"),
         "-o", str(out), "--no-turnarounds", "true", "--no-warnings", "true"],
        check=True, capture_output=True,
    )  # fmt: skip
    return out
