"""Dynamic single-track (bicycle) model with tyre forces, a friction limit and actuator lag.

State (:class:`DynamicState`): rear-axle position x, y [m], yaw [rad], body-frame velocities of the
centre of gravity vx, vy [m/s], yaw rate r [rad/s], road-wheel angle delta [rad] and the achieved
longitudinal acceleration a [m/s^2]; the lateral acceleration a_y [m/s^2] and sideslip beta [rad]
of the last step are kept for the trace.

Model (centre of gravity, body frame)::

    vx' = a + r vy - Fyf sin(delta) / m
    vy' = (Fyf cos(delta) + Fyr) / m - r vx
    r'  = (lf Fyf cos(delta) - lr Fyr) / Iz

Tyres: a lateral magic formula per axle, Fy = D sin(C atan(B alpha)), with D = mu Fz (the friction
limit, reduced by the longitudinal acceleration on a friction circle) and B C D = mu C_S Fz, the
normalised cornering stiffness C_S of CommonRoad's single-track model, so that in the linear
region the force equals CommonRoad's ``vehicle_dynamics_st``. Vertical loads include the
longitudinal load transfer (h_cg). Slip angles alpha_f = delta - atan((vy + lf r) / vx),
alpha_r = -atan((vy - lr r) / vx).

Actuators: the steering angle follows its command as a first-order lag (time constant tau_steer)
limited by the steering rate; the acceleration follows its command as a first-order lag
(tau_accel). Below LOW_SPEED the kinematic relations hold (the tyre model is singular at vx = 0).

Integration: classical Runge-Kutta (RK4) at the control step (0.01 s).

Parameters: :data:`BMW_320I`, CommonRoad's vetted ``parameters_vehicle2`` (BMW 320i): mass, yaw
inertia, axle distances, CoG height, friction coefficient (p_dy1) and normalised cornering
stiffness (-p_ky1 / p_dy1) as that package gives them (a test checks them against it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

from lcpersona.errors import ParameterError
from lcpersona.validation import check_range
from lcpersona.vehicle_params import VehicleParams

if TYPE_CHECKING:
    from lcpersona.sim.vehicle_model import EgoState

__all__ = ["BMW_320I", "BMW_320I_VEHICLE", "ChassisParams", "DynamicSingleTrack", "DynamicState"]

G = 9.81  # [m/s^2]
LOW_SPEED = 1.0  # [m/s] below this the kinematic relations replace the tyre model


@dataclass(frozen=True, kw_only=True)
class ChassisParams:
    """Mass, inertia and tyres of a car.

    Attributes:
        mass: total mass [kg].
        inertia_z: yaw moment of inertia [kg m^2].
        lf, lr: distance of the front / rear axle from the centre of gravity [m].
        h_cg: height of the centre of gravity [m].
        mu: tyre-road friction coefficient [-].
        cornering_stiffness: normalised cornering stiffness C_S of both axles [1/rad]
            (axle force = mu C_S Fz alpha in the linear region).
        shape: magic-formula shape factor C [-] (1.3: the usual lateral value).
        tau_steer: steering actuator time constant [s].
        tau_accel: acceleration (drive / brake) actuator time constant [s].
    """

    mass: float
    inertia_z: float
    lf: float
    lr: float
    h_cg: float
    mu: float
    cornering_stiffness: float
    shape: float = 1.3
    tau_steer: float = 0.05
    tau_accel: float = 0.2

    def __post_init__(self) -> None:
        for f in fields(self):
            check_range("ChassisParams", f.name, getattr(self, f.name), low=0.0, high=math.inf, low_open=True,
                        high_open=True, error=ParameterError)  # fmt: skip

    @property
    def wheel_base(self) -> float:
        return self.lf + self.lr

    @property
    def max_lateral_acceleration(self) -> float:
        """mu g: the most lateral acceleration the tyres can give on a level road [m/s^2]."""
        return self.mu * G

    def axle_stiffness(self) -> tuple[float, float]:
        """Linear cornering stiffness of the front and rear axle at rest [N/rad]."""
        fz_f = self.mass * G * self.lr / self.wheel_base
        fz_r = self.mass * G * self.lf / self.wheel_base
        return self.mu * self.cornering_stiffness * fz_f, self.mu * self.cornering_stiffness * fz_r


#: CommonRoad's parameters_vehicle2 (BMW 320i), commonroad-vehicle-models 3.0.2.
BMW_320I = ChassisParams(
    mass=1093.2952334674046,
    inertia_z=1791.5995300122856,
    lf=1.1561957064,
    lr=1.4227170936,
    h_cg=0.61373004,  # h_s, the sprung-mass CoG height CommonRoad's single-track model uses
    mu=1.0489,
    cornering_stiffness=21.92 / 1.0489,
)
#: The BMW 320i's geometry for the planner (CommonRoad: l 4.508 m, w 1.610 m, wheel base a + b).
#: Steering ratio and steering-wheel limits are not in CommonRoad's set: Apollo's (16, 8.203 rad,
#: 8.552 rad/s) are kept, so the steering-wheel KPIs read as for the default vehicle.
BMW_320I_VEHICLE = VehicleParams(wheel_base=BMW_320I.wheel_base, length=4.508, width=1.610)


@dataclass(frozen=True)
class DynamicState:
    """See the module docstring; x, y are the rear axle's position [m]."""

    x: float
    y: float
    yaw: float
    vx: float
    vy: float = 0.0
    r: float = 0.0
    delta: float = 0.0
    a: float = 0.0
    a_y: float = 0.0
    beta: float = 0.0

    @property
    def v(self) -> float:
        """Speed of the centre of gravity [m/s]."""
        return math.hypot(self.vx, self.vy)

    def yaw_rate(self, wheel_base: float) -> float:
        return self.r

    def lateral_acceleration(self, wheel_base: float) -> float:
        return self.a_y


