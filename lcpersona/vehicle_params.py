"""Vehicle geometry and limits shared by the planners and the simulator.

Defaults are Apollo's Lincoln MKZ (``vehicle_param.pb.txt``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lcpersona.errors import ParameterError
from lcpersona.validation import check_range

__all__ = ["DEFAULT_VEHICLE", "VehicleParams"]


@dataclass(frozen=True, kw_only=True)
class VehicleParams:
    """Geometry and actuator limits of the ego vehicle.

    Attributes:
        wheel_base: distance between the axles [m].
        length: overall length [m].
        width: overall width [m].
        steer_ratio: steering-wheel angle / road-wheel angle [-].
        max_steer_wheel_angle: steering-wheel angle limit [rad].
        max_steer_wheel_rate: steering-wheel rate limit [rad/s].
        max_acceleration: longitudinal acceleration limit [m/s^2].
        max_deceleration: longitudinal deceleration limit, in [-15, 0) [m/s^2] (the limit of a_min).
    """

    wheel_base: float = 2.8448
    length: float = 4.933
    width: float = 2.11
    steer_ratio: float = 16.0
    max_steer_wheel_angle: float = 8.203
    max_steer_wheel_rate: float = 8.552
    max_acceleration: float = 4.0
    max_deceleration: float = -6.0

    def __post_init__(self) -> None:
        for name in ("wheel_base", "length", "width", "steer_ratio", "max_steer_wheel_angle",
                     "max_steer_wheel_rate", "max_acceleration"):  # fmt: skip
            check_range("VehicleParams", name, getattr(self, name), low=0.0, high=math.inf, low_open=True,
                        high_open=True, error=ParameterError)  # fmt: skip
        check_range("VehicleParams", "max_deceleration", self.max_deceleration, low=-15.0, high=0.0,
                    low_open=False, high_open=True, error=ParameterError)  # fmt: skip

    @property
    def center_offset(self) -> float:
        """Rear axle -> body centre along the heading [m] (equal overhangs: wheel_base / 2). The one
        place this offset is defined (:mod:`lcpersona.safety.geometry`)."""
        return self.wheel_base / 2.0

    @property
    def rear_offset(self) -> float:
        """Rear axle -> rear bumper along the heading [m] (negative: the bumper is behind the axle)."""
        return self.center_offset - self.length / 2.0

    @property
    def front_offset(self) -> float:
        """Rear axle -> front bumper along the heading [m]."""
        return self.center_offset + self.length / 2.0

    @property
    def max_steer_angle(self) -> float:
        """Road-wheel angle limit [rad]."""
        return self.max_steer_wheel_angle / self.steer_ratio

    @property
    def max_steer_rate(self) -> float:
        """Road-wheel angle rate limit [rad/s]."""
        return self.max_steer_wheel_rate / self.steer_ratio

    @property
    def kappa_max(self) -> float:
        """Largest path curvature the steering allows, tan(delta_max) / L [1/m]."""
        return math.tan(self.max_steer_angle) / self.wheel_base

    def dkappa_max(self, speed: float) -> float:
        """Largest curvature rate along the path at ``speed``: (delta_rate_max) / (L * v) [1/m^2].

        ``speed`` is clamped below at 1 m/s, as Apollo does, so the bound stays finite.
        """
        return self.max_steer_rate / (self.wheel_base * max(speed, 1.0))


DEFAULT_VEHICLE = VehicleParams()
