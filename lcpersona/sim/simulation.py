"""The closed loop: decider + planner at 10 Hz, controller + vehicle + traffic at 100 Hz."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from lcpersona.errors import SimulationError
from lcpersona.params import StyleParams
from lcpersona.planning.path import LateralWeightScaling
from lcpersona.sim.controller import ControllerGains, TrackingController
from lcpersona.sim.decider import LaneChangeDecider
from lcpersona.sim.planner import Plan, Planner, PlanStart, curvature, heading
from lcpersona.sim.scenario import DEFAULT_SCENARIO, Scenario
from lcpersona.sim.traffic import ConstantSpeedVehicle, TrafficVehicle, VehicleSnapshot
from lcpersona.sim.vehicle import BicycleState, KinematicBicycle
from lcpersona.vehicle import DEFAULT_VEHICLE, VehicleParams

__all__ = ["SimConfig", "SimResult", "simulate"]

#: The most control steps one run may take (about 28 simulated hours at 100 Hz).
MAX_STEPS = 10_000_000
#: Re-plan from the measured state when the stitched start is further than this from it.
REPLAN_LATERAL = 0.3  # [m]
REPLAN_LONGITUDINAL = 1.0  # [m]


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """Rates and models of the closed loop.

    Attributes:
        control_dt: controller / vehicle / traffic step [s] (100 Hz).
        plan_period: planning period [s] (10 Hz).
        vehicle: the ego vehicle.
        gains: controller gains.
        weight_scaling: how the path QP's weights depend on speed.
        stop_when_done: end the run before ``scenario.duration`` once every other vehicle is more
            than ``done_gap`` behind the ego and the ego has kept the rightmost lane's centre (within
            0.1 m) for ``done_hold`` seconds with no change pending.
    """

    control_dt: float = 0.01
    plan_period: float = 0.1
    vehicle: VehicleParams = DEFAULT_VEHICLE
    gains: ControllerGains = field(default_factory=ControllerGains)
    weight_scaling: LateralWeightScaling = LateralWeightScaling.SPEED
    stop_when_done: bool = True
    done_gap: float = 30.0  # [m]
    done_hold: float = 1.0  # [s]

    def __post_init__(self) -> None:
        for name, lo, hi in (("control_dt", 1e-4, 0.1), ("plan_period", 1e-3, 1.0), ("done_gap", 0.0, 1e4),
                             ("done_hold", 0.0, 600.0)):  # fmt: skip
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (lo <= value <= hi):
                raise SimulationError(
                    f"The {name!r} parameter of SimConfig must be a float in the range [{lo:g}, {hi:g}]. "
                    f"Got {value!r} instead."
                )
        if self.plan_period < self.control_dt:
            raise SimulationError(
                f"plan_period ({self.plan_period:g} s) must be at least one control step ({self.control_dt:g} s)."
            )


@dataclass(frozen=True, eq=False)
class SimResult:
    """What one run recorded.

    Attributes:
        trace: one row per control step: t [s], x, y [m] (ego rear axle), s, l [m] (Frenet),
            heading [rad], v [m/s], a_x, a_y [m/s^2], delta, delta_sw [rad], r [rad/s],
            l_ref [m], v_ref [m/s] (the plan at that instant), lane, target_lane, and X_<name>,
            Y_<name> [m] of every other vehicle (their centres).
        plan_failures: planning cycles whose QPs failed.
        plan_cycles: planning cycles run.
        qp_time: time spent inside OSQP [s]; wall_time: the whole run [s].
    """

    trace: pd.DataFrame
    scenario: Scenario
    params: StyleParams
    vehicle: VehicleParams
    plan_failures: int
    plan_cycles: int
    aborts: int
    qp_time: float
    wall_time: float

    @property
    def traffic_sizes(self) -> dict[str, tuple[float, float]]:
        """(length, width) [m] of every other vehicle, by name."""
        return {t.name: (t.length, t.width) for t in self.scenario.traffic}


def simulate(params: StyleParams, scenario: Scenario = DEFAULT_SCENARIO, config: SimConfig | None = None) -> SimResult:
    """Run ``scenario`` with the style ``params`` and record every signal."""
    cfg = config or SimConfig()
    t_wall = time.perf_counter()
    veh = cfg.vehicle
    road = scenario.road
    steps = round(scenario.duration / cfg.control_dt)
    if steps > MAX_STEPS:
        raise SimulationError(
            f"{scenario.duration:g} s at {cfg.control_dt:g} s per step is {steps:,} steps; at most {MAX_STEPS:,} "
            "are allowed (shorten the scenario or enlarge control_dt)."
        )
    plan_every = round(cfg.plan_period / cfg.control_dt)
    if plan_every < 1:
        raise SimulationError("plan_period must be at least one control step.")

    traffic: list[TrafficVehicle] = [
        ConstantSpeedVehicle(t.name, s=t.s, l=road.lane_center(t.lane), v=t.speed, length=t.length, width=t.width)
        for t in scenario.traffic
    ]
    ego_l0 = road.lane_center(scenario.ego.lane)
    x0, y0 = road.reference.to_xy(scenario.ego.s, ego_l0)
    state = BicycleState(x=x0, y=y0, yaw=road.reference.heading(scenario.ego.s), v=scenario.ego.speed)
    model = KinematicBicycle(veh)
    ctrl = TrackingController(veh.wheel_base, cfg.gains)
    decider = LaneChangeDecider(road, scenario.decider, cruise_speed=scenario.ego.cruise, ego_length=veh.length)
    planner = Planner(
        road, veh, cruise_speed=scenario.ego.cruise, speed_limit=scenario.speed_limit, weight_scaling=cfg.weight_scaling
    )
    center_offset = veh.wheel_base / 2

    names = ["t", "x", "y", "s", "l", "heading", "v", "a_x", "a_y", "delta", "delta_sw", "r", "l_ref", "v_ref",
             "lane", "target_lane"]  # fmt: skip
    rec = np.zeros((steps + 1, len(names)))
    other_xy = np.zeros((steps + 1, 2 * len(traffic)))
    plan: Plan | None = None
    lane = target = scenario.ego.lane
    settled_since: float | None = None
    last = steps

    class _View:
        def snapshots(self) -> list[VehicleSnapshot]:
            return [v.snapshot() for v in traffic]

    view = _View()
    for k in range(steps + 1):
        t = k * cfg.control_dt
        s, l = road.reference.to_sl(state.x, state.y)
        psi = state.yaw - road.reference.heading(s)
        if k % plan_every == 0:
            others = view.snapshots()
            decision = decider.update(t, s + center_offset, l, state.v, others)
            target = decision.target_lane
            lane = decider.lane if decider.lane is not None else lane
            start = _plan_start(plan, t, s, l, psi, state, veh.wheel_base)
            new = planner.plan(t, start, target, params, others, cfg.plan_period)
            if new.ok:
                plan = new
            if cfg.stop_when_done:
                # done means kept right again: settled in the rightmost lane with no change pending
                settled = not decision.changing and lane == 0 and abs(l - road.lane_center(lane)) < 0.1
                settled_since = (settled_since if settled_since is not None else t) if settled else None
                passed = all(o.s + o.length / 2 < s - cfg.done_gap for o in others)
                if passed and settled_since is not None and t - settled_since >= cfg.done_hold:
                    last = k
        if plan is None:
            raise SimulationError(f"no plan at t = {t:.2f} s: the first planning cycle failed")
        s_ref, v_ref, a_ref = plan.at_time(t)
        l_ref, dl_ref, ddl_ref = plan.at_station(s)
        accel = ctrl.longitudinal(s, state.v, s_ref, v_ref, a_ref)
        delta = ctrl.lateral(state.v, l_ref - l, heading(dl_ref) - psi, curvature(dl_ref, ddl_ref))

        r = state.yaw_rate(veh.wheel_base)
        rec[k] = (t, state.x, state.y, s, l, state.yaw, state.v, state.a, state.v * r, state.delta,
                  state.delta * veh.steer_ratio, r, l_ref, v_ref, lane, target)  # fmt: skip
        for j, v in enumerate(traffic):
            snap = v.snapshot()
            other_xy[k, 2 * j : 2 * j + 2] = road.reference.to_xy(snap.s, snap.l)
        if k == last:
            break
        state = model.step(state, accel, delta, cfg.control_dt)
        for v in traffic:
            v.step(cfg.control_dt, view)

    rec, other_xy = rec[: last + 1], other_xy[: last + 1]
    trace = pd.DataFrame(rec, columns=names)
    trace["lane"] = trace["lane"].astype(int)
    trace["target_lane"] = trace["target_lane"].astype(int)
    for j, v in enumerate(traffic):
        trace[f"X_{v.name}"] = other_xy[:, 2 * j]
        trace[f"Y_{v.name}"] = other_xy[:, 2 * j + 1]
    return SimResult(
        trace=trace,
        scenario=scenario,
        params=params,
        vehicle=veh,
        plan_failures=planner.failures,
        plan_cycles=last // plan_every + 1,
        aborts=decider.aborts,
        qp_time=planner.speed_time + planner.path_time,
        wall_time=time.perf_counter() - t_wall,
    )


def _plan_start(
    plan: Plan | None, t: float, s: float, l: float, psi: float, state: BicycleState, wheel_base: float
) -> PlanStart:
    """Apollo's stitching: start from the last plan at this instant unless the car is too far from it."""
    if plan is not None:
        ps, pv, pa = plan.at_time(t)
        pl, pdl, pddl = plan.at_station(ps)
        if abs(ps - s) < REPLAN_LONGITUDINAL and abs(pl - l) < REPLAN_LATERAL:
            return PlanStart(s=ps, v=pv, a=pa, l=pl, dl=pdl, ddl=pddl)
    kappa = math.tan(state.delta) / wheel_base
    return PlanStart(s=s, v=state.v, a=state.a, l=l, dl=math.tan(psi), ddl=kappa)
