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
from lcpersona.sim.controller import ControllerGains, LQRTracker, TrackingController
from lcpersona.sim.decider import LaneChangeDecider
from lcpersona.sim.dynamic import BMW_320I, BMW_320I_VEHICLE, ChassisParams, DynamicSingleTrack
from lcpersona.sim.kinematic import KinematicBicycle
from lcpersona.sim.live import LiveParams, ParamUpdate, Switch
from lcpersona.sim.planner import Plan, Planner, PlanStart, curvature, heading
from lcpersona.sim.scenario import DEFAULT_SCENARIO, Scenario
from lcpersona.sim.traffic import EgoPose, ScenarioTraffic, TrafficModel, VehicleSnapshot
from lcpersona.sim.vehicle_model import EgoState, Tracker, VehicleDynamics, VehicleModel
from lcpersona.validation import check_closed_ranges
from lcpersona.vehicle_params import DEFAULT_VEHICLE, VehicleParams

__all__ = ["SimConfig", "SimResult", "VehicleModel", "clipped_horizon", "make_tracker", "make_vehicle", "simulate"]


def make_vehicle(model: VehicleModel, vehicle: VehicleParams, chassis: ChassisParams) -> VehicleDynamics:
    """The vehicle model ``model`` of a car with geometry and limits ``vehicle`` (and, for the
    dynamic model, mass, tyres and actuators ``chassis``)."""
    if model is VehicleModel.DYNAMIC:
        return DynamicSingleTrack(vehicle, chassis)
    return KinematicBicycle(vehicle)


def make_tracker(
    model: VehicleModel, vehicle: VehicleParams, chassis: ChassisParams, dt: float, gains: ControllerGains
) -> Tracker:
    """The tracker of ``model``: Apollo's LQR + PID (:class:`LQRTracker`) for the dynamic model, the
    kinematic tracker with ``gains`` (:class:`TrackingController`) for the kinematic one."""
    if model is VehicleModel.DYNAMIC:
        return LQRTracker(chassis, dt)
    return TrackingController(vehicle.wheel_base, gains)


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
        switches: the parameter updates of a live source (``simulate(live=...)``), in order;
            ``params`` is the set the run started with.
        qp_setups: OSQP workspaces the planner set up over the run.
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
    switches: tuple[Switch, ...] = ()
    qp_setups: int = 0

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
    live: LiveParams | None = None,
) -> SimResult:
    """Run ``scenario`` with the style ``params`` and record every signal.

    ``traffic`` replaces the scenario's own vehicles (e.g. SUMO's, :mod:`lcpersona.sim.sumo_bridge`).
    ``live`` changes the parameters while the car drives (:mod:`lcpersona.sim.live`: an update waits
    for the lane change under way to finish).
    The run ends at ``scenario.duration``, when the ego is done (``config.stop_when_done``), or when
    the planner's horizon reaches the end of the road."""
    t_wall = time.perf_counter()
    loop = _ClosedLoop(params, scenario, config or SimConfig(), traffic, live)
    loop.run()
    return loop.result(t_wall)


#: The trace's columns before the other vehicles' (SimResult.trace).
TRACE_COLUMNS = ("t", "x", "y", "s", "l", "heading", "v", "a_x", "a_y", "delta", "delta_sw", "r", "beta", "l_ref",
                 "v_ref", "lane", "target_lane")  # fmt: skip


