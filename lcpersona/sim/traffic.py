"""Surrounding traffic. Every vehicle moves along the road's Frenet frame.

:class:`TrafficVehicle` is the interface the simulator uses (it also fits an IDM vehicle that reads
the :class:`TrafficView` to find its leader); :class:`ConstantSpeedVehicle` keeps its lane and speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

__all__ = ["ConstantSpeedVehicle", "LaneChangingVehicle", "TrafficVehicle", "TrafficView", "VehicleSnapshot"]


@dataclass(frozen=True)
class VehicleSnapshot:
    """Where a vehicle is: station s [m] of its centre, offset l [m], speed v [m/s], size [m], and
    its lateral speed dl [m/s] (what a prediction module sees of a lane change under way)."""

    name: str
    s: float
    l: float
    v: float
    length: float
    width: float
    dl: float = 0.0

    def predict_s(self, t: float) -> float:
        """Constant-speed prediction of the station after ``t`` seconds [m]."""
        return self.s + self.v * t


class TrafficView(Protocol):
    """What a traffic vehicle may look at: the other vehicles, ego included."""

    def snapshots(self) -> list[VehicleSnapshot]: ...


class TrafficVehicle(Protocol):
    """A surrounding vehicle the simulator steps at the control rate."""

    name: str

    def snapshot(self) -> VehicleSnapshot: ...

    def step(self, dt: float, view: TrafficView) -> None: ...


class ConstantSpeedVehicle:
    """Keeps lane offset ``l`` and speed ``v``.

    Args:
        name: id used in the trace (X_name, Y_name).
        s: initial station of the vehicle's centre [m].
        l: lateral offset of its centre [m].
        v: speed [m/s].
        length, width: size [m].
    """

    def __init__(self, name: str, *, s: float, l: float, v: float, length: float = 4.8, width: float = 1.9) -> None:
        self.name = name
        self.s = s
        self.l = l
        self.v = v
        self.length = length
        self.width = width

    def snapshot(self) -> VehicleSnapshot:
        return VehicleSnapshot(self.name, self.s, self.l, self.v, self.length, self.width)

    def step(self, dt: float, view: TrafficView) -> None:
        self.s += self.v * dt


class LaneChangingVehicle(ConstantSpeedVehicle):
    """A constant-speed vehicle that changes to offset ``target_l`` at time ``change_at`` [s] over
    ``duration`` [s] with a smooth (half-cosine) lateral profile: a cut-in when it moves in front
    of the ego."""

    def __init__(
        self, name: str, *, s: float, l: float, v: float, target_l: float, change_at: float, duration: float = 3.0,
        length: float = 4.8, width: float = 1.9,
    ) -> None:  # fmt: skip
        super().__init__(name, s=s, l=l, v=v, length=length, width=width)
        self.l0 = l
        self.target_l = target_l
        self.change_at = change_at
        self.duration = duration
        self.t = 0.0

    def step(self, dt: float, view: TrafficView) -> None:
        super().step(dt, view)
        self.t += dt
        u = min(max((self.t - self.change_at) / self.duration, 0.0), 1.0)
        self.l = self.l0 + (self.target_l - self.l0) * 0.5 * (1.0 - math.cos(math.pi * u))

    def snapshot(self) -> VehicleSnapshot:
        u = (self.t - self.change_at) / self.duration
        dl = 0.0
        if 0.0 < u < 1.0:
            dl = (self.target_l - self.l0) * 0.5 * math.pi * math.sin(math.pi * u) / self.duration
        return VehicleSnapshot(self.name, self.s, self.l, self.v, self.length, self.width, dl)
