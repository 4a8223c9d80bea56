"""Curved reference lines: the Frenet mapping, curvature, and a lane change on R = 1000 m at 130 km/h
against the same lane change on a straight road."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from lcpersona.errors import ScenarioError
from lcpersona.params import PAPER_TABLE
from lcpersona.sim.kpi import measure_kpis
from lcpersona.sim.road import PolylineLine, Road
from lcpersona.sim.scenario import EgoSpec, Scenario, TrafficSpec
from lcpersona.sim.simulation import SimConfig, VehicleModel, simulate

KMH = 1 / 3.6


def test_polyline_round_trip_and_arc_geometry() -> None:
    line = PolylineLine.from_arcs([(300.0, 0.0), (1200.0, 1 / 1000), (300.0, 0.0), (200.0, -1 / 150)])
    rng = np.random.default_rng(3)
    worst = 0.0
    for k in range(2000):
        s, l = rng.uniform(0, line.length - 1), rng.uniform(-7.0, 7.0)
        if k % 3 == 0:
            line._hint = int(rng.integers(0, int(line.length) - 1))  # a cold start anywhere
        s2, l2 = line.to_sl(*line.to_xy(s, l))
        worst = max(worst, abs(s2 - s), abs(l2 - l))
    assert worst < 3e-3
    # the arc's curvature and heading in its middle (away from the smoothed ends)
    assert line.curvature(900.0) == pytest.approx(1e-3, rel=0.01)
    assert line.heading(900.0) == pytest.approx((900.0 - 300.0) / 1000.0, abs=1e-3)
    assert line.curvature(1650.0) == pytest.approx(0.0, abs=1e-6)
    assert line.curvature(1900.0) == pytest.approx(-1 / 150, rel=0.01)
    # a point 5 m left of the arc lies on the arc of radius 995 around the centre
    x, y = line.to_xy(900.0, 5.0)
    cx, cy = line.to_xy(900.0, 1000.0)
    assert math.hypot(x - cx, y - cy) == pytest.approx(995.0, abs=0.01)
    xs = np.array([line.to_xy(s, 1.5)[0] for s in (100.0, 700.0, 1600.0)])
    ys = np.array([line.to_xy(s, 1.5)[1] for s in (100.0, 700.0, 1600.0)])
    s_near, l_near = line.to_sl_near(xs, ys, 800.0, window=1200.0)
    assert s_near == pytest.approx([100.0, 700.0, 1600.0], abs=2e-3)
    assert l_near == pytest.approx([1.5, 1.5, 1.5], abs=2e-3)


def test_polyline_rejects_bad_input() -> None:
    with pytest.raises(ScenarioError, match="two equal-length"):
        PolylineLine([0.0, 1.0], [0.0])
    with pytest.raises(ScenarioError, match="finite"):
        PolylineLine([0.0, math.nan, 2.0], [0.0, 0.0, 0.0])
    with pytest.raises(ScenarioError, match="at least 2 m"):
        PolylineLine([0.0, 1.0], [0.0, 0.0])


def _scenario(road: Road) -> Scenario:
    # 130 km/h behind a car at 80 km/h 300 m ahead: it changes left (at about s = 490 m, in the
    # curve that starts at 400 m), then back right once past it
    return Scenario(
        name="curve", road=road, speed_limit=130 * KMH, duration=40.0,
        ego=EgoSpec(lane=0, s=0.0, speed=130 * KMH, cruise=130 * KMH),
        traffic=(TrafficSpec(name="V1", lane=0, s=300.0, speed=80 * KMH),),
    )  # fmt: skip


@pytest.mark.parametrize("model", [VehicleModel.KINEMATIC, VehicleModel.DYNAMIC])
def test_lane_change_on_a_1000_m_curve_matches_the_straight_road(model: VehicleModel) -> None:
    """Planning in the Frenet frame of an R = 1000 m reference line: the lane change keeps its
    duration and its own lateral acceleration (a_y minus the curve's v^2 / R), the car tracks the
    plan, and in the curve it carries the curve's v^2 / R."""
    params = PAPER_TABLE[("normal", "L2")]
    straight = Road(n_lanes=2, length=2500.0)
    curved = replace(straight, reference=PolylineLine.from_arcs([(400.0, 0.0), (2100.0, 1 / 1000)]))
    cfg = SimConfig(model=model)
    runs = {}
    for name, road in (("straight", straight), ("curved", curved)):
        res = simulate(params, _scenario(road), cfg)
        rep = measure_kpis(res)
        assert rep.valid, rep.invalid_reason
        assert len(rep.events) == 2
        tr = res.trace
        kappa = road.reference.curvatures(tr["s"].to_numpy())
        own_ay = tr["a_y"].to_numpy() - tr["v"].to_numpy() ** 2 * kappa
        t = tr["t"].to_numpy()
        peaks = [float(np.max(np.abs(own_ay[(t >= e.t_start) & (t <= e.t_end)]))) for e in rep.events]
        runs[name] = (rep, peaks, tr)
    (rep_s, peaks_s, _), (rep_c, peaks_c, tr_c) = runs["straight"], runs["curved"]
    assert rep_c.events[0].t_start * 130 * KMH > 400.0  # the first change is in the curve
    for es, ec in zip(rep_s.events, rep_c.events, strict=True):
        assert ec.T_lc == pytest.approx(es.T_lc, rel=0.05)
    assert peaks_c == pytest.approx(peaks_s, abs=0.15)
    assert rep_c.tracking["max_lateral_error"] < 0.1
    # settled in the curve (after both changes): a_y = v^2 / R
    tail = tr_c.iloc[-50:]
    assert float(tail["a_y"].mean()) == pytest.approx(float((tail["v"] ** 2).mean()) / 1000.0, rel=0.05)
