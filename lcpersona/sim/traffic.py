"""Surrounding traffic. Every vehicle moves along the road's Frenet frame.

:class:`TrafficVehicle` is the interface the simulator uses (it also fits an IDM vehicle that reads
the :class:`TrafficView` to find its leader); :class:`ConstantSpeedVehicle` keeps its lane and speed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from lcpersona.sim.road import Road
    from lcpersona.sim.scenario import TrafficSpec

#: What the ego perceives of co-simulated traffic (SUMO, CommonRoad recordings): vehicles within
#: this far ahead [m] (a long-range radar) ...
PERCEPTION_RADIUS = 250.0
#: ... and this far behind [m]
PERCEPTION_BEHIND = 120.0
#: a smaller lateral speed [m/s] is reported as 0: the lane shapes' wiggle against the reference
#: line, not a lane change (SUMO's lane change: ~1.2 m/s)
MIN_DL = 0.3

__all__ = [
    "MIN_DL",
    "PERCEPTION_BEHIND",
    "PERCEPTION_RADIUS",
    "ConstantSpeedVehicle",
    "EgoPose",
    "LaneChangingVehicle",
    "ScenarioTraffic",
    "TrafficModel",
    "TrafficVehicle",
    "TrafficView",
    "VehicleSnapshot",
]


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


@dataclass(frozen=True)
class EgoPose:
    """The ego as the traffic sees it after a control step: time t [s], rear-axle position (x, y)
    [m], heading yaw [rad], speed v [m/s], acceleration a [m/s^2], Frenet (s, l) of the rear axle."""

    t: float
    x: float
    y: float
    yaw: float
    v: float
    a: float
    s: float
    l: float


class TrafficModel(Protocol):
    """Everything around the ego, as the closed loop drives it.

    ``names`` are the vehicles recorded in the trace (their world positions, from
    :meth:`positions`, in that order); a traffic model with a changing population (SUMO) records
    none and keeps its own log."""

    names: tuple[str, ...]

    def snapshots(self) -> list[VehicleSnapshot]:
        """The vehicles the ego perceives now, in the road's Frenet frame."""
        ...

    def step(self, dt: float, ego: EgoPose) -> None:
        """Advance by one control step ``dt`` [s]; ``ego`` is where the ego is after it."""
        ...

    def positions(self) -> list[tuple[float, float]]:
        """World centre (x, y) [m] of each of ``names``."""
        ...


class ScenarioTraffic:
    """A scenario file's vehicles: constant speed, or a scripted lane change."""

    def __init__(self, road: Road, specs: Sequence[TrafficSpec]) -> None:
        self.road = road
        self.vehicles: list[TrafficVehicle] = [
            ConstantSpeedVehicle(t.name, s=t.s, l=road.lane_center(t.lane), v=t.speed, length=t.length, width=t.width)
            if t.change_lane is None
            else LaneChangingVehicle(
                t.name,
                s=t.s,
                l=road.lane_center(t.lane),
                v=t.speed,
                target_l=road.lane_center(t.change_lane),
                change_at=t.change_at,
                duration=t.change_duration,
                length=t.length,
                width=t.width,
            )
            for t in specs
        ]
        self.names = tuple(v.name for v in self.vehicles)

    def snapshots(self) -> list[VehicleSnapshot]:
        return [v.snapshot() for v in self.vehicles]

    def step(self, dt: float, ego: EgoPose) -> None:
        for v in self.vehicles:
            v.step(dt, self)

    def positions(self) -> list[tuple[float, float]]:
        out = []
        for v in self.vehicles:
            snap = v.snapshot()
            out.append(self.road.reference.to_xy(snap.s, snap.l))
        return out
