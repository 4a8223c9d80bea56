"""Surrounding traffic. Every vehicle moves along the road's Frenet frame.

:class:`TrafficVehicle` is the interface the simulator uses (it also fits an IDM vehicle that reads
the :class:`TrafficView` to find its leader); :class:`ConstantSpeedVehicle` keeps its lane and speed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from lcpersona.sim.car_following import ACC_MOTORWAY, AccParams, acc_acceleration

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
    "ReactiveVehicle",
    "ScenarioTraffic",
    "TrafficModel",
    "TrafficVehicle",
    "TrafficView",
    "VehicleSnapshot",
]


@dataclass(frozen=True)
class VehicleSnapshot:
    """Where a vehicle is: station s [m] of its centre, offset l [m], speed v [m/s], size [m], its
    lateral speed dl [m/s] (what a prediction module sees of a lane change under way), its
    longitudinal acceleration a [m/s^2] (what the safety monitor reads of a follower's braking) and
    whether it is in a lane that ends on the right of lane 0 (``merging``: an acceleration lane or a
    dropped lane, whose vehicles move into lane 0; what a map tells prediction of a lane's end)."""

    name: str
    s: float
    l: float
    v: float
    length: float
    width: float
    dl: float = 0.0
    a: float = 0.0
    merging: bool = False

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
    [m], heading yaw [rad], speed v [m/s], acceleration a [m/s^2], Frenet (s, l) of the rear axle,
    and its indicator: the lane it is changing into (None when it keeps its lane)."""

    t: float
    x: float
    y: float
    yaw: float
    v: float
    a: float
    s: float
    l: float
    indicator: int | None = None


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

    def poses(self) -> list[tuple[float, float, float]]:
        """World centre (x, y) [m] and heading [rad] of each of ``names``."""
        ...


#: Braking [m/s^2] a reactive vehicle may impose on its new follower, or accept behind its new leader,
#: when it changes lanes (MOBIL's safety criterion b_safe; Kesting, Treiber and Helbing 2007).
SAFE_BRAKING = 4.0
#: Extra lateral clearance [m] under which a vehicle ahead counts as a reactive vehicle's leader.
LEADER_MARGIN = 0.3
#: Name of the ego in the view reactive vehicles read.
EGO_NAME = "ego"


class _Snapshots:
    """A fixed list of snapshots as a :class:`TrafficView` (everyone moves on the same state)."""

    def __init__(self, snaps: list[VehicleSnapshot]) -> None:
        self._snaps = snaps

    def snapshots(self) -> list[VehicleSnapshot]:
        return self._snaps


def _nearest(
    me: VehicleSnapshot, l: float, view: list[VehicleSnapshot], *, ahead: bool
) -> tuple[float, VehicleSnapshot | None]:
    """The nearest vehicle ahead of (or behind) ``me`` whose body overlaps laterally with one at offset
    ``l``: (bumper-to-bumper gap, it)."""
    best, found = math.inf, None
    sign = 1.0 if ahead else -1.0
    for o in view:
        if o.name == me.name or sign * (o.s - me.s) <= 0.0:
            continue
        if abs(o.l - l) < (o.width + me.width) / 2 + LEADER_MARGIN:
            gap = sign * (o.s - me.s) - (o.length + me.length) / 2
            if gap < best:
                best, found = gap, o
    return best, found


def _leader(me: VehicleSnapshot, l: float, view: list[VehicleSnapshot]) -> tuple[float, VehicleSnapshot | None]:
    return _nearest(me, l, view, ahead=True)


def _follower(me: VehicleSnapshot, l: float, view: list[VehicleSnapshot]) -> tuple[float, VehicleSnapshot | None]:
    return _nearest(me, l, view, ahead=False)


class ReactiveVehicle:
    """A vehicle driven by the ACC car-following model (:mod:`lcpersona.sim.car_following`) behind
    whatever is ahead of it in its lane, the ego included; with ``target_l`` it changes lanes once
    ``change_at`` [s] has passed and the change is safe by MOBIL's criterion (neither it nor its new
    follower would need to brake harder than SAFE_BRAKING), over ``duration`` [s] on a half-cosine.

    Args:
        name, s, l, v, length, width: as :class:`ConstantSpeedVehicle`; ``v`` is also the desired speed.
        params: car-following parameters.
    """

    def __init__(
        self, name: str, *, s: float, l: float, v: float, length: float = 4.8, width: float = 1.9,
        target_l: float | None = None, change_at: float = 0.0, duration: float = 3.0,
        params: AccParams = ACC_MOTORWAY,
    ) -> None:  # fmt: skip
        self.name = name
        self.s, self.l, self.v, self.a = s, l, v, 0.0
        self.v0 = v
        self.length, self.width = length, width
        self.params = params
        self.target_l = target_l
        self.change_at = change_at
        self.duration = duration
        self.l0 = l
        self.t = 0.0
        self.started: float | None = None

    def snapshot(self) -> VehicleSnapshot:
        dl = 0.0
        if self.started is not None and self.target_l is not None:
            u = (self.t - self.started) / self.duration
            if 0.0 < u < 1.0:
                dl = (self.target_l - self.l0) * 0.5 * math.pi * math.sin(math.pi * u) / self.duration
        return VehicleSnapshot(self.name, self.s, self.l, self.v, self.length, self.width, dl, self.a)

    def _accel_behind(self, me: VehicleSnapshot, l: float, view: list[VehicleSnapshot]) -> float:
        gap, lead = _leader(me, l, view)
        if lead is None:
            return acc_acceleration(self.v, self.v0, math.inf, 0.0, 0.0, self.params)
        return acc_acceleration(self.v, self.v0, gap, lead.v, lead.a, self.params)

    def _safe_to_change(self, me: VehicleSnapshot, view: list[VehicleSnapshot]) -> bool:
        assert self.target_l is not None
        if self._accel_behind(me, self.target_l, view) < -SAFE_BRAKING:
            return False
        gap, foll = _follower(me, self.target_l, view)
        if foll is None:
            return True
        v0_f = max(foll.v, 1.0)  # the follower's own desired speed is unknown: its current speed
        return acc_acceleration(foll.v, v0_f, gap, self.v, self.a, self.params) >= -SAFE_BRAKING

    def step(self, dt: float, view: TrafficView) -> None:
        snaps = view.snapshots()
        me = self.snapshot()
        if (
            self.target_l is not None
            and self.started is None
            and self.t >= self.change_at
            and self._safe_to_change(me, snaps)
        ):
            self.started = self.t
        a = self._accel_behind(me, self.l, snaps)
        if self.started is not None and self.target_l is not None:  # both lanes while it moves across
            a = min(a, self._accel_behind(me, self.target_l, snaps))
        self.a = a
        v_new = max(self.v + a * dt, 0.0)
        self.s += 0.5 * (self.v + v_new) * dt
        self.v = v_new
        self.t += dt
        if self.started is not None and self.target_l is not None:
            u = min(max((self.t - self.started) / self.duration, 0.0), 1.0)
            self.l = self.l0 + (self.target_l - self.l0) * 0.5 * (1.0 - math.cos(math.pi * u))


class ScenarioTraffic:
    """A scenario file's vehicles: constant speed, a scripted lane change, or reactive (``driver:
    reactive``: the ACC model behind whatever is ahead, the ego included, and a lane change when it
    is safe).

    Args:
        road: the road.
        specs: the scenario's vehicles.
        ego_size: (rear axle -> centre, length, width) of the ego [m], for the reactive vehicles' view.
    """

    def __init__(
        self, road: Road, specs: Sequence[TrafficSpec], ego_size: tuple[float, float, float] | None = None
    ) -> None:
        self.road = road
        if ego_size is None:
            from lcpersona.vehicle_params import DEFAULT_VEHICLE

            ego_size = (DEFAULT_VEHICLE.center_offset, DEFAULT_VEHICLE.length, DEFAULT_VEHICLE.width)
        self.ego_size = ego_size
        self.vehicles: list[TrafficVehicle] = [_vehicle(road, t) for t in specs]
        self.names = tuple(v.name for v in self.vehicles)
        self._ego: VehicleSnapshot | None = None

    def snapshots(self) -> list[VehicleSnapshot]:
        return [v.snapshot() for v in self.vehicles]

    def step(self, dt: float, ego: EgoPose) -> None:
        snaps = self.snapshots()
        if self._ego is not None:
            snaps.append(self._ego)
        view = _Snapshots(snaps)
        for v in self.vehicles:
            v.step(dt, view)
        off, length, width = self.ego_size
        self._ego = VehicleSnapshot(EGO_NAME, ego.s + off, ego.l, ego.v, length, width, 0.0, ego.a)

    def poses(self) -> list[tuple[float, float, float]]:
        out = []
        ref = self.road.reference
        for v in self.vehicles:
            snap = v.snapshot()
            x, y = ref.to_xy(snap.s, snap.l)
            out.append((x, y, ref.heading(snap.s) + math.atan2(snap.dl, max(snap.v, 0.1))))
        return out


def _vehicle(road: Road, t: TrafficSpec) -> TrafficVehicle:
    l = road.lane_center(t.lane)
    target = road.lane_center(t.change_lane) if t.change_lane is not None else None
    if t.driver == "reactive":
        return ReactiveVehicle(
            t.name, s=t.s, l=l, v=t.speed, length=t.length, width=t.width, target_l=target, change_at=t.change_at,
            duration=t.change_duration,
        )  # fmt: skip
    if target is None:
        return ConstantSpeedVehicle(t.name, s=t.s, l=l, v=t.speed, length=t.length, width=t.width)
    return LaneChangingVehicle(
        t.name, s=t.s, l=l, v=t.speed, target_l=target, change_at=t.change_at, duration=t.change_duration,
        length=t.length, width=t.width,
    )  # fmt: skip
