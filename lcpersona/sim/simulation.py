"""The closed loop: decider + planner at 10 Hz, controller + vehicle + traffic at 100 Hz."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import pandas as pd

from lcpersona.errors import SimulationError
from lcpersona.params import StyleParams
from lcpersona.planning.path import LateralWeightScaling
from lcpersona.sim.controller import ControllerGains, LQRTracker, TrackingController
from lcpersona.sim.decider import LaneChangeDecider
from lcpersona.sim.dynamic import BMW_320I, BMW_320I_VEHICLE, ChassisParams, DynamicSingleTrack, DynamicState
from lcpersona.sim.kinematic import BicycleState, KinematicBicycle
from lcpersona.sim.planner import Plan, Planner, PlanStart, curvature, heading
from lcpersona.sim.scenario import DEFAULT_SCENARIO, Scenario
from lcpersona.sim.traffic import EgoPose, ScenarioTraffic, TrafficModel, VehicleSnapshot
from lcpersona.validation import check_closed_ranges
from lcpersona.vehicle_params import DEFAULT_VEHICLE, VehicleParams

__all__ = ["SimConfig", "SimResult", "VehicleModel", "clipped_horizon", "simulate"]


class VehicleModel(StrEnum):
    """The ego's vehicle model."""

    KINEMATIC = "kinematic"
    DYNAMIC = "dynamic"

    @classmethod
    def parse(cls, value: str | VehicleModel) -> VehicleModel:
        try:
            return cls(str(value).lower())
        except ValueError:
            raise SimulationError(f"Unknown vehicle model {value!r}; allowed: kinematic, dynamic.") from None


#: The most control steps one run may take (about 28 simulated hours at 100 Hz).
MAX_STEPS = 10_000_000
#: A run that drives to the road's end stops this far before it [m]; the horizon never gets shorter
#: than MIN_HORIZON and is clipped in steps of HORIZON_STEP (each length is one QP shape).
ROAD_END_SLACK = 1.0
MIN_HORIZON = 20.0
HORIZON_STEP = 10.0


def clipped_horizon(full: float, left: float) -> float:
    """The path horizon [m] on a road with ``left`` metres left: ``full`` while it fits, then the
    room left rounded down to HORIZON_STEP, never below MIN_HORIZON."""
    if left >= full:
        return full
    return max(math.floor(left / HORIZON_STEP) * HORIZON_STEP, MIN_HORIZON)