class DynamicSingleTrack:
    """Integrates :class:`DynamicState` under a :class:`VehicleParams` (limits) and a
    :class:`ChassisParams` (mass, tyres, actuators): a
    :class:`~lcpersona.sim.vehicle_model.VehicleDynamics`, as the kinematic model.
    """

    def __init__(self, vehicle: VehicleParams = BMW_320I_VEHICLE, chassis: ChassisParams = BMW_320I) -> None:
        self.vehicle = vehicle
        self.chassis = chassis
        c = chassis
        self._mu_cs = c.mu * c.cornering_stiffness
        self._b = c.cornering_stiffness / c.shape  # B with B C D = mu C_S Fz and D = mu Fz

    def initial_state(self, x: float, y: float, yaw: float, v: float) -> DynamicState:
        """Straight running at speed v [m/s] with the rear axle at (x, y)."""
        return DynamicState(x=x, y=y, yaw=yaw, vx=v)

    def adopt(self, state: EgoState) -> DynamicState:
        """Another model's state as this one's: its pose, speed (along the heading), yaw rate,
        steering angle and acceleration, no sideways velocity."""
        if isinstance(state, DynamicState):
            return state
        r = state.yaw_rate(self.chassis.wheel_base)
        return DynamicState(x=state.x, y=state.y, yaw=state.yaw, vx=state.v, r=r, delta=state.delta, a=state.a)

    def _forces(self, vx: float, vy: float, r: float, delta: float, a: float) -> tuple[float, float]:
        c = self.chassis
        L = c.wheel_base
        fz_f = c.mass * (G * c.lr - a * c.h_cg) / L
        fz_r = c.mass * (G * c.lf + a * c.h_cg) / L
        # friction circle: what the longitudinal force uses is not available sideways
        share = math.sqrt(max(1.0 - (a / (c.mu * G)) ** 2, 0.0))
        alpha_f = delta - math.atan2(vy + c.lf * r, vx)
        alpha_r = -math.atan2(vy - c.lr * r, vx)
        b, shape = self._b, c.shape
        fy_f = c.mu * fz_f * share * math.sin(shape * math.atan(b * alpha_f))
        fy_r = c.mu * fz_r * share * math.sin(shape * math.atan(b * alpha_r))
        return fy_f, fy_r

    def _deriv(self, s: tuple[float, ...], delta_cmd: float, a_cmd: float) -> tuple[float, ...]:
        _, _, yaw, vx, vy, r, delta, a = s
        c, veh = self.chassis, self.vehicle
        d_delta = (delta_cmd - delta) / c.tau_steer
        d_delta = min(max(d_delta, -veh.max_steer_rate), veh.max_steer_rate)
        d_a = (a_cmd - a) / c.tau_accel
        cos_y, sin_y = math.cos(yaw), math.sin(yaw)
        if vx < LOW_SPEED:
            # kinematic relations at the CoG (the slip angles are undefined at rest)
            L = c.wheel_base
            r_k = vx * math.tan(delta) / L
            vy_k = r_k * c.lr
            d_vx = a
            d_vy = (vy_k - vy) / 0.05
            d_r = (r_k - r) / 0.05
        else:
            fy_f, fy_r = self._forces(vx, vy, r, delta, a)
            cd, sd = math.cos(delta), math.sin(delta)
            d_vx = a + r * vy - fy_f * sd / c.mass
            d_vy = (fy_f * cd + fy_r) / c.mass - r * vx
            d_r = (c.lf * fy_f * cd - c.lr * fy_r) / c.inertia_z
        # the rear axle's velocity in the world frame
        vy_ra = vy - c.lr * r
        d_x = vx * cos_y - vy_ra * sin_y
        d_y = vx * sin_y + vy_ra * cos_y
        return (d_x, d_y, r, d_vx, d_vy, d_r, d_delta, d_a)

    def step(self, state: EgoState, accel: float, delta_cmd: float, dt: float) -> DynamicState:
        """The state ``dt`` later (another model's state is adopted first, :meth:`adopt`)."""
        state = self.adopt(state)
        veh = self.vehicle
        a_cmd = min(max(accel, veh.max_deceleration), veh.max_acceleration)
        d_cmd = min(max(delta_cmd, -veh.max_steer_angle), veh.max_steer_angle)
        if state.vx <= 0.0 and a_cmd <= 0.0:  # standing still: brakes hold the car
            return DynamicState(state.x, state.y, state.yaw, 0.0, 0.0, 0.0, state.delta, 0.0, 0.0, 0.0)
        s0 = (state.x, state.y, state.yaw, state.vx, state.vy, state.r, state.delta, state.a)
        k1 = self._deriv(s0, d_cmd, a_cmd)
        k2 = self._deriv(tuple(a + 0.5 * dt * b for a, b in zip(s0, k1, strict=True)), d_cmd, a_cmd)
        k3 = self._deriv(tuple(a + 0.5 * dt * b for a, b in zip(s0, k2, strict=True)), d_cmd, a_cmd)
        k4 = self._deriv(tuple(a + dt * b for a, b in zip(s0, k3, strict=True)), d_cmd, a_cmd)
        new = [a + dt / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(s0, k1, k2, k3, k4, strict=True)]
        x, y, yaw, vx, vy, r, delta, a = new
        delta = min(max(delta, -veh.max_steer_angle), veh.max_steer_angle)
        if vx < 0.0:  # braking to a stop, not reversing
            vx, vy, r, a = 0.0, 0.0, 0.0, 0.0
        d = self._deriv((x, y, yaw, vx, vy, r, delta, a), d_cmd, a_cmd)
        a_y = d[4] + vx * r  # lateral acceleration of the CoG [m/s^2]
        beta = math.atan2(vy, vx) if vx > LOW_SPEED else 0.0
        return DynamicState(x, y, yaw, vx, vy, r, delta, a, a_y, beta)
