"""The dynamic single-track model: CommonRoad's vetted BMW 320i parameters, agreement with
CommonRoad's vehicle_dynamics_st in the linear tyre region, the friction limit, actuator lag,
exact straight-line physics, and the closed loop with all 9 paper presets."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcpersona.params import PAPER_TABLE, Level, Style
from lcpersona.planning.path import LateralWeightScaling
from lcpersona.sim.dynamic import BMW_320I, BMW_320I_VEHICLE, DynamicSingleTrack, DynamicState
from lcpersona.sim.kpi import measure_kpis
from lcpersona.sim.simulation import SimConfig, VehicleModel, simulate


def test_parameters_are_commonroads_bmw_320i() -> None:
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2

    p = parameters_vehicle2()
    assert BMW_320I.mass == pytest.approx(p.m, rel=1e-12)
    assert BMW_320I.inertia_z == pytest.approx(p.I_z, rel=1e-12)
    assert (BMW_320I.lf, BMW_320I.lr, BMW_320I.h_cg) == pytest.approx((p.a, p.b, p.h_s), rel=1e-12)
    assert BMW_320I.mu == pytest.approx(p.tire.p_dy1, rel=1e-12)
    assert BMW_320I.cornering_stiffness == pytest.approx(-p.tire.p_ky1 / p.tire.p_dy1, rel=1e-12)
    assert BMW_320I_VEHICLE.wheel_base == pytest.approx(p.a + p.b) and BMW_320I_VEHICLE.width == pytest.approx(p.w)


def _ours(delta: float, v: float, seconds: float) -> DynamicState:
    model = DynamicSingleTrack()
    st = DynamicState(x=0.0, y=0.0, yaw=0.0, vx=v, delta=delta)
    for _ in range(round(seconds / 0.01)):
        st = model.step(st, 0.0, delta, 0.01)
    return st


def _commonroad(delta: float, v: float, seconds: float) -> list[float]:
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

    p = parameters_vehicle2()
    x = [0.0, 0.0, delta, v, 0.0, 0.0, 0.0]  # x, y, delta, v, yaw, yaw rate, sideslip
    dt = 0.001
    for _ in range(round(seconds / dt)):  # explicit Euler at 1 kHz
        f = vehicle_dynamics_st(x, [0.0, 0.0], p)
        x = [a + dt * b for a, b in zip(x, f, strict=True)]
    return x


@pytest.mark.parametrize("v", [15.0, 30.0])
def test_linear_region_matches_commonroads_single_track(v: float) -> None:
    delta = 0.004  # rad: a_y about 1 m/s^2 at 30 m/s, well inside the linear tyre region
    ours = _ours(delta, v, 4.0)
    ref = _commonroad(delta, v, 4.0)
    assert ours.r == pytest.approx(ref[5], rel=0.02)  # steady-state yaw rate
    assert ours.beta == pytest.approx(ref[6], rel=0.05, abs=2e-5)  # sideslip
    assert ours.a_y == pytest.approx(ref[3] * ref[5], rel=0.03)  # a_y = v r in the steady state


def test_the_tyres_saturate_at_mu_g() -> None:
    ours = _ours(0.08, 30.0, 3.0)  # far more steering than the tyres can turn into a_y at 30 m/s
    limit = BMW_320I.mu * 9.81
    assert abs(ours.a_y) <= limit * 1.001
    assert abs(ours.a_y) > 0.9 * limit
    ref = _commonroad(0.08, 30.0, 1.0)  # CommonRoad's linear model has no such limit
    assert ref[3] * ref[5] > 1.5 * limit


def test_steering_follows_its_command_with_a_first_order_lag() -> None:
    model = DynamicSingleTrack()
    st = DynamicState(x=0.0, y=0.0, yaw=0.0, vx=20.0)
    for _ in range(round(BMW_320I.tau_steer / 0.01)):
        st = model.step(st, 0.0, 0.01, 0.01)
    assert st.delta == pytest.approx(0.01 * (1 - math.exp(-1)), rel=0.02)


def test_straight_line_physics_is_exact() -> None:
    model = DynamicSingleTrack()
    st = DynamicState(x=0.0, y=0.0, yaw=0.0, vx=20.0)
    for _ in range(200):
        st = model.step(st, 0.0, 0.0, 0.01)
    assert st.x == pytest.approx(40.0, abs=1e-9) and st.y == pytest.approx(0.0, abs=1e-12)
    assert st.vx == pytest.approx(20.0, abs=1e-12)


@pytest.fixture(scope="module")
def dynamic_runs() -> dict[tuple[Style, Level], object]:
    cfg = SimConfig(model=VehicleModel.DYNAMIC)
    return {key: simulate(PAPER_TABLE[key], config=cfg) for key in PAPER_TABLE}


def test_all_nine_presets_are_valid_within_the_tyre_limit_and_ordered(dynamic_runs: dict) -> None:  # type: ignore[type-arg]
    means: dict[Style, list[tuple[float, float, float]]] = {s: [] for s in Style}
    for (style, _), res in dynamic_runs.items():
        rep = measure_kpis(res)
        assert rep.valid, rep.invalid_reason
        assert float(np.abs(res.trace["a_y"]).max()) < BMW_320I.mu * 9.81
        assert rep.tracking["max_lateral_error"] < 0.15
        means[style].append((rep.summary["T_lc_mean"], rep.summary["max_abs_ay"], rep.summary["E_ay_mean"]))
    agg, nor, con = (np.mean(means[s], axis=0) for s in Style)
    assert agg[0] < nor[0] < con[0]
    assert agg[1] > nor[1] > con[1]
    assert agg[2] > nor[2] > con[2]


def test_apollos_weight_rule_breaks_the_tyre_limit_and_is_invalid() -> None:
    """Without the safety envelope's friction bounds, Apollo's weight rule plans lateral accelerations
    past mu g (the run is flagged); with them, the same plan stays inside the friction circle."""
    apollo = SimConfig(weight_scaling=LateralWeightScaling.APOLLO, safety=False)
    kin = measure_kpis(simulate(PAPER_TABLE[("aggressive", "L1")], config=apollo))
    assert not kin.valid and kin.invalid_reason.startswith("beyond the tyre limit (|a_y| = ")
    assert kin.safety is not None and kin.safety.loss_of_control
    bounded = simulate(PAPER_TABLE[("aggressive", "L1")], config=SimConfig(weight_scaling=LateralWeightScaling.APOLLO))
    rep = measure_kpis(bounded)
    assert rep.safety is not None and not rep.safety.loss_of_control, rep.invalid_reason
    # the path's l'' bound is 0.8 mu g / v^2: the tracked car stays below mu g with room to spare
    assert float(np.abs(bounded.trace["a_y"]).max()) < 0.9 * bounded.friction_limit
