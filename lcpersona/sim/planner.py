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
from lcpersona.planning import PathOptimizer, PathPlan, PathProblem, SpeedOptimizer, SpeedProblem, lane_change_corridor
from lcpersona.planning.path import LateralWeightScaling, path_horizon
from lcpersona.sim.road import Road
from lcpersona.sim.traffic import VehicleSnapshot
from lcpersona.vehicle import VehicleParams

__all__ = ["Plan", "PlanStart", "Planner"]

FloatArray = npt.NDArray[np.float64]

FOLLOW_MIN_GAP = 5.0  # [m] hard gap to the car ahead (bumper to bumper)
#: Gap kept to a standing vehicle [m] (Apollo's max_stop_distance_obstacle): room to pull out around it.
STOP_GAP = 10.0
#: Floor of the speed that scales the path weights [m/s]: below it a pull-out from standstill would be
#: planned with near-zero lateral weights (a kink the car cannot follow without overshooting).
MIN_WEIGHT_SPEED = 5.0
FOOTPRINT_POINTS = 7  # points on the car's centre line for the ST footprint check
PATH_BUFFER = 0.5  # [m] lateral and longitudinal clearance of a carved-out vehicle in the path bounds
#: Curvature speed limit: sqrt(a_lat_max / |kappa|) [m/s^2]. 4 m/s^2 is about 0.4 g, above every
#: paper preset's lane change (max 3.5 m/s^2), so on a straight road it only acts in tight manoeuvres.
MAX_LATERAL_ACCELERATION = 4.0
#: Lateral deceleration [m/s^2] assumed when the path corridor makes room for the car's lateral motion
#: to die out (an aborted lane change is still moving out when it turns back).
ABORT_LATERAL_ACCELERATION = 5.0
COMFORT_DECELERATION = -2.0  # [m/s^2] the curvature limit never asks for more braking than this
COMFORT_JERK = -2.0  # [m/s^3] ... nor for braking harder faster than this (half the speed QP's jerk bound)
CURVATURE_EVERY = 10  # evaluate the reference line's curvature every 10 knots (5 m), interpolate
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
    message: str = ""  # "fallback: path" / "fallback: speed" when a fallback made the plan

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
    """Holds the two optimizers (one warm workspace each) and builds each cycle's problems.

    Apollo's pipeline, reduced to what a motorway lane change needs:

    1. **Path bounds**: the lane-change corridor of the target lane, with the footprints of vehicles
       outside the target lane carved out (Apollo's path-bounds decider), so the path clears a slow
       or stopped car it passes; if that leaves no room, the uncarved corridor (the speed profile then
       yields).
    2. **Path QP**; if it fails, a path that holds the lane the car is in; if that fails too, a
       straight path at the current offset (fallback).
    3. **ST boundaries** from the car's whole footprint along the planned path against each vehicle
       ahead (constant-speed prediction), not from one sample point.
    4. **Speed limits**: the road's, relaxed to max(limit, v0) when the car starts above it (Apollo),
       and a curvature limit sqrt(a_lat_max / |kappa|) from the reference line plus the path.
    5. **Speed QP**; if it fails, again with the vehicle's full deceleration (Apollo's relaxed
       re-solve); if that fails, a stopping / following profile at the deceleration that stops the
       car before the first blocked station (fallback). A run never ends for want of a plan.
    """

    def __init__(
        self,
        road: Road,
        vehicle: VehicleParams,
        *,
        cruise_speed: float,
        speed_limit: float,
        weight_scaling: LateralWeightScaling = LateralWeightScaling.SPEED,
        max_lateral_acceleration: float = MAX_LATERAL_ACCELERATION,
    ) -> None:
        self.road = road
        self.vehicle = vehicle
        self.cruise = cruise_speed
        self.speed_limit = speed_limit
        self.weight_scaling = weight_scaling
        self.max_lateral_acceleration = max_lateral_acceleration
        self.path_length = path_horizon(cruise_speed)
        self.speed_opt = SpeedOptimizer()
        self.path_opt = PathOptimizer()
        self.front_offset = vehicle.wheel_base / 2 + vehicle.length / 2  # rear axle -> front bumper [m]
        self.center_offset = vehicle.wheel_base / 2  # rear axle -> body centre [m]
        self._last_lane: int | None = None
        self._last_path: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None
        # knot times of the speed QP (Apollo's 0.1 s over 7 s, SpeedProblem's defaults)
        self._speed_t = SpeedProblem(s0=0.0, v0=0.0, v_cruise=cruise_speed).t
        self.speed_time = 0.0
        self.path_time = 0.0
        self.failures = 0  # cycles in which a QP failed and a fallback was used

    # ------------------------------------------------------------------ path
    def _corridor(
        self, lane: int, start: PlanStart, params: StyleParams, others: list[VehicleSnapshot], carve: bool
    ) -> tuple[FloatArray, FloatArray]:
        """(lower, upper) bounds on l per path knot, in the frame of ``lane``'s centre."""
        road = self.road
        center = road.lane_center(lane)
        lo_lane, hi_lane = road.lane_bounds(lane)
        lo0, hi0 = lane_change_corridor(
            lo_lane - center, hi_lane - center, car_width=self.vehicle.width, l_adc=start.l - center,
            delta_adc=params.delta_adc,
        )  # fmt: skip
        n = round(self.path_length / PATH_DS) + 1
        lo, hi = np.full(n, lo0), np.full(n, hi0)
        # room for the car's lateral motion to die out (an aborted change is still moving out): the
        # offset it reaches braking its lateral speed at the path's lateral-acceleration bound
        ddl_max = ABORT_LATERAL_ACCELERATION / max(start.v, MIN_WEIGHT_SPEED) ** 2
        l0, dl0 = start.l - center, start.dl
        reach = l0 + 1.2 * math.copysign(dl0 * dl0 / (2.0 * ddl_max), dl0) + math.copysign(0.2, dl0)
        stop_at = min(round(1.5 * abs(dl0) / ddl_max / PATH_DS) + 1, n)
        if dl0 > 0.0:
            hi[:stop_at] = np.maximum(hi[:stop_at], reach)
        elif dl0 < 0.0:
            lo[:stop_at] = np.minimum(lo[:stop_at], reach)
        if not carve:
            return lo, hi
        xs = start.s + np.arange(n) * PATH_DS  # rear-axle stations of the knots
        t_at = (xs - start.s) / max(start.v, 1.0)  # when the car gets there at its current speed
        half_w = self.vehicle.width / 2 + PATH_BUFFER
        t_lo, t_hi = road.lane_bounds(lane)
        for o in others:
            if t_lo <= o.l < t_hi:
                continue  # in the target lane: the speed profile deals with it
            so = o.s + o.v * t_at
            near = np.abs(xs + self.center_offset - so) < (self.vehicle.length + o.length) / 2 + PATH_BUFFER
            near[0] = False  # the start state is fixed
            if not near.any():
                continue
            lo_c, hi_c = lo.copy(), hi.copy()
            l_rel = o.l - center
            if l_rel < 0:  # on the right of the target-lane centre: push the lower bound up
                lo_c[near] = np.maximum(lo_c[near], l_rel + o.width / 2 + half_w)
            else:
                hi_c[near] = np.minimum(hi_c[near], l_rel - o.width / 2 - half_w)
            if np.all(lo_c <= hi_c):
                lo, hi = lo_c, hi_c
        return lo, hi

    def _path(
        self, start: PlanStart, lane: int, params: StyleParams, others: list[VehicleSnapshot], period: float
    ) -> tuple[PathPlan, int] | None:
        """The first path that solves: carved corridor in ``lane``, uncarved, then the current lane."""
        shift = round(max(start.v, 0.0) * period / PATH_DS)
        weight_speed = max(round(start.v / SPEED_GRID) * SPEED_GRID, MIN_WEIGHT_SPEED)
        current = self.road.lane_of(start.l)
        attempts = [(lane, True), (lane, False)] + ([(current, False)] if current != lane else [])
        for k, (ln, carve) in enumerate(attempts):
            center = self.road.lane_center(ln)
            lo, hi = self._corridor(ln, start, params, others, carve)
            # a new frame (another lane) moves the warm start into it
            l_offset = 0.0 if self._last_lane is None else self.road.lane_center(self._last_lane) - center
            self._last_lane = ln
            path = self.path_opt.plan(
                PathProblem(
                    l0=start.l - center, dl0=start.dl, ddl0=start.ddl, speed=weight_speed, length=self.path_length,
                    ds=PATH_DS, l_lower=lo, l_upper=hi, vehicle=self.vehicle, weight_scaling=self.weight_scaling,
                ),
                params,
                shift=shift if k == 0 else 0,
                l_offset=l_offset,
            )  # fmt: skip
            self.path_time += path.solve_time
            if path.ok:
                return path, ln
        return None

    # ----------------------------------------------------------------- speed
    def _st_bounds(
        self, start: PlanStart, path_s: FloatArray, path_l: FloatArray, path_dl: FloatArray,
        others: list[VehicleSnapshot],
    ) -> tuple[FloatArray, FloatArray]:  # fmt: skip
        """(s_upper, s_ref) per speed knot from the car's footprint along the path.

        The body is FOOTPRINT_POINTS points on its centre line, rear bumper to front bumper, each
        W/2 wide, placed along the path with the path's heading; a path station is blocked at time t
        when one of them is inside a vehicle's box (constant-speed prediction) widened by
        LATERAL_MARGIN. The car must stay FOLLOW_MIN_GAP (STOP_GAP for a standing vehicle) behind the
        first blocked station."""
        tk = self._speed_t
        veh = self.vehicle
        s_upper = np.full(len(tk), np.inf)
        v_ref = min(self.cruise, float(self.road.speed_limits(np.array([start.s]), self.speed_limit)[0]))
        s_ref = start.s + start.v * tk + 0.5 * (v_ref - start.v) * np.minimum(tk, 4.0) * tk / 4.0
        ahead = [o for o in others if o.s - o.length / 2 > start.s + self.front_offset]
        if ahead:
            # stations the car can reach in the horizon (every second knot: 1 m)
            reach = start.s + max(start.v, self.cruise) * tk[-1] + 20.0
            keep = path_s <= reach
            xs, ls, dls = path_s[keep][::2], path_l[keep][::2], path_dl[keep][::2]
            theta = np.arctan(dls)
            d = np.linspace(self.center_offset - veh.length / 2, self.center_offset + veh.length / 2, FOOTPRINT_POINTS)
            ps = xs[:, None] + d[None, :] * np.cos(theta)[:, None]  # (stations, points)
            pl = ls[:, None] + d[None, :] * np.sin(theta)[:, None]
            pl_lo, pl_hi = float(pl.min()), float(pl.max())
            s_far = float(ps.max())
        # the blocked station per (vehicle, knot): vehicles keeping their lane all at once, then the
        # ones changing lanes (few) one by one
        keeping: list[VehicleSnapshot] = []
        bounds: list[tuple[FloatArray, float]] = []  # (first blocked station per knot, vehicle speed)
        for o in ahead:
            half = veh.width / 2 + o.width / 2 + LATERAL_MARGIN
            if o.s - o.length / 2 > s_far:
                continue  # beyond every station the car can reach in the horizon
            if o.dl == 0.0:
                if o.l + half > pl_lo and o.l - half < pl_hi:  # else beside every body point of the path
                    keeping.append(o)
                continue
            # a lateral move under way (a lane change, a merge from a converging ramp): it goes on at
            # its lateral speed up to the first lane centre ahead of it in that direction
            w = self.road.lane_width
            k = math.ceil((o.l - 0.05) / w) if o.dl > 0 else math.floor((o.l + 0.05) / w)
            l_end = min(max(k * w, -w), (self.road.n_lanes - 1) * w)  # no further than a lane beyond
            lo_t = np.clip(o.l + o.dl * tk, min(o.l, l_end), max(o.l, l_end))
            lat = np.abs(pl[None, :, :] - lo_t[:, None, None]) < half
            if not lat.any():
                continue
            so = o.s + o.v * tk  # (T,)
            # (T, stations, points): a body point inside the vehicle's box at time t
            blocked = (lat & (np.abs(ps[None, :, :] - so[:, None, None]) < o.length / 2)).any(axis=2)
            bounds.append((np.where(blocked.any(axis=1), xs[np.argmax(blocked, axis=1)], np.inf), o.v))
        if keeping:
            ol = np.array([o.l for o in keeping])
            half_w = veh.width / 2 + np.array([o.width for o in keeping]) / 2 + LATERAL_MARGIN
            half_len = np.array([o.length for o in keeping]) / 2
            so_all = np.array([o.s for o in keeping])[:, None] + np.array([o.v for o in keeping])[:, None] * tk
            lat_v = np.abs(pl[None, :, :] - ol[:, None, None]) < half_w[:, None, None]  # (V, stations, points)
            # the body points beside a vehicle are a contiguous run along the body (a straight line
            # crossing a band), so "one of them inside its box" is "their station span
            # [p_min, p_max] meets the box's (so - L/2, so + L/2)": (V, T, stations), not x points
            p_min = np.where(lat_v, ps[None], np.inf).min(axis=2)
            p_max = np.where(lat_v, ps[None], -np.inf).max(axis=2)
            hit = (p_max[:, None, :] > (so_all - half_len[:, None])[:, :, None]) & (
                p_min[:, None, :] < (so_all + half_len[:, None])[:, :, None]
            )
            first_v = np.where(hit.any(axis=2), xs[np.argmax(hit, axis=2)], np.inf)  # (V, T)
            bounds += [(first_v[k], o.v) for k, o in enumerate(keeping)]
        for first, v_o in bounds:
            bound = first - (STOP_GAP if v_o < 0.5 else FOLLOW_MIN_GAP)
            s_upper = np.minimum(s_upper, bound)
            s_ref = np.where(np.isfinite(bound), np.minimum(s_ref, bound - FOLLOW_HEADWAY * v_o), s_ref)
        # inside the gap already: stand still rather than back up (the QP's s >= s0)
        s_upper = np.maximum(s_upper, start.s)
        s_ref = np.maximum.accumulate(np.maximum(s_ref, start.s))
        return s_upper, np.minimum(s_ref, s_upper)

    def _reachable(self, start: PlanStart, a_min: float) -> FloatArray:
        """The lowest speed per knot the speed QP can surely reach: from a0, braking harder at
        COMFORT_JERK down to max(COMFORT_DECELERATION, a_min) (within the QP's jerk and a_min
        bounds, so a limit never below it keeps the QP feasible)."""
        t = self._speed_t
        floor = max(COMFORT_DECELERATION, a_min)
        a0 = max(start.a, -20.0)
        a = np.maximum(a0 + COMFORT_JERK * t, min(a0, floor))
        v = start.v + np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))])
        return np.maximum(v, 0.0)

    def _v_limit(
        self, start: PlanStart, s_ref: FloatArray, path_s: FloatArray, kappa: FloatArray, a_min: float
    ) -> FloatArray:
        """Per speed knot: the road limit (at least v0, Apollo's relaxation) and the curvature limit."""
        reachable = self._reachable(start, a_min)
        if self.road.limit_s:  # limits along the road: each knot's own, eased in at comfortable braking
            base = np.maximum(self.road.speed_limits(s_ref, self.speed_limit), reachable)
        else:
            base = np.full(len(s_ref), max(self.speed_limit, start.v))
        kappa_at = np.interp(s_ref, path_s, np.abs(kappa))
        curve = np.sqrt(self.max_lateral_acceleration / np.maximum(kappa_at, 1e-6))
        # never below what the car can reach braking comfortably from v0 (the QP stays feasible)
        return np.maximum(np.minimum(base, curve), np.minimum(reachable, base))

    def _stop_profile(self, start: PlanStart, s_upper: FloatArray) -> tuple[FloatArray, ...]:
        """Brake at the constant deceleration that stops the car before the first blocked station
        (at least 1 m/s^2, at most the vehicle's), then stand still."""
        tk = self._speed_t
        v0 = max(start.v, 0.0)
        room = float(np.min(s_upper)) - start.s
        need = v0 * v0 / (2 * max(room, 0.1)) if np.isfinite(room) else 1.0
        a = -min(max(need, 1.0), -self.vehicle.max_deceleration)
        t_stop = v0 / -a if a < 0 else 0.0
        tt = np.minimum(tk, t_stop)
        v = np.maximum(v0 + a * tt, 0.0)
        s_prof = start.s + v0 * tt + 0.5 * a * tt * tt
        acc = np.where(tk < t_stop, a, 0.0)
        return s_prof, v, acc

    def plan(
        self, t: float, start: PlanStart, lane: int, params: StyleParams, others: list[VehicleSnapshot], period: float
    ) -> Plan:
        fallback = ""
        if start.v < 0.0:  # numerical dust of a stop: the speed QP's v0 bound is v >= 0
            start = PlanStart(s=start.s, v=0.0, a=max(start.a, 0.0), l=start.l, dl=start.dl, ddl=start.ddl)
        found = self._path(start, lane, params, others, period)
        if found is None:
            fallback = "path"
            last = self._last_path
            if last is not None and last[0][0] <= start.s and last[0][-1] > start.s + 20.0:
                # Apollo's fallback: keep following the last good path (a path the car can drive),
                # held straight beyond its end
                keep = last[0] >= start.s
                path_s = np.asarray(last[0][keep], dtype=np.float64)
                path_l, path_dl, path_ddl = last[1][keep], last[2][keep], last[3][keep]
            else:  # none: straight ahead at the current offset
                n = round(self.path_length / PATH_DS) + 1
                rel = np.arange(n) * PATH_DS
                path_s = np.asarray(start.s + rel, dtype=np.float64)
                path_l, path_dl, path_ddl = np.full(n, start.l), np.zeros(n), np.zeros(n)
        else:
            path, ln = found
            center = self.road.lane_center(ln)
            path_s = np.asarray(start.s + path.s, dtype=np.float64)
            path_l, path_dl, path_ddl = path.l + center, path.dl, path.ddl
            self._last_path = (path_s, path_l, path_dl, path_ddl)
        s_upper, s_ref = self._st_bounds(start, path_s, path_l, path_dl, others)
        coarse = path_s[::CURVATURE_EVERY]
        kappa = np.asarray(
            np.interp(path_s, coarse, self.road.reference.curvatures(coarse)) + path_ddl / (1.0 + path_dl**2) ** 1.5,
            dtype=np.float64,
        )
        v_limit = self._v_limit(start, s_ref, path_s, kappa, params.a_min)
        problem = SpeedProblem(
            s0=start.s, v0=start.v, a0=start.a, v_cruise=self.cruise, v_limit=v_limit,
            s_lower=np.full(len(self._speed_t), start.s), s_upper=s_upper, s_ref=s_ref,
        )  # fmt: skip
        speed = self.speed_opt.plan(problem, params, shift=1)
        self.speed_time += speed.solve_time
        if not speed.ok:
            # Apollo re-solves with relaxed bounds: the vehicle's full deceleration
            speed = self.speed_opt.plan(problem, params.replace(a_min=self.vehicle.max_deceleration))
            self.speed_time += speed.solve_time
        if speed.ok:
            st, sv, sa = speed.s, speed.v, speed.a
        else:
            fallback = "speed" if not fallback else "path+speed"
            st, sv, sa = self._stop_profile(start, s_upper)
        if fallback:
            self.failures += 1
        return Plan(
            t0=t, t=self._speed_t, s=st, v=sv, a=sa, path_s=path_s, path_l=path_l, path_dl=path_dl,
            path_ddl=path_ddl, message=f"fallback: {fallback}" if fallback else "",
        )  # fmt: skip


def curvature(dl: float, ddl: float) -> float:
    """Curvature of a path y = l(s) on a straight reference line [1/m]."""
    return float(ddl / (1.0 + dl * dl) ** 1.5)


def heading(dl: float) -> float:
    return math.atan(dl)