class _ClosedLoop:
    """One run of :func:`simulate`: the models it steps and what it records."""

    def __init__(
        self, params: StyleParams, scenario: Scenario, cfg: SimConfig, traffic: TrafficModel | None,
        live: LiveParams | None = None,
    ) -> None:  # fmt: skip
        self.params, self.scenario, self.cfg, self.live = params, scenario, cfg, live
        self.start_params = params
        self.pending: list[tuple[float, ParamUpdate]] = []  # given, waiting for the lane change to end
        self.switches: list[Switch] = []
        self.unconfirmed: list[int] = []  # switches whose first planning cycle has not run yet
        veh = self.veh = cfg.vehicle_params
        road = self.road = scenario.road
        self.steps = round(scenario.duration / cfg.control_dt)
        if self.steps > MAX_STEPS:
            raise SimulationError(
                f"{scenario.duration:g} s at {cfg.control_dt:g} s per step is {self.steps:,} steps; at most "
                f"{MAX_STEPS:,} are allowed (shorten the scenario or enlarge control_dt)."
            )
        self.plan_every = round(cfg.plan_period / cfg.control_dt)  # >= 1: SimConfig checks it
        if traffic is None:
            traffic = ScenarioTraffic(road, scenario.traffic, (veh.center_offset, veh.length, veh.width))
        self.traffic = traffic
        self.model = make_vehicle(cfg.model, veh, cfg.chassis)
        self.state = self.model.initial_state(*_initial_pose(scenario), scenario.ego.speed)
        self.tracker = make_tracker(cfg.model, veh, cfg.chassis, cfg.control_dt, cfg.gains)
        self.decider = LaneChangeDecider(
            road, scenario.decider, cruise_speed=scenario.ego.cruise, ego_length=veh.length, safety=cfg.safety
        )
        self.planner = Planner(
            road, veh, cruise_speed=scenario.ego.cruise, speed_limit=scenario.speed_limit,
            weight_scaling=cfg.weight_scaling, safety=cfg.safety, reuse_path=cfg.reuse_path,
            friction_limit=cfg.chassis.max_lateral_acceleration if cfg.safety else math.inf,
        )  # fmt: skip
        self.yield_to = getattr(traffic, "yield_to", None)  # traffic whose drivers cooperate (SUMO's)
        self.seen: list[tuple[float, tuple[VehicleSnapshot, ...]]] = []
        self.rec = np.zeros((self.steps + 1, len(TRACE_COLUMNS)))
        self.other_xy = np.zeros((self.steps + 1, 3 * len(traffic.names)))
        self.plan: Plan | None = None
        self.lane = self.target = scenario.ego.lane
        self.settled_since: float | None = None
        self.last = self.steps
        self.full_horizon = self.planner.path_length
        self.road_end = road.length - self.full_horizon  # beyond it the planner would plan off the road
        self.ended_by = "duration"

    def run(self) -> None:
        """Decider + planner every ``plan_every`` steps, controller + vehicle + traffic every step."""
        cfg, road = self.cfg, self.road
        s, l = road.reference.to_sl(self.state.x, self.state.y)
        for k in range(self.steps + 1):
            t = k * cfg.control_dt
            psi = self.state.yaw - road.reference.heading(s)
            if k % self.plan_every == 0:
                self._plan_cycle(k, t, s, l, psi)
            accel, delta = self._control(k, t, s, l, psi)
            if k == self.last:
                break
            state = self.state = self.model.step(self.state, accel, delta, cfg.control_dt)
            s, l = road.reference.to_sl(state.x, state.y)
            indicator = self.target if self.target != self.lane else None
            pose = EgoPose(t + cfg.control_dt, state.x, state.y, state.yaw, state.v, state.a, s, l, indicator)
            self.traffic.step(cfg.control_dt, pose)

    def _plan_cycle(self, k: int, t: float, s: float, l: float, psi: float) -> None:
        """Decide, plan, and end the run when it is done or the road is."""
        cfg, road, veh, state = self.cfg, self.road, self.veh, self.state
        others = self.traffic.snapshots()
        self.seen.append((t, tuple(others)))
        if self.live is not None:
            self._take_updates(t)
        decision = self.decider.update(t, s + veh.center_offset, l, state.v, others)
        if decision.ask and self.yield_to is not None:
            self.yield_to(decision.ask, state.v)
        self.target = decision.target_lane
        self.planner.merge_speed = decision.merge_speed
        lane = self.lane = self.decider.lane if self.decider.lane is not None else self.lane
        start = _plan_start(self.plan, t, s, l, psi, state, veh.wheel_base)
        if cfg.drive_to_road_end:
            self.planner.path_length = clipped_horizon(self.full_horizon, road.length - start.s)
        # always a plan (fallbacks)
        self.plan = self.planner.plan(
            t, start, self.target, self.params, others, cfg.plan_period, blocked=decision.blocked
        )
        if self.unconfirmed:  # the set-ups after the first cycle planned with the new parameters
            for i in self.unconfirmed:
                sw = self.switches[i]
                self.switches[i] = Switch(sw.t_given, sw.t_applied, sw.update, sw.setups_before, self.planner.qp_setups)
            self.unconfirmed = []
        if cfg.stop_when_done:
            # done means kept right again: settled in the rightmost lane with no change pending
            settled = not decision.changing and lane == 0 and abs(l - road.lane_center(lane)) < 0.1
            self.settled_since = (self.settled_since if self.settled_since is not None else t) if settled else None
            passed = all(o.s + o.length / 2 < s - cfg.done_gap for o in others)
            if passed and self.settled_since is not None and t - self.settled_since >= cfg.done_hold:
                self.last, self.ended_by = k, "done"
        if cfg.drive_to_road_end:
            if s + veh.front_offset >= road.length - ROAD_END_SLACK:
                self.last, self.ended_by = k, "road end"
        elif s >= self.road_end:
            self.last, self.ended_by = k, "horizon"

    def _take_updates(self, t: float) -> None:
        """Poll the live source; apply what it gave once no lane change is under way (the decider has
        no target lane before this cycle's decision, so a change that starts now uses the new set)."""
        assert self.live is not None
        update = self.live.poll(t)
        if update is not None:
            self.pending.append((t, update))
        if not self.pending or self.decider.target is not None:
            return
        before = self.planner.qp_setups
        for given, upd in self.pending:  # several during one change: the last one stands
            self.switches.append(Switch(given, t, upd, before, before))
            self.unconfirmed.append(len(self.switches) - 1)
        last = self.pending[-1][1]
        self.params = last.params
        if last.cruise is not None:
            self.planner.cruise = self.decider.cruise = last.cruise
        self.pending = []

    def _control(self, k: int, t: float, s: float, l: float, psi: float) -> tuple[float, float]:
        """Record step ``k`` and return the tracker's commands (acceleration, road-wheel angle)."""
        plan, state, veh = self.plan, self.state, self.veh
        assert plan is not None  # the first cycle (k = 0) always plans
        s_ref, v_ref, a_ref = plan.at_time(t)
        l_ref, dl_ref, ddl_ref = plan.at_station(s)
        kappa_ref = curvature(dl_ref, ddl_ref) + self.road.reference.curvature(s)
        r = state.yaw_rate(veh.wheel_base)
        accel = self.tracker.longitudinal(s, state.v, s_ref, v_ref, a_ref)
        delta = self.tracker.lateral(state.v, l - l_ref, psi - heading(dl_ref), r, kappa_ref)
        self.rec[k] = (t, state.x, state.y, s, l, state.yaw, state.v, state.a,
                       state.lateral_acceleration(veh.wheel_base), state.delta, state.delta * veh.steer_ratio, r,
                       state.beta, l_ref, v_ref, self.lane, self.target)  # fmt: skip
        if self.traffic.names:
            self.other_xy[k] = np.ravel(self.traffic.poses())
        return accel, delta

    def result(self, t_wall: float) -> SimResult:
        """The run's :class:`SimResult` (``t_wall``: when it started, by ``time.perf_counter``)."""
        last, planner, traffic = self.last, self.planner, self.traffic
        rec, other_xy = self.rec[: last + 1], self.other_xy[: last + 1]
        trace = pd.DataFrame(rec, columns=list(TRACE_COLUMNS))
        trace["lane"] = trace["lane"].astype(int)
        trace["target_lane"] = trace["target_lane"].astype(int)
        for j, name in enumerate(traffic.names):
            trace[f"X_{name}"] = other_xy[:, 3 * j]
            trace[f"Y_{name}"] = other_xy[:, 3 * j + 1]
            trace[f"H_{name}"] = other_xy[:, 3 * j + 2]
        return SimResult(
            trace=trace,
            scenario=self.scenario,
            params=self.start_params,
            vehicle=self.veh,
            plan_failures=planner.failures,
            plan_cycles=last // self.plan_every + 1,
            model=self.cfg.model,
            chassis=self.cfg.chassis,
            aborts=self.decider.aborts,
            qp_time=planner.speed_time + planner.path_time,
            wall_time=time.perf_counter() - t_wall,
            snapshots=tuple(self.seen),
            collisions=tuple(getattr(traffic, "collisions", ())),
            overrides=planner.overrides,
            ended_by=self.ended_by,
            paths_reused=planner.reused,
            switches=tuple(self.switches),
            qp_setups=planner.qp_setups,
        )


def _initial_pose(scenario: Scenario) -> tuple[float, float, float]:
    """The ego's rear axle (x, y) [m] and heading [rad] at the start: its pose, or its lane's centre
    at its station."""
    if scenario.ego.pose is not None:
        return scenario.ego.pose
    road = scenario.road
    x0, y0 = road.reference.to_xy(scenario.ego.s, road.lane_center(scenario.ego.lane))
    return x0, y0, road.reference.heading(scenario.ego.s)


def _plan_start(
    plan: Plan | None, t: float, s: float, l: float, psi: float, state: EgoState, wheel_base: float
) -> PlanStart:
    """Apollo's stitching: start from the last plan at this instant unless the car is too far from it."""
    if plan is not None:
        ps, pv, pa = plan.at_time(t)
        pl, pdl, pddl = plan.at_station(ps)
        if abs(ps - s) < REPLAN_LONGITUDINAL and abs(pl - l) < REPLAN_LATERAL:
            return PlanStart(s=ps, v=pv, a=pa, l=pl, dl=pdl, ddl=pddl)
    kappa = math.tan(state.delta) / wheel_base
    return PlanStart(s=s, v=state.v, a=state.a, l=l, dl=math.tan(psi), ddl=kappa)
