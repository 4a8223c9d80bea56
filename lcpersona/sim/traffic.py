"""Surrounding traffic. Every vehicle moves along the road's Frenet frame.

:class:`TrafficVehicle` is the interface the simulator uses (it also fits an IDM vehicle that reads
the :class:`TrafficView` to find its leader); :class:`ConstantSpeedVehicle` keeps its lane and speed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

__all__ = ["ConstantSpeedVehicle", "TrafficVehicle", "TrafficView", "VehicleSnapshot"]


@dataclass(frozen=True)
class VehicleSnapshot:
    """Where a vehicle is: station s [m] of its centre, offset l [m], speed v [m/s], size [m]."""

    name: str
    s: float
    l: float
    v: float
    length: float
    width: float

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
