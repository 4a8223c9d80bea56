"""One planning cycle (10 Hz): both QPs from the style parameters, Apollo-style.

The path QP plans in the frame of the lane the decider chose (l = 0 at its centre) over
max(100 m, 8 s x cruise speed); the speed QP plans 7 s with ST boundaries from the vehicles ahead
whose lane the planned path occupies when the ego would reach them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from lcpersona.params import StyleParams
from lcpersona.planning import PathOptimizer, PathProblem, SpeedOptimizer, SpeedProblem, lane_change_corridor
from lcpersona.planning.path import LateralWeightScaling, path_horizon
from lcpersona.sim.road import Road
from lcpersona.sim.traffic import VehicleSnapshot
from lcpersona.vehicle import VehicleParams

__all__ = ["Plan", "PlanStart", "Planner"]

FloatArray = npt.NDArray[np.float64]

FOLLOW_MIN_GAP = 5.0  # [m] hard gap to the car ahead (bumper to bumper)
FOLLOW_HEADWAY = 1.0  # [s] time gap the reference keeps behind a car ahead
LATERAL_MARGIN = 0.3  # [m] extra lateral clearance for an ST overlap
SPEED_GRID = 0.5  # [m/s] resolution of the speed the path weights are evaluated at
PATH_DS = 0.5  # [m] path knot spacing (Apollo's)


@dataclass(frozen=True)
class PlanStart:
    """Planning start state: rear-axle station s [m], speed v, accel a; lateral (l, l', l'')."""

    s: float
    v: float
    a: float
    l: float
    dl: float
    ddl: float


@dataclass(frozen=True, eq=False)
class Plan:
    """A stitched trajectory: speed profile over time and path over station (absolute l)."""

    t0: float
    t: FloatArray
    s: FloatArray
    v: FloatArray
    a: FloatArray
    path_s: FloatArray
    path_l: FloatArray
    path_dl: FloatArray
    path_ddl: FloatArray
    ok: bool
    message: str = ""

    def at_time(self, t: float) -> tuple[float, float, float]:
        """(s, v, a) of the speed profile at absolute time t (clamped to the horizon)."""
        return _lerp3(self.t, self.s, self.v, self.a, t - self.t0)

    def at_station(self, s: float) -> tuple[float, float, float]:
        """(l, l', l'') of the path at absolute station s (clamped to the horizon)."""
        return _lerp3(self.path_s, self.path_l, self.path_dl, self.path_ddl, s)


def _lerp3(x: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray, q: float) -> tuple[float, float, float]:
    """Linear interpolation of three series sharing the abscissa ``x`` (one search for all three)."""
    n = len(x)
    if n == 1 or q <= x[0]:
        return float(a[0]), float(b[0]), float(c[0])
    if q >= x[-1]:
        return float(a[-1]), float(b[-1]), float(c[-1])
    i = int(np.searchsorted(x, q)) - 1
    w = (q - x[i]) / (x[i + 1] - x[i])
    return (
        float(a[i] + w * (a[i + 1] - a[i])),
        float(b[i] + w * (b[i + 1] - b[i])),
        float(c[i] + w * (c[i + 1] - c[i])),
    )


class Planner:
    """Holds the two optimizers (one warm workspace each) and builds each cycle's problems."""

    def __init__(
        self,
        road: Road,
        vehicle: VehicleParams,
        *,
        cruise_speed: float,
        speed_limit: float,
        weight_scaling: LateralWeightScaling = LateralWeightScaling.SPEED,
    ) -> None:
        self.road = road
        self.vehicle = vehicle
        self.cruise = cruise_speed
        self.speed_limit = speed_limit
        self.weight_scaling = weight_scaling
        self.path_length = path_horizon(cruise_speed)
        self.speed_opt = SpeedOptimizer()
        self.path_opt = PathOptimizer()
        self.front_offset = vehicle.wheel_base / 2 + vehicle.length / 2  # rear axle -> front bumper [m]
        self.center_offset = vehicle.wheel_base / 2  # rear axle -> body centre [m]
        self._last_lane: int | None = None
        # knot times of the speed QP (Apollo's 0.1 s over 7 s, SpeedProblem's defaults)
        self._speed_t = SpeedProblem(s0=0.0, v0=0.0, v_cruise=cruise_speed).t
        self.speed_time = 0.0
        self.path_time = 0.0
        self.failures = 0

    def plan(
        self, t: float, start: PlanStart, lane: int, params: StyleParams, others: list[VehicleSnapshot], period: float
    ) -> Plan:
        road = self.road
        center = road.lane_center(lane)
        lo_lane, hi_lane = road.lane_bounds(lane)
        l_rel = start.l - center
        lo, hi = lane_change_corridor(
            lo_lane - center, hi_lane - center, car_width=self.vehicle.width, l_adc=l_rel, delta_adc=params.delta_adc
        )
        shift = round(max(start.v, 0.0) * period / PATH_DS)
        # a new target lane is a new frame: move the warm start into it
        l_offset = 0.0 if self._last_lane is None else road.lane_center(self._last_lane) - center
        # The speed that scales the lateral weights, on a 0.5 m/s grid: the weights (and so OSQP's
        # KKT factorisation) change only when the speed moves to another grid value.
        weight_speed = max(round(start.v / SPEED_GRID) * SPEED_GRID, 1.0)
        self._last_lane = lane
        path = self.path_opt.plan(
            PathProblem(
                l0=l_rel, dl0=start.dl, ddl0=start.ddl, speed=weight_speed, length=self.path_length, ds=PATH_DS,
                l_lower=lo, l_upper=hi, vehicle=self.vehicle, weight_scaling=self.weight_scaling,
            ),
            params,
            shift=shift,
            l_offset=l_offset,
        )  # fmt: skip
        self.path_time += path.solve_time
        if not path.ok:
            self.failures += 1
            return self._failed(t, f"path QP {path.status.value}")
        path_s = start.s + path.s
        path_l = path.l + center

        tk = self._speed_t
        s_upper = np.full(len(tk), np.inf)
        v_ref = min(self.cruise, self.speed_limit)
        s_ref = start.s + start.v * tk + 0.5 * (v_ref - start.v) * np.minimum(tk, 4.0) * tk / 4.0
        half_w = self.vehicle.width / 2
        for o in others:
            rear0 = o.s - o.length / 2
            if rear0 <= start.s + self.front_offset:
                continue  # beside or behind: not an ST boundary for the speed QP
            so = o.s + o.v * tk
            l_at = np.interp(so - self.center_offset, path_s, path_l)
            overlap = np.abs(l_at - o.l) < half_w + o.width / 2 + LATERAL_MARGIN
            if not overlap.any():
                continue
            bound = so - o.length / 2 - self.front_offset - FOLLOW_MIN_GAP
            s_upper = np.where(overlap, np.minimum(s_upper, bound), s_upper)
            keep = bound - FOLLOW_HEADWAY * o.v
            s_ref = np.where(overlap, np.minimum(s_ref, keep), s_ref)
        s_ref = np.maximum.accumulate(np.maximum(s_ref, start.s))
        problem = SpeedProblem(
            s0=start.s, v0=start.v, a0=start.a, v_cruise=self.cruise, v_limit=self.speed_limit,
            s_lower=np.full(len(tk), start.s), s_upper=s_upper, s_ref=np.minimum(s_ref, s_upper),
        )  # fmt: skip
        speed = self.speed_opt.plan(problem, params, shift=1)
        self.speed_time += speed.solve_time
        if not speed.ok:
            # Apollo re-solves with relaxed bounds: the vehicle's full deceleration
            relaxed = params.replace(a_min=self.vehicle.max_deceleration)
            speed = self.speed_opt.plan(problem, relaxed)
            self.speed_time += speed.solve_time
            if not speed.ok:
                self.failures += 1
                return self._failed(t, f"speed QP {speed.status.value}")
        return Plan(
            t0=t, t=speed.t, s=speed.s, v=speed.v, a=speed.a,
            path_s=path_s, path_l=path_l, path_dl=path.dl, path_ddl=path.ddl, ok=True,
        )  # fmt: skip

    def _failed(self, t: float, message: str) -> Plan:
        e = np.zeros(1)
        return Plan(t0=t, t=e, s=e, v=e, a=e, path_s=e, path_l=e, path_dl=e, path_ddl=e, ok=False, message=message)


def curvature(dl: float, ddl: float) -> float:
    """Curvature of a path y = l(s) on a straight reference line [1/m]."""
    return float(ddl / (1.0 + dl * dl) ** 1.5)


def heading(dl: float) -> float:
    return math.atan(dl)
