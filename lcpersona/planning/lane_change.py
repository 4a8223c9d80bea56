"""One open-loop lane change: the speed QP and the path QP of a preset, planned once (``lcpersona plan``
and the demo; the closed loop is :mod:`lcpersona.sim.simulation`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lcpersona.params import Level, Style, StyleParams
from lcpersona.planning import PathOptimizer, PathProblem, SpeedOptimizer, SpeedProblem, lane_change_corridor
from lcpersona.planning.path import path_horizon
from lcpersona.vehicle_params import DEFAULT_VEHICLE

__all__ = ["PlannedLaneChange", "plan_lane_change"]

LANE_WIDTH = 3.75  # [m]


@dataclass(frozen=True)
class PlannedLaneChange:
    """One open-loop plan: a speed profile over 7 s and a lane-change path over the path horizon."""

    style: Style
    level: Level
    speed_status: str
    path_status: str
    t: np.ndarray
    v: np.ndarray
    a: np.ndarray
    s: np.ndarray
    l: np.ndarray
    speed_ms: float
    path_ms: float

    def station_within(self, eps: float) -> float:
        """First station where the path is within ``eps`` of the target centre [m]."""
        idx = np.flatnonzero(np.abs(self.l) < eps)
        return float(self.s[idx[0]]) if idx.size else float("nan")


def plan_lane_change(
    params: StyleParams, *, style: Style, level: Level, speed: float = 35.0, lead_gap: float = 70.0
) -> PlannedLaneChange:
    """Plan one left lane change at ``speed`` [m/s] behind a car ``lead_gap`` [m] ahead doing
    80 km/h: the speed QP follows it (it is in the lane the car leaves), the path QP moves the
    car from l = +3.75 m to the target-lane centre."""
    t = np.arange(71, dtype=np.float64) * 0.1
    s_upper = lead_gap + 22.2 * t - DEFAULT_VEHICLE.length - 5.0
    speed_plan = SpeedOptimizer().plan(
        SpeedProblem(
            s0=0.0, v0=speed, v_cruise=speed, v_limit=130 / 3.6, s_upper=s_upper,
            s_ref=np.minimum(speed * t, s_upper),
        ),
        params,
    )  # fmt: skip
    half = LANE_WIDTH / 2
    lo, hi = lane_change_corridor(
        -half, half, car_width=DEFAULT_VEHICLE.width, l_adc=LANE_WIDTH, delta_adc=params.delta_adc
    )
    path_plan = PathOptimizer().plan(
        PathProblem(l0=LANE_WIDTH, speed=speed, length=path_horizon(speed), l_lower=lo, l_upper=hi), params
    )
    return PlannedLaneChange(
        style=style,
        level=level,
        speed_status=speed_plan.status.value,
        path_status=path_plan.status.value,
        t=speed_plan.t,
        v=speed_plan.v,
        a=speed_plan.a,
        s=path_plan.s,
        l=path_plan.l,
        speed_ms=speed_plan.solve_time * 1e3,
        path_ms=path_plan.solve_time * 1e3,
    )
