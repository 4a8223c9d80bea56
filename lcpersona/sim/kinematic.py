"""Kinematic bicycle model of the ego vehicle, referenced at the rear axle.

State: x, y [m] (rear axle), yaw [rad], v [m/s], delta [rad] (road-wheel angle).
Inputs per step: commanded acceleration [m/s^2] and road-wheel angle [rad], clipped to the
vehicle's acceleration, steering-angle and steering-rate limits.

Integration scheme (dt = 0.01 s by default): the steering angle moves toward its command at
most at the rate limit, the speed changes with the (clipped) acceleration, and the pose moves
along the exact circular arc of curvature tan(delta)/L at the step's mean speed (exact for
constant speed and steering).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from lcpersona.vehicle_params import DEFAULT_VEHICLE, VehicleParams

if TYPE_CHECKING:
    from lcpersona.sim.vehicle_model import EgoState

__all__ = ["BicycleState", "KinematicBicycle"]


@dataclass(frozen=True)
class BicycleState:
    """Ego state: rear-axle position x, y [m], yaw [rad], speed v [m/s], road-wheel angle delta [rad],
    and the acceleration applied over the last step a [m/s^2]."""

    x: float
    y: float
    yaw: float
    v: float
    delta: float = 0.0
    a: float = 0.0

    def yaw_rate(self, wheel_base: float) -> float:
        """r = v tan(delta) / L [rad/s]."""
        return self.v * math.tan(self.delta) / wheel_base

    def lateral_acceleration(self, wheel_base: float) -> float:
        """a_y = v r [m/s^2]."""
        return self.v * self.yaw_rate(wheel_base)

    @property
    def beta(self) -> float:
        """Kinematic sideslip of the centre of gravity (mid wheel base): atan(tan(delta) / 2) [rad]."""
        return math.atan(0.5 * math.tan(self.delta))


class KinematicBicycle:
    """Integrates :class:`BicycleState` under the limits of a :class:`VehicleParams`
    (a :class:`~lcpersona.sim.vehicle_model.VehicleDynamics`)."""

    def __init__(self, vehicle: VehicleParams = DEFAULT_VEHICLE) -> None:
        self.vehicle = vehicle

    def initial_state(self, x: float, y: float, yaw: float, v: float) -> BicycleState:
        """Straight running at speed v [m/s] with the rear axle at (x, y)."""
        return BicycleState(x=x, y=y, yaw=yaw, v=v)

    def step(self, state: EgoState, accel: float, delta_cmd: float, dt: float) -> BicycleState:
        """The state ``dt`` later; any model's state steps (the bicycle reads its pose, speed and
        steering angle)."""
        veh = self.vehicle
        a = min(max(accel, veh.max_deceleration), veh.max_acceleration)
        target = min(max(delta_cmd, -veh.max_steer_angle), veh.max_steer_angle)
        max_change = veh.max_steer_rate * dt
        delta = state.delta + min(max(target - state.delta, -max_change), max_change)
        v_new = max(state.v + a * dt, 0.0)
        a_eff = (v_new - state.v) / dt
        dist = 0.5 * (state.v + v_new) * dt
        kappa = math.tan(delta) / veh.wheel_base
        dyaw = kappa * dist
        if abs(dyaw) < 1e-9:
            dx = dist * math.cos(state.yaw + 0.5 * dyaw)
            dy = dist * math.sin(state.yaw + 0.5 * dyaw)
        else:
            radius = 1.0 / kappa
            dx = radius * (math.sin(state.yaw + dyaw) - math.sin(state.yaw))
            dy = radius * (math.cos(state.yaw) - math.cos(state.yaw + dyaw))
        return BicycleState(x=state.x + dx, y=state.y + dy, yaw=state.yaw + dyaw, v=v_new, delta=delta, a=a_eff)