#: Re-plan from the measured state when the stitched start is further than this from it.
REPLAN_LATERAL = 0.3  # [m]
REPLAN_LONGITUDINAL = 1.0  # [m]


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """Rates and models of the closed loop.

    Attributes:
        control_dt: controller / vehicle / traffic step [s] (100 Hz).
        plan_period: planning period [s] (10 Hz).
        model: ``KINEMATIC`` (kinematic bicycle, the paper-comparable default) or ``DYNAMIC`` (single
            track with tyres, friction limit and actuator lag; :mod:`lcpersona.sim.dynamic`).
        vehicle: the ego's geometry and limits (default: Apollo's Lincoln MKZ for the kinematic model,
            the BMW 320i of CommonRoad's vetted parameter set for the dynamic one).
        chassis: mass, inertia and tyres of the dynamic model (and the friction limit both models
            are checked against).
        gains: controller gains of the kinematic model's tracker (the dynamic model uses
            :class:`~lcpersona.sim.controller.LQRTracker`).
        weight_scaling: how the path QP's weights depend on speed.
        stop_when_done: end the run before ``scenario.duration`` once every other vehicle is more
            than ``done_gap`` behind the ego and the ego has kept the rightmost lane's centre (within
            0.1 m) for ``done_hold`` seconds with no change pending.
        safety: the safety envelope in the decider and the planner (:mod:`lcpersona.safety`; False
            only to measure what it costs and changes, side by side).
        drive_to_road_end: plan over what is left of the road once it is shorter than the planner's
            horizon (the horizon clipped, the road's end as the route's end) and end the run when the
            front bumper reaches it; False ends the run once the horizon reaches the end (a road
            longer than the run needs, as the scenario files have).
        reuse_path: Apollo's path reuse in lane follow (:data:`~lcpersona.sim.planner.REUSE_CYCLES`):
            the last solved path is driven on while the car keeps its lane on it and nothing enters
            its corridor (``evaluate`` uses it; docs/evaluation.md measures what it changes).
    """

    control_dt: float = 0.01
    plan_period: float = 0.1
    model: VehicleModel = VehicleModel.KINEMATIC
    vehicle: VehicleParams | None = None
    chassis: ChassisParams = BMW_320I
    gains: ControllerGains = field(default_factory=ControllerGains)
    weight_scaling: LateralWeightScaling = LateralWeightScaling.SPEED
    stop_when_done: bool = True
    done_gap: float = 30.0  # [m]
    done_hold: float = 1.0  # [s]
    safety: bool = True
    drive_to_road_end: bool = False
    reuse_path: bool = False

    @property
    def vehicle_params(self) -> VehicleParams:
        """The vehicle geometry in use (``vehicle``, or the model's default car)."""
        if self.vehicle is not None:
            return self.vehicle
        return BMW_320I_VEHICLE if self.model is VehicleModel.DYNAMIC else DEFAULT_VEHICLE

    def __post_init__(self) -> None:
        ranges = (
            ("control_dt", 1e-4, 0.1),
            ("plan_period", 1e-3, 1.0),
            ("done_gap", 0.0, 1e4),
            ("done_hold", 0.0, 600.0),
        )
        check_closed_ranges("SimConfig", self, ranges, SimulationError)
        if not isinstance(self.model, VehicleModel):
            object.__setattr__(self, "model", VehicleModel.parse(self.model))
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
            Y_<name> [m] and H_<name> [rad] of every other vehicle (their centres and headings).
        plan_failures: planning cycles whose QPs failed.
        plan_cycles: planning cycles run; paths_reused: cycles that drove on the last solved path
            (``SimConfig.reuse_path``).
        qp_time: time spent inside OSQP [s]; wall_time: the whole run [s].
        snapshots: what the planner saw each planning cycle: (t, the other vehicles) (the safety
            monitor's view of the traffic: gaps, approaching vehicles, followers' braking).
        collisions: (t, vehicle) collisions the traffic model found itself (SUMO, CommonRoad).
        overrides: planning cycles in which the evasive path replaced the style's.
        ended_by: why the run ended: "duration", "done" (passed everyone, settled right), "horizon"
            (the planner's horizon reached the road's end) or "road end" (the car reached it).
    """

    trace: pd.DataFrame
    scenario: Scenario
    params: StyleParams
    vehicle: VehicleParams
    plan_failures: int
    plan_cycles: int
    model: VehicleModel
    chassis: ChassisParams
    aborts: int
    qp_time: float
    wall_time: float
    snapshots: tuple[tuple[float, tuple[VehicleSnapshot, ...]], ...] = ()
    collisions: tuple[tuple[float, str], ...] = ()
    overrides: int = 0
    ended_by: str = "duration"
    paths_reused: int = 0

    @property
    def friction_limit(self) -> float:
        """mu g of the chassis the run is checked against [m/s^2]."""
        return self.chassis.max_lateral_acceleration

    @property
    def traffic_sizes(self) -> dict[str, tuple[float, float]]:
        """(length, width) [m] of every other vehicle, by name."""
        return {t.name: (t.length, t.width) for t in self.scenario.traffic}


def simulate(
    params: StyleParams,
    scenario: Scenario = DEFAULT_SCENARIO,
    config: SimConfig | None = None,
    *,
    traffic: TrafficModel | None = None,
) -> SimResult:
    """Run ``scenario`` with the style ``params`` and record every signal.

    ``traffic`` replaces the scenario's own vehicles (e.g. SUMO's, :mod:`lcpersona.sim.sumo_bridge`).
    The run ends at ``scenario.duration``, when the ego is done (``config.stop_when_done``), or when
    the planner's horizon reaches the end of the road."""
    cfg = config or SimConfig()
    t_wall = time.perf_counter()
    veh = cfg.vehicle_params
    road = scenario.road
    steps = round(scenario.duration / cfg.control_dt)
    if steps > MAX_STEPS:
        raise SimulationError(
            f"{scenario.duration:g} s at {cfg.control_dt:g} s per step is {steps:,} steps; at most {MAX_STEPS:,} "
            "are allowed (shorten the scenario or enlarge control_dt)."
        )
    plan_every = round(cfg.plan_period / cfg.control_dt)  # >= 1: SimConfig checks it

    if traffic is None:
        traffic = ScenarioTraffic(road, scenario.traffic, (veh.center_offset, veh.length, veh.width))
    ego_l0 = road.lane_center(scenario.ego.lane)
    x0, y0 = road.reference.to_xy(scenario.ego.s, ego_l0)
    yaw0 = road.reference.heading(scenario.ego.s)
    if scenario.ego.pose is not None:
        x0, y0, yaw0 = scenario.ego.pose
    dynamic = cfg.model is VehicleModel.DYNAMIC
    state: BicycleState | DynamicState
    model: KinematicBicycle | DynamicSingleTrack
    if dynamic:
        model = DynamicSingleTrack(veh, cfg.chassis)
        state = model.initial(x0, y0, yaw0, scenario.ego.speed)
        lqr = LQRTracker(cfg.chassis, cfg.control_dt)
    else:
        model = KinematicBicycle(veh)
        state = BicycleState(x=x0, y=y0, yaw=yaw0, v=scenario.ego.speed)
    ctrl = TrackingController(veh.wheel_base, cfg.gains)
    decider = LaneChangeDecider(
        road, scenario.decider, cruise_speed=scenario.ego.cruise, ego_length=veh.length, safety=cfg.safety
    )
    planner = Planner(
        road, veh, cruise_speed=scenario.ego.cruise, speed_limit=scenario.speed_limit,
        weight_scaling=cfg.weight_scaling, safety=cfg.safety, reuse_path=cfg.reuse_path,
        friction_limit=cfg.chassis.max_lateral_acceleration if cfg.safety else math.inf,
    )  # fmt: skip
    center_offset = veh.center_offset
    yield_to = getattr(traffic, "yield_to", None)  # traffic whose drivers cooperate (SUMO's)
    seen: list[tuple[float, tuple[VehicleSnapshot, ...]]] = []

    names = ["t", "x", "y", "s", "l", "heading", "v", "a_x", "a_y", "delta", "delta_sw", "r", "beta", "l_ref",
             "v_ref", "lane", "target_lane"]  # fmt: skip
    rec = np.zeros((steps + 1, len(names)))
    other_xy = np.zeros((steps + 1, 3 * len(traffic.names)))
    plan: Plan | None = None
    lane = target = scenario.ego.lane
    settled_since: float | None = None
    last = steps

    full_horizon = planner.path_length
    road_end = road.length - full_horizon  # beyond it the planner would plan off the road
    ended_by = "duration"
    s, l = road.reference.to_sl(state.x, state.y)
    for k in range(steps + 1):
        t = k * cfg.control_dt
        psi = state.yaw - road.reference.heading(s)
        if k % plan_every == 0:
            others = traffic.snapshots()
            seen.append((t, tuple(others)))
            decision = decider.update(t, s + center_offset, l, state.v, others)
            if decision.ask and yield_to is not None:
                yield_to(decision.ask, state.v)
            target = decision.target_lane
            lane = decider.lane if decider.lane is not None else lane
            start = _plan_start(plan, t, s, l, psi, state, veh.wheel_base)
            if cfg.drive_to_road_end:
                planner.path_length = clipped_horizon(full_horizon, road.length - start.s)
            # always a plan (fallbacks)
            plan = planner.plan(t, start, target, params, others, cfg.plan_period, blocked=decision.blocked)
            if cfg.stop_when_done:
                # done means kept right again: settled in the rightmost lane with no change pending
                settled = not decision.changing and lane == 0 and abs(l - road.lane_center(lane)) < 0.1
                settled_since = (settled_since if settled_since is not None else t) if settled else None
                passed = all(o.s + o.length / 2 < s - cfg.done_gap for o in others)
                if passed and settled_since is not None and t - settled_since >= cfg.done_hold:
                    last, ended_by = k, "done"
            if cfg.drive_to_road_end:
                if s + veh.front_offset >= road.length - ROAD_END_SLACK:
                    last, ended_by = k, "road end"
            elif s >= road_end:
                last, ended_by = k, "horizon"
        assert plan is not None  # the first cycle (k = 0) always plans
        s_ref, v_ref, a_ref = plan.at_time(t)
        l_ref, dl_ref, ddl_ref = plan.at_station(s)
        kappa_ref = curvature(dl_ref, ddl_ref) + road.reference.curvature(s)
        r = state.yaw_rate(veh.wheel_base)
        if dynamic:
            accel = lqr.longitudinal(s, state.v, s_ref, v_ref, a_ref)
            delta = lqr.lateral(state.v, l - l_ref, psi - heading(dl_ref), r, kappa_ref)
            beta = state.beta  # type: ignore[union-attr]
        else:
            accel = ctrl.longitudinal(s, state.v, s_ref, v_ref, a_ref)
            delta = ctrl.lateral(state.v, l_ref - l, heading(dl_ref) - psi, kappa_ref)
            beta = math.atan(0.5 * math.tan(state.delta))  # the CoG's (mid-wheel-base) kinematic sideslip
        rec[k] = (t, state.x, state.y, s, l, state.yaw, state.v, state.a, state.lateral_acceleration(veh.wheel_base),
                  state.delta, state.delta * veh.steer_ratio, r, beta, l_ref, v_ref, lane, target)  # fmt: skip
        if traffic.names:
            other_xy[k] = np.ravel(traffic.poses())
        if k == last:
            break
        state = model.step(state, accel, delta, cfg.control_dt)  # type: ignore[arg-type]
        s, l = road.reference.to_sl(state.x, state.y)
        traffic.step(cfg.control_dt, EgoPose(t + cfg.control_dt, state.x, state.y, state.yaw, state.v, state.a, s, l))

    rec, other_xy = rec[: last + 1], other_xy[: last + 1]
    trace = pd.DataFrame(rec, columns=names)
    trace["lane"] = trace["lane"].astype(int)
    trace["target_lane"] = trace["target_lane"].astype(int)
    for j, name in enumerate(traffic.names):
        trace[f"X_{name}"] = other_xy[:, 3 * j]
        trace[f"Y_{name}"] = other_xy[:, 3 * j + 1]
        trace[f"H_{name}"] = other_xy[:, 3 * j + 2]
    return SimResult(
        trace=trace,
        scenario=scenario,
        params=params,
        vehicle=veh,
        plan_failures=planner.failures,
        plan_cycles=last // plan_every + 1,
        model=cfg.model,
        chassis=cfg.chassis,
        aborts=decider.aborts,
        qp_time=planner.speed_time + planner.path_time,
        wall_time=time.perf_counter() - t_wall,
        snapshots=tuple(seen),
        collisions=tuple(getattr(traffic, "collisions", ())),
        overrides=planner.overrides,
        ended_by=ended_by,
        paths_reused=planner.reused,
    )


def _plan_start(
    plan: Plan | None, t: float, s: float, l: float, psi: float, state: BicycleState | DynamicState, wheel_base: float
) -> PlanStart:
    """Apollo's stitching: start from the last plan at this instant unless the car is too far from it."""
    if plan is not None:
        ps, pv, pa = plan.at_time(t)
        pl, pdl, pddl = plan.at_station(ps)
        if abs(ps - s) < REPLAN_LONGITUDINAL and abs(pl - l) < REPLAN_LATERAL:
            return PlanStart(s=ps, v=pv, a=pa, l=pl, dl=pdl, ddl=pddl)
    kappa = math.tan(state.delta) / wheel_base
    return PlanStart(s=s, v=state.v, a=state.a, l=l, dl=math.tan(psi), ddl=kappa)
