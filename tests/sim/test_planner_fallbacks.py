"""The planner survives ordinary situations (shipped scenario files): above the speed limit, a
stopped car with the left lane occupied, a stopped car ahead at 10 km/h. Each runs to the end with
no collision and no lost plan; the footprint checks hold along the whole run."""

from __future__ import annotations

import numpy as np
import pytest

from lcpersona.params import PAPER_TABLE
from lcpersona.sim.kpi import evaluate
from lcpersona.sim.scenario import load_scenario
from lcpersona.sim.simulation import SimConfig, simulate


def _min_gap(trace, name: str, veh_len: float, wb: float, other_len: float) -> float:  # type: ignore[no-untyped-def]
    """Smallest bumper-to-bumper distance to ``name`` while the two overlap laterally [m]."""
    cx = trace["x"] + wb / 2 * np.cos(trace["heading"])
    cy = trace["y"] + wb / 2 * np.sin(trace["heading"])
    dx = np.abs(trace[f"X_{name}"] - cx) - (veh_len + other_len) / 2
    same_lane = np.abs(trace[f"Y_{name}"] - cy) < 2.0
    return float(dx[same_lane].min()) if same_lane.any() else float("inf")


@pytest.mark.parametrize("style", ["aggressive", "normal", "conservative"])
def test_above_the_speed_limit_slows_down_and_overtakes(style: str) -> None:
    sc = load_scenario("above_limit")
    res = simulate(PAPER_TABLE[(style, "L2")], sc)
    rep = evaluate(res)
    assert res.plan_failures == 0
    assert rep.valid, rep.invalid_reason
    v = res.trace["v"].to_numpy()
    assert v[0] == pytest.approx(35.0) and abs(v[-1] - sc.speed_limit) < 0.5  # settles at the 100 km/h limit
    assert len(rep.events) == 2


def test_stopped_car_with_the_left_lane_occupied_brakes_waits_and_passes() -> None:
    sc = load_scenario("blocked_stopped_car")
    res = simulate(PAPER_TABLE[("normal", "L2")], sc, SimConfig(stop_when_done=False))
    rep = evaluate(res)
    tr = res.trace
    assert "collision" not in rep.invalid_reason
    assert res.trace["t"].iloc[-1] == pytest.approx(sc.duration)  # ran to the end
    assert tr["v"].min() < 1.5  # it (almost) stopped behind the broken-down car ...
    stop_idx = int(np.argmin(tr["v"].to_numpy()))
    assert tr["lane"].iloc[stop_idx] == 0
    front = tr["s"].iloc[stop_idx] + res.vehicle.wheel_base / 2 + res.vehicle.length / 2
    assert 9.0 < 87.6 - front < 20.0  # ... at least about STOP_GAP (10 m) behind its rear bumper
    assert tr["s"].iloc[-1] > 150.0  # ... and later passed it
    assert _min_gap(tr, "stopped", res.vehicle.length, res.vehicle.wheel_base, 4.8) > 1.0
    for p in (f"P{i}" for i in range(1, 9)):  # never cut into the platoon
        assert _min_gap(tr, p, res.vehicle.length, res.vehicle.wheel_base, 4.8) > 1.0


def test_slow_with_a_stopped_car_close_ahead_pulls_out_without_touching_it() -> None:
    sc = load_scenario("slow_stopped_car")
    res = simulate(PAPER_TABLE[("normal", "L2")], sc, SimConfig(stop_when_done=False))
    rep = evaluate(res)
    tr = res.trace
    assert "collision" not in rep.invalid_reason
    assert res.trace["t"].iloc[-1] == pytest.approx(sc.duration)
    assert _min_gap(tr, "stopped", res.vehicle.length, res.vehicle.wheel_base, 4.8) > 1.0
    assert tr["s"].iloc[-1] > 40.0 and tr["lane"].iloc[-1] == 1  # it got past, in the left lane


def test_curvature_speed_limit_and_the_above_limit_relaxation() -> None:
    from lcpersona.sim.planner import MAX_LATERAL_ACCELERATION, Planner, PlanStart
    from lcpersona.vehicle import DEFAULT_VEHICLE

    sc = load_scenario("above_limit")  # 100 km/h limit
    planner = Planner(sc.road, DEFAULT_VEHICLE, cruise_speed=sc.ego.cruise, speed_limit=sc.speed_limit)
    path_s = np.arange(0.0, 300.0, 0.5)
    kappa = np.where(path_s > 100.0, 0.02, 0.0)  # a bend of R = 50 m starting 100 m ahead
    start = PlanStart(s=0.0, v=20.0, a=0.0, l=0.0, dl=0.0, ddl=0.0)
    s_ref = start.s + 20.0 * np.arange(71) * 0.1
    v_lim = planner._v_limit(start, s_ref, path_s, kappa)
    bend = np.sqrt(MAX_LATERAL_ACCELERATION / 0.02)  # 14.1 m/s
    assert v_lim[0] == pytest.approx(sc.speed_limit)  # on the straight: the road's limit
    # in the bend: sqrt(a_lat / kappa), but never below what braking at 2 m/s^2 from v0 reaches
    assert v_lim[-1] == pytest.approx(max(bend, 20.0 - 2.0 * 7.0))
    fast = PlanStart(s=0.0, v=35.0, a=0.0, l=0.0, dl=0.0, ddl=0.0)  # above the 27.8 m/s limit
    v_fast = planner._v_limit(fast, fast.s + 35.0 * np.arange(71) * 0.1, path_s, np.zeros_like(path_s))
    assert np.all(v_fast == pytest.approx(35.0))  # Apollo's relaxation: max(limit, v0)
