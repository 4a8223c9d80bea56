"""The ego's vehicle model behind one interface: what the closed loop steps and tracks.

:class:`VehicleDynamics` is what :func:`~lcpersona.sim.simulation.simulate` integrates (the
kinematic bicycle, :mod:`lcpersona.sim.kinematic`, and the dynamic single track,
:mod:`lcpersona.sim.dynamic`, both implement it), :class:`EgoState` what it reads from a state and
:class:`Tracker` the controller that drives it (:mod:`lcpersona.sim.controller`).
:func:`lcpersona.sim.simulation.make_vehicle` and :func:`~lcpersona.sim.simulation.make_tracker`
build the pair a :class:`VehicleModel` names; nothing else branches on the model. This module
imports no model, so the models can name its protocols.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Protocol

from lcpersona.errors import SimulationError

__all__ = ["EgoState", "Tracker", "VehicleDynamics", "VehicleModel"]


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


class EgoState(Protocol):
    """What the closed loop reads from a model's state: the rear axle's position x, y [m], yaw
    [rad], speed v [m/s], road-wheel angle delta [rad], the acceleration of the last step a
    [m/s^2] and the sideslip beta [rad] of the centre of gravity."""

    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def yaw(self) -> float: ...
    @property
    def v(self) -> float: ...
    @property
    def delta(self) -> float: ...
    @property
    def a(self) -> float: ...
    @property
    def beta(self) -> float: ...

    def yaw_rate(self, wheel_base: float) -> float:
        """Yaw rate r [rad/s]."""
        ...

    def lateral_acceleration(self, wheel_base: float) -> float:
        """Lateral acceleration a_y [m/s^2]."""
        ...


class VehicleDynamics(Protocol):
    """A vehicle model: its state at the start and one integration step under the commands (the
    acceleration [m/s^2] and the road-wheel angle [rad], clipped to the vehicle's limits)."""

    def initial_state(self, x: float, y: float, yaw: float, v: float) -> EgoState:
        """Straight running at speed v [m/s] with the rear axle at (x, y) and heading ``yaw``."""
        ...

    def step(self, state: EgoState, accel: float, delta_cmd: float, dt: float) -> EgoState:
        """The state ``dt`` seconds later."""
        ...


class Tracker(Protocol):
    """Feedforward from the plan plus feedback, at the control rate.

    Errors are the vehicle's against the plan (the sign convention of docs/simulation.md):
    e_y = l - l_ref [m], e_psi = psi - psi_ref [rad]."""

    def longitudinal(self, s: float, v: float, s_ref: float, v_ref: float, a_ref: float) -> float:
        """Acceleration command [m/s^2]."""
        ...

    def lateral(self, v: float, e_y: float, e_psi: float, r: float, kappa_ref: float) -> float:
        """Road-wheel angle command [rad] (``r``: the yaw rate [rad/s])."""
        ...
