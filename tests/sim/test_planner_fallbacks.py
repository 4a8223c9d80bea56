"""The planner survives ordinary situations (shipped scenario files): above the speed limit, a
stopped car with the left lane occupied, a stopped car ahead at 10 km/h. Each runs to the end with
no collision and no lost plan; the footprint checks hold along the whole run."""

from __future__ import annotations

import numpy as np
import pytest

from lcpersona.params import PAPER_TABLE
from lcpersona.sim.kpi import measure_kpis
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
    rep = measure_kpis(res)
    assert res.plan_failures == 0
    assert rep.valid, rep.invalid_reason
    v = res.trace["v"].to_numpy()
    assert v[0] == pytest.approx(35.0) and abs(v[-1] - sc.speed_limit) < 0.5  # settles at the 100 km/h limit
    assert len(rep.events) == 2


def test_stopped_car_with_the_left_lane_occupied_brakes_waits_and_passes() -> None:
    sc = load_scenario("blocked_stopped_car")
    res = simulate(PAPER_TABLE[("normal", "L2")], sc, SimConfig(stop_when_done=False))
    rep = measure_kpis(res)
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
    rep = measure_kpis(res)
    tr = res.trace
    assert "collision" not in rep.invalid_reason
    assert res.trace["t"].iloc[-1] == pytest.approx(sc.duration)
    assert _min_gap(tr, "stopped", res.vehicle.length, res.vehicle.wheel_base, 4.8) > 1.0
    assert tr["s"].iloc[-1] > 40.0 and tr["lane"].iloc[-1] == 1  # it got past, in the left lane


def test_curvature_speed_limit_and_the_above_limit_relaxation() -> None:
    from lcpersona.sim.planner import MAX_LATERAL_ACCELERATION, Planner, PlanStart
    from lcpersona.vehicle_params import DEFAULT_VEHICLE

    sc = load_scenario("above_limit")  # 100 km/h limit
    planner = Planner(sc.road, DEFAULT_VEHICLE, cruise_speed=sc.ego.cruise, speed_limit=sc.speed_limit)
    path_s = np.arange(0.0, 300.0, 0.5)
    kappa = np.where(path_s > 100.0, 0.02, 0.0)  # a bend of R = 50 m starting 100 m ahead
    start = PlanStart(s=0.0, v=20.0, a=0.0, l=0.0, dl=0.0, ddl=0.0)
    s_ref = start.s + 20.0 * np.arange(71) * 0.1
    v_lim = planner._v_limit(start, s_ref, path_s, kappa, -3.0)
    bend = np.sqrt(MAX_LATERAL_ACCELERATION / 0.02)  # 14.1 m/s
    assert v_lim[0] == pytest.approx(sc.speed_limit)  # on the straight: the road's limit
    # in the bend: sqrt(a_lat / kappa), but never below what the car reaches braking from v0 (into
    # 2 m/s^2 at a jerk of 2 m/s^3: 1 m/s in the first second, then 2 m/s a second)
    assert v_lim[-1] == pytest.approx(max(bend, 20.0 - 1.0 - 2.0 * 6.0))
    reach = planner._reachable(PlanStart(s=0.0, v=20.0, a=1.0, l=0.0, dl=0.0, ddl=0.0), -3.0)
    assert reach[10] == pytest.approx(20.0 + 1.0 * 1.0 - 0.5 * 2.0 * 1.0**2, abs=1e-6)  # from a0 = +1
    assert np.all(np.diff(planner._reachable(start, -1.0)) >= -1.0 * 0.1 - 1e-9)  # never below a_min
    fast = PlanStart(s=0.0, v=35.0, a=0.0, l=0.0, dl=0.0, ddl=0.0)  # above the 27.8 m/s limit
    v_fast = planner._v_limit(fast, fast.s + 35.0 * np.arange(71) * 0.1, path_s, np.zeros_like(path_s), -3.0)
    assert np.all(v_fast == pytest.approx(35.0))  # Apollo's relaxation: max(limit, v0)


def test_a_vehicle_moving_sideways_is_predicted_up_to_the_next_lane_centre_only() -> None:
    """A merging car on a converging ramp (right of the road, moving left) goes to the first lane
    centre in its way, the acceleration lane's: it does not block the ego in lane 0 (the phantom it
    was when its lateral speed was extrapolated over the horizon). A car leaving lane 0 for lane 1
    blocks the ego's path in lane 1, and only there."""
    from lcpersona.sim.planner import Planner, PlanStart
    from lcpersona.sim.road import Road
    from lcpersona.sim.traffic import VehicleSnapshot
    from lcpersona.vehicle_params import DEFAULT_VEHICLE

    road = Road(n_lanes=2)
    planner = Planner(road, DEFAULT_VEHICLE, cruise_speed=35.0, speed_limit=36.1)
    start = PlanStart(s=0.0, v=34.0, a=0.0, l=0.0, dl=0.0, ddl=0.0)
    path_s = np.arange(0.0, 300.0, 0.5)
    zeros = np.zeros_like(path_s)
    merging = VehicleSnapshot("ramp", s=30.0, l=-4.94, v=21.0, length=4.6, width=1.8, dl=0.9)
    su, _ = planner._st_bounds(start, path_s, zeros, zeros, [merging])
    assert np.all(np.isinf(su))
    leaving = VehicleSnapshot("leaver", s=40.0, l=0.3, v=25.0, length=4.6, width=1.8, dl=1.2)
    su_lane1, _ = planner._st_bounds(start, path_s, zeros + 3.75, zeros, [leaving])
    assert np.isfinite(su_lane1[-1])  # it reaches lane 1 within the horizon, ahead of the ego
    in_lane0 = VehicleSnapshot("leaver", s=40.0, l=3.0, v=25.0, length=4.6, width=1.8, dl=1.2)
    su_lane0, _ = planner._st_bounds(start, path_s, zeros, zeros, [in_lane0])
    assert np.all(np.isinf(su_lane0))  # moving away from lane 0 into lane 1: it never comes back
