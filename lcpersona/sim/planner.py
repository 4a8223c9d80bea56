"""One planning cycle (10 Hz): both QPs from the style parameters, Apollo-style.

The path QP plans in the frame of the lane the decider chose (l = 0 at its centre) over
max(100 m, 8 s x cruise speed); the speed QP plans 7 s with ST boundaries from the vehicles ahead
whose lane the planned path occupies when the ego would reach them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from lcpersona.params import StyleParams
from lcpersona.planning import PathOptimizer, PathPlan, PathProblem, SpeedOptimizer, SpeedProblem, lane_change_corridor
from lcpersona.planning.path import LateralWeightScaling, path_horizon
from lcpersona.planning.qp import QPStatus
from lcpersona.planning.speed import SpeedPlan
from lcpersona.safety.rules import r79_critical_distance
from lcpersona.sim.road import Road
from lcpersona.sim.traffic import VehicleSnapshot
from lcpersona.vehicle_params import VehicleParams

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
#: Lateral clearance [m] the car's body keeps from the road edge in the path bounds: a body turned by
#: the heading of a lane change (<= 0.1 rad) reaches past its centre's half width by about this much.
ROAD_EDGE_MARGIN = 0.25
#: Share of the friction limit mu g the planner may use for the combined longitudinal and lateral
#: acceleration [-]: room for the tyres' nonlinearity, the tracking error and the road's curvature.
FRICTION_SHARE = 0.8
#: How often a speed solve that ran out of iterations continues (each: max_iter more iterations).
SPEED_CONTINUATIONS = 2
#: Jerk [m/s^3] of the braking curve for a blocked lane (below the speed QP's bound of 4, so the curve
#: stays feasible for it).
YIELD_JERK = 3.0
#: Room [m/s] above that braking curve the speed limit leaves the QP.
YIELD_SLACK = 0.5
#: Jerk [m/s^3] of the fallback stop profile: Apollo's longitudinal jerk lower bound (the speed QP's).
FALLBACK_JERK = 4.0
#: Jerk [m/s^3] of the fallback when FALLBACK_JERK cannot stop the car in the room left (an emergency).
EMERGENCY_JERK = 15.0
#: Re-solves of the path QP with tightened bounds when the body's corners would cross the road edge.
FOOTPRINT_PASSES = 3
#: How close [m] to the road edge a body corner may come in a plan (the tracking error's room).
EDGE_TOLERANCE = 0.05
#: Length [m] over which a start outside the road-clipped bounds is brought back inside them.
PATH_RAMP = 20.0
#: Path reuse (Apollo's PathReuseDecider, lane follow only): the last solved path is driven on while
#: the car keeps its lane within REUSE_DEVIATION [m] (and REUSE_SLOPE in l') of it, the path stays
#: inside this cycle's corridor and friction bound, and at most REUSE_CYCLES cycles have passed since
#: it was solved (beyond its end it is held straight).
REUSE_DEVIATION = 0.05
REUSE_SLOPE = 0.01
REUSE_CYCLES = 10
#: The path weights an emergency swerve may use when the style's path cannot clear a blocking vehicle
#: (the sweep ranges' most dynamic end; docs/safety.md): safety overrides comfort.
EVASIVE_WEIGHTS = {"w_l": 4.0, "w_dl": 5.0, "w_ddl": 100.0, "w_dddl": 3000.0}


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
        friction_limit: float = math.inf,
        safety: bool = True,
        reuse_path: bool = False,
    ) -> None:
        self.road = road
        self.vehicle = vehicle
        self.cruise = cruise_speed
        self.speed_limit = speed_limit
        self.weight_scaling = weight_scaling
        self.max_lateral_acceleration = max_lateral_acceleration
        #: mu g [m/s^2] the plans keep FRICTION_SHARE of (inf: no friction-circle bounds)
        self.friction_limit = friction_limit
        #: the safety envelope: road-clipped path bounds, friction bounds, braking for a blocked lane,
        #: vehicles approaching from behind, the evasive override and a jerk-limited fallback (False:
        #: the planner as before the envelope, kept for side-by-side measurements)
        self.safety = safety
        #: Apollo's path reuse in lane follow (see REUSE_CYCLES): fewer path QPs, the same paths
        #: while nothing around the car changes them
        self.reuse_path = reuse_path
        self.reused = 0  # cycles that drove on the last solved path
        self._since_solve = 0  # cycles since the last path solve
        self._reusable = False  # the last path was solved in lane follow
        self.path_length = path_horizon(cruise_speed)
        self.speed_opt = SpeedOptimizer()
        self.path_opt = PathOptimizer()
        self.front_offset = vehicle.front_offset  # rear axle -> front bumper [m]
        self.center_offset = vehicle.center_offset  # rear axle -> body centre [m]
        self._last_lane: int | None = None
        self._last_path: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None
        # knot times of the speed QP (Apollo's 0.1 s over 7 s, SpeedProblem's defaults)
        self._speed_t = SpeedProblem(s0=0.0, v0=0.0, v_cruise=cruise_speed).t
        self.speed_time = 0.0
        self.path_time = 0.0
        self.failures = 0  # cycles in which a QP failed and a fallback was used
        self.overrides = 0  # cycles in which the evasive path replaced the style's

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
        if self.safety:
            lo, hi = self._clip_to_road(lo, hi, l0, center)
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

    def _clip_to_road(self, lo: FloatArray, hi: FloatArray, l0: float, center: float) -> tuple[FloatArray, FloatArray]:
        """Path bounds inside the drivable road: the body's half width plus ROAD_EDGE_MARGIN inside the
        outer lane edges at every knot but the first (which holds the start). A car already past that
        line (a start pose off the lane) gets a straight ramp back over PATH_RAMP metres."""
        edge_lo, edge_hi = self.road.edges
        half = self.vehicle.width / 2 + ROAD_EDGE_MARGIN
        lo_road, hi_road = edge_lo - center + half, edge_hi - center - half
        if lo_road > hi_road:  # a road barely wider than the car: its centre line
            lo_road = hi_road = 0.5 * (lo_road + hi_road)
        n = len(lo)
        ramp = np.minimum(np.arange(n) * PATH_DS / PATH_RAMP, 1.0)
        floor = np.where(l0 < lo_road, l0 + (lo_road - l0) * ramp, lo_road)
        ceil = np.where(l0 > hi_road, l0 + (hi_road - l0) * ramp, hi_road)
        lo, hi = np.maximum(lo, floor), np.minimum(hi, ceil)
        lo[0], hi[0] = min(lo[0], l0), max(hi[0], l0)
        return lo, np.maximum(hi, lo)

    def _ddl_bound(self, start: PlanStart) -> float | None:
        """|l''| bound from the friction circle: FRICTION_SHARE mu g / v^2, less the road's own
        largest curvature over the horizon (None without a friction limit); never below the start's."""
        if not math.isfinite(self.friction_limit):
            return None
        v = max(start.v, MIN_WEIGHT_SPEED)
        bound = FRICTION_SHARE * self.friction_limit / (v * v)
        stations = start.s + np.arange(0.0, self.path_length + 1.0, 10.0 * CURVATURE_EVERY * PATH_DS)
        road_kappa = float(np.max(np.abs(self.road.reference.curvatures(stations))))
        bound = max(bound - road_kappa, 0.5 * bound)
        return max(bound, abs(start.ddl) + 1e-4)

    def _path(
        self, start: PlanStart, lane: int, params: StyleParams, others: list[VehicleSnapshot], period: float
    ) -> tuple[PathPlan, int] | None:
        """The first path that solves: carved corridor in ``lane``, uncarved, then the current lane."""
        shift = round(max(start.v, 0.0) * period * (self._since_solve + 1) / PATH_DS)
        weight_speed = max(round(start.v / SPEED_GRID) * SPEED_GRID, MIN_WEIGHT_SPEED)
        current = self.road.lane_of(start.l)
        attempts = [(lane, True), (lane, False)] + ([(current, False)] if current != lane else [])
        ddl_bound = self._ddl_bound(start) if self.safety else None
        for k, (ln, carve) in enumerate(attempts):
            center = self.road.lane_center(ln)
            lo, hi = self._corridor(ln, start, params, others, carve)
            # a new frame (another lane) moves the warm start into it
            l_offset = 0.0 if self._last_lane is None else self.road.lane_center(self._last_lane) - center
            self._last_lane = ln
            problem = PathProblem(
                l0=start.l - center, dl0=start.dl, ddl0=start.ddl, speed=weight_speed, length=self.path_length,
                ds=PATH_DS, l_lower=lo, l_upper=hi, vehicle=self.vehicle, weight_scaling=self.weight_scaling,
                ddl_bound=ddl_bound,
            )  # fmt: skip
            path = self.path_opt.plan(
                problem,
                params,
                shift=shift if k == 0 else 0,
                l_offset=l_offset,
            )  # fmt: skip
            self.path_time += path.solve_time
            if path.ok and self.safety:
                path = self._keep_body_on_road(path, problem, params, center)
            if path.ok:
                return path, ln
        return None

    def _keep_body_on_road(self, path: PathPlan, problem: PathProblem, params: StyleParams, center: float) -> PathPlan:
        """Re-solve with tighter bounds where the body's corners (at the path's heading) would cross
        the road edge: the path QP bounds the rear axle's offset, the body turns with the heading.
        At most FOOTPRINT_PASSES re-solves; a path that still leaves the road is refused."""
        veh = self.vehicle
        edge_lo, edge_hi = self.road.edges
        edge_lo, edge_hi = edge_lo - center + EDGE_TOLERANCE, edge_hi - center - EDGE_TOLERANCE
        d = np.array([veh.center_offset - veh.length / 2, veh.front_offset])  # rear and front bumper
        lo = np.broadcast_to(np.asarray(problem.l_lower, dtype=float), (problem.n,)).copy()
        hi = np.broadcast_to(np.asarray(problem.l_upper, dtype=float), (problem.n,)).copy()
        for attempt in range(FOOTPRINT_PASSES + 1):
            theta = np.arctan(path.dl)
            side = veh.width / 2 * np.cos(theta)
            reach = path.l[:, None] + d[None, :] * np.sin(theta)[:, None]
            over = np.maximum(reach.max(axis=1) + side - edge_hi, 0.0)
            under = np.maximum(edge_lo - (reach.min(axis=1) - side), 0.0)
            over[0] = under[0] = 0.0  # the start is where it is
            if not (over.any() or under.any()):
                return path
            if attempt == FOOTPRINT_PASSES:
                break
            # tighten a body length around each violation (a single knot only moves it next door)
            width = round(veh.length / problem.ds)
            over, under = _dilate(over, width), _dilate(under, width)
            over[0] = under[0] = 0.0
            hi = np.maximum(hi - np.where(over > 0, over + 0.05, 0.0), lo)
            lo = np.minimum(lo + np.where(under > 0, under + 0.05, 0.0), hi)
            problem = dataclasses.replace(problem, l_lower=lo, l_upper=hi)
            path = self.path_opt.plan(problem, params)
            self.path_time += path.solve_time
            if not path.ok:
                return path
        return PathPlan(
            status=QPStatus.INVALID_BOUNDS, s=path.s, l=path.l, dl=path.dl, ddl=path.ddl, dddl=path.dddl,
            cost=path.cost, iterations=path.iterations, solve_time=0.0, message="the body leaves the road",
        )  # fmt: skip

    # ----------------------------------------------------------------- speed
    def _st_bounds(
        self, start: PlanStart, path_s: FloatArray, path_l: FloatArray, path_dl: FloatArray,
        others: list[VehicleSnapshot],
    ) -> tuple[FloatArray, FloatArray]:  # fmt: skip
        """(s_upper, s_ref) per speed knot from the car's footprint along the path.

        The body is FOOTPRINT_POINTS points on its centre line, rear bumper to front bumper, each
        W/2 wide, placed along the path with the path's heading; a path station is blocked at time t
        when one of them is inside a vehicle's box (constant-speed prediction; a braking vehicle
        keeps its deceleration until it stands, :func:`_predicted_s`) widened by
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
            so = _predicted_s(o, tk)  # (T,)
            # (T, stations, points): a body point inside the vehicle's box at time t
            blocked = (lat & (np.abs(ps[None, :, :] - so[:, None, None]) < o.length / 2)).any(axis=2)
            bounds.append((np.where(blocked.any(axis=1), xs[np.argmax(blocked, axis=1)], np.inf), o.v))
        if keeping:
            ol = np.array([o.l for o in keeping])
            half_w = veh.width / 2 + np.array([o.width for o in keeping]) / 2 + LATERAL_MARGIN
            half_len = np.array([o.length for o in keeping]) / 2
            so_all = np.array([_predicted_s(o, tk) for o in keeping])  # (V, T)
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
        return np.asarray(np.maximum(v, 0.0), dtype=np.float64)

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
        """The fallback: brake to a stop before the first blocked station (at least 1 m/s^2, at most
        the vehicle's deceleration), then stand still.

        With the safety envelope the deceleration builds up from the current acceleration at
        FALLBACK_JERK (EMERGENCY_JERK when that cannot keep the car behind the blocked stations) and
        is the smallest constant plateau whose profile stays behind ``s_upper`` at every knot (a
        moving vehicle ahead leaves more room later than now); without it, it is a step."""
        tk = self._speed_t
        v0 = max(start.v, 0.0)
        room = float(np.min(s_upper)) - start.s
        a_max = -self.vehicle.max_deceleration
        if not self.safety:
            need = v0 * v0 / (2 * max(room, 0.1)) if np.isfinite(room) else 1.0
            a = -min(max(need, 1.0), a_max)
            t_stop = v0 / -a if a < 0 else 0.0
            tt = np.minimum(tk, t_stop)
            v = np.maximum(v0 + a * tt, 0.0)
            s_prof = start.s + v0 * tt + 0.5 * a * tt * tt
            return s_prof, v, np.where(tk < t_stop, a, 0.0)
        a0 = min(max(start.a, -a_max), self.vehicle.max_acceleration)
        if not np.isfinite(room):
            return _jerk_limited_stop(start.s, v0, a0, 1.0, FALLBACK_JERK, tk)
        limit = np.asarray(s_upper, dtype=np.float64) + 1e-6

        def fits(plateau: float, jerk: float) -> bool:
            return bool(np.all(_jerk_limited_stop(start.s, v0, a0, plateau, jerk, tk)[0] <= limit))

        jerk = FALLBACK_JERK if fits(a_max, FALLBACK_JERK) else EMERGENCY_JERK
        plateau = a_max
        if fits(1.0, jerk):
            plateau = 1.0
        elif fits(a_max, jerk):
            lo, hi = 1.0, a_max  # the smallest plateau that stays behind the bound (bisection)
            for _ in range(20):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if fits(mid, jerk) else (mid, hi)
            plateau = hi
        return _jerk_limited_stop(start.s, v0, a0, plateau, jerk, tk)

    def _yield_limit(self, start: PlanStart, lane: int, others: list[VehicleSnapshot]) -> FloatArray:
        """Per speed knot: a steady approach to every slower vehicle ahead in ``lane``: the speed falls
        from v0 at the constant deceleration that brings it down to the vehicle's speed (a stop behind a
        standing one) at the speed plan's gap, and no lower than that speed (inf where nothing is
        ahead). Replanned every cycle, the deceleration stays what it was when the car started braking."""
        tk = self._speed_t
        lo, hi = self.road.lane_bounds(lane)
        limit = np.full(len(tk), np.inf)
        v0 = max(start.v, 0.0)
        front = start.s + self.front_offset
        for o in others:
            if not (lo <= o.l < hi) or o.s <= start.s + self.center_offset or o.v >= min(v0, self.cruise) - 0.1:
                continue
            gap = STOP_GAP if o.v < 0.5 else FOLLOW_MIN_GAP + FOLLOW_HEADWAY * o.v
            room = o.s - o.length / 2 - gap - front
            # the relative motion (the vehicle keeps its speed): the plateau deceleration whose braking
            # curve (jerk-limited in and out) closes the speed difference in the room left
            decel = _plateau_for(v0 - o.v, start.a, room, -self.vehicle.max_deceleration)
            limit = np.minimum(limit, _braking_speeds(v0, start.a, decel, tk, o.v))
        return limit

    def _cruise_for(self, start: PlanStart, others: list[VehicleSnapshot]) -> float:
        """The cruise reference: the car's own, raised (up to the road's limit) towards a faster vehicle
        approaching from behind in its lane inside UN R79's critical distance (keep the gap)."""
        if not self.safety:
            return self.cruise
        lo, hi = self.road.lane_bounds(self.road.lane_of(start.l))
        ego_s = start.s + self.center_offset
        limit = float(self.road.speed_limits(np.array([start.s]), self.speed_limit)[0])
        cruise = self.cruise
        for o in others:
            if lo <= o.l < hi and o.s < ego_s and o.v > start.v:
                gap = ego_s - o.s - (o.length + self.vehicle.length) / 2
                if gap < r79_critical_distance(o.v, start.v):
                    cruise = max(cruise, min(o.v, limit))
        return cruise

    def _friction_floor(
        self, start: PlanStart, s_ref: FloatArray, path_s: FloatArray, kappa: FloatArray, v_limit: FloatArray,
        a_min: float,
    ) -> FloatArray:  # fmt: skip
        """Per speed knot: the hardest braking the friction circle leaves beside the lateral
        acceleration v^2 kappa of the plan (FRICTION_SHARE of mu g, with v the current speed capped by
        the knot's limit). It only trims braking beyond the style's own a_min (an emergency): the
        style's braking is always allowed, so the bound never makes a plan infeasible that was not."""
        budget = FRICTION_SHARE * self.friction_limit
        v = np.minimum(max(start.v, 0.0), v_limit)
        a_y = v * v * np.abs(np.interp(s_ref, path_s, kappa))
        room = np.sqrt(np.maximum(budget * budget - a_y * a_y, 0.0))
        floor = np.minimum(-room, a_min)
        floor[0] = min(floor[0], start.a)
        return np.asarray(floor, dtype=np.float64)

    def _speed_plan(
        self, start: PlanStart, lane: int, params: StyleParams, others: list[VehicleSnapshot], blocked: bool,
        path_s: FloatArray, path_l: FloatArray, path_dl: FloatArray, path_ddl: FloatArray,
    ) -> tuple[SpeedPlan, FloatArray]:  # fmt: skip
        """The speed problem along a path and its solve with the style (then, on failure, with the
        vehicle's full deceleration, Apollo's relaxed re-solve). Returns (plan, s_upper)."""
        s_upper, s_ref = self._st_bounds(start, path_s, path_l, path_dl, others)
        coarse = path_s[::CURVATURE_EVERY]
        kappa = np.asarray(
            np.interp(path_s, coarse, self.road.reference.curvatures(coarse)) + path_ddl / (1.0 + path_dl**2) ** 1.5,
            dtype=np.float64,
        )
        v_limit = self._v_limit(start, s_ref, path_s, kappa, params.a_min)
        a_lower = v_ref = None
        cruise = self._cruise_for(start, others)
        if self.safety:
            if blocked:
                # a jerk-limited braking curve from the current acceleration as the reference, and with
                # YIELD_SLACK of room as a limit, so that the QP is never pinned to it (the ST boundary
                # holds the stop itself)
                curve = self._yield_limit(start, lane, others)
                v_ref = np.minimum(np.minimum(curve, cruise), v_limit)
                v_limit = np.minimum(v_limit, curve + YIELD_SLACK)
                if np.isfinite(curve).all():  # the station reference follows the curve too
                    dt = np.diff(self._speed_t)
                    along = start.s + np.concatenate([[0.0], np.cumsum(0.5 * (v_ref[1:] + v_ref[:-1]) * dt)])
                    s_ref = np.minimum(s_ref, along)
            if math.isfinite(self.friction_limit):
                a_lower = self._friction_floor(
                    start, s_ref, path_s, kappa, np.broadcast_to(v_limit, s_ref.shape), params.a_min
                )
        problem = SpeedProblem(
            s0=start.s, v0=start.v, a0=start.a, v_cruise=cruise, v_limit=v_limit, v_ref=v_ref,
            s_lower=np.full(len(self._speed_t), start.s), s_upper=s_upper, s_ref=s_ref, a_lower=a_lower,
        )  # fmt: skip
        speed = self._solve_speed(problem, params, shift=1)
        if not speed.ok:
            # Apollo re-solves with relaxed bounds: the vehicle's full deceleration
            # (warm-started from the last good plan, not from the failed iterate)
            relaxed = params.replace(a_min=self.vehicle.max_deceleration)
            speed = self._solve_speed(problem, relaxed, shift=1 if self.safety else 0)
        return speed, s_upper

    def _solve_speed(self, problem: SpeedProblem, params: StyleParams, *, shift: int) -> SpeedPlan:
        """One speed solve; with the safety envelope, a solve that ran out of iterations (not an
        infeasible one) continues from where it stopped, up to SPEED_CONTINUATIONS times."""
        speed = self.speed_opt.plan(problem, params, shift=shift)
        self.speed_time += speed.solve_time
        tries = 0
        while self.safety and speed.status is QPStatus.MAX_ITER_REACHED and tries < SPEED_CONTINUATIONS:
            speed = self.speed_opt.plan(problem, params)  # OSQP goes on from its last iterate
            self.speed_time += speed.solve_time
            tries += 1
        return speed

    def plan(
        self, t: float, start: PlanStart, lane: int, params: StyleParams, others: list[VehicleSnapshot],
        period: float, *, blocked: bool = False,
    ) -> Plan:  # fmt: skip
        """One cycle's plan in ``lane`` (``blocked``: the decider found the car's lane blocked by a
        slower vehicle and no admissible change, so the speed plan brakes for it in good time)."""
        fallback = ""
        if start.v < 0.0:  # numerical dust of a stop: the speed QP's v0 bound is v >= 0
            start = PlanStart(s=start.s, v=0.0, a=max(start.a, 0.0), l=start.l, dl=start.dl, ddl=start.ddl)
        reused = self._reuse(start, lane, params, others) if self.reuse_path else None
        found = None if reused is not None else self._path(start, lane, params, others, period)
        if reused is not None:
            path_s, path_l, path_dl, path_ddl = reused
            self.reused += 1
            self._since_solve += 1
        elif found is None:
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
            path_s, path_l, path_dl, path_ddl = self._absolute(start, path, ln)
        if found is not None:
            self._since_solve = 0
            self._reusable = found[1] == lane == self.road.lane_of(start.l)
        elif reused is None:
            self._reusable = False
        speed, s_upper = self._speed_plan(start, lane, params, others, blocked, path_s, path_l, path_dl, path_ddl)
        override = ""
        if not speed.ok and self.safety and self.road.lane_of(start.l) != lane:
            # braking alone cannot keep the gap: an evasive path (safety overrides comfort)
            evasive = params.replace(**EVASIVE_WEIGHTS)
            found_e = self._path(start, lane, evasive, others, period)
            if found_e is not None:
                e_path = self._absolute(start, found_e[0], found_e[1])
                e_speed, e_upper = self._speed_plan(start, lane, params, others, blocked, *e_path)
                if e_speed.ok:
                    self._reusable = False
                    path_s, path_l, path_dl, path_ddl = e_path
                    speed, s_upper = e_speed, e_upper
                    override = "evasive path"
                    self.overrides += 1
        if found is not None or override:
            self._last_path = (path_s, path_l, path_dl, path_ddl)
        if speed.ok:
            st, sv, sa = speed.s, speed.v, speed.a
        else:
            fallback = "speed" if not fallback else "path+speed"
            st, sv, sa = self._stop_profile(start, s_upper)
        if fallback:
            self.failures += 1
        message = f"fallback: {fallback}" if fallback else (f"override: {override}" if override else "")
        return Plan(
            t0=t, t=self._speed_t, s=st, v=sv, a=sa, path_s=path_s, path_l=path_l, path_dl=path_dl,
            path_ddl=path_ddl, message=message,
        )  # fmt: skip

    def _reuse(
        self, start: PlanStart, lane: int, params: StyleParams, others: list[VehicleSnapshot]
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None:
        """The last solved path from the car's station on, if it may be driven on this cycle
        (REUSE_CYCLES; Apollo's path reuse in lane follow), else None: the path QP is solved."""
        last = self._last_path
        if last is None or not self._reusable or self._since_solve >= REUSE_CYCLES or self._last_lane != lane:
            return None
        if self.road.lane_of(start.l) != lane:
            return None
        ps, pl, pdl, pddl = last
        n = round(self.path_length / PATH_DS) + 1
        if not ps[0] <= start.s < ps[-1] - 0.5 * self.path_length:
            return None
        s_new = start.s + np.arange(n) * PATH_DS
        k = min(int((start.s - ps[0]) / PATH_DS), len(ps) - 2)
        if abs(start.l - pl[k]) > REUSE_DEVIATION or abs(start.dl - pdl[k]) > REUSE_SLOPE:
            return None
        l_new = np.interp(s_new, ps, pl)  # held at its end beyond it
        inside = s_new <= ps[-1]
        dl_new = np.where(inside, np.interp(s_new, ps, pdl), 0.0)
        ddl_new = np.where(inside, np.interp(s_new, ps, pddl), 0.0)
        center = self.road.lane_center(lane)
        lo, hi = self._corridor(lane, start, params, others, carve=True)
        rel = l_new - center
        if np.any(rel[1:] < lo[1:] - 1e-9) or np.any(rel[1:] > hi[1:] + 1e-9):
            return None  # something moved into the corridor: plan anew
        bound = self._ddl_bound(start) if self.safety else None
        if bound is not None and float(np.max(np.abs(ddl_new[1:]))) > bound:
            return None
        return np.asarray(s_new, dtype=np.float64), l_new, dl_new, ddl_new

    def _absolute(
        self, start: PlanStart, path: PathPlan, lane: int
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """A solved path in absolute (road-frame) stations and offsets."""
        center = self.road.lane_center(lane)
        return np.asarray(start.s + path.s, dtype=np.float64), path.l + center, path.dl, path.ddl


def _dilate(x: FloatArray, width: int) -> FloatArray:
    """Running maximum of ``x`` over +-``width`` samples."""
    if width <= 0 or not x.any():
        return x
    padded = np.concatenate([np.zeros(width), x, np.zeros(width)])
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * width + 1)
    return np.asarray(windows.max(axis=1), dtype=np.float64)


def _braking_speeds(v0: float, a0: float, decel: float, tk: FloatArray, v_end: float = 0.0) -> FloatArray:
    """Speeds [m/s] at the knot times ``tk`` of a car at v0 braking down to ``v_end``: its acceleration
    moves from a0 to -``decel`` at YIELD_JERK (down) or half of it (up), and eases off to 0 at half of
    it in time to arrive at v_end with no braking left. The speed QP (jerk bounds -4 / +2 m/s^3) can
    follow the curve, so a speed limit on it keeps the QP feasible."""
    up, down = 0.5 * YIELD_JERK, YIELD_JERK
    v, a = v0, a0
    out = np.empty(len(tk))
    out[0] = v0
    for k in range(1, len(tk)):
        dt = float(tk[k] - tk[k - 1])
        # speed the easing-off still takes from here: a^2 / (2 up) (a < 0)
        if a < 0.0 and v - v_end <= a * a / (2.0 * up):
            a_next = min(a + up * dt, 0.0)
        elif a > -decel:
            a_next = max(a - down * dt, -decel)
        else:
            a_next = min(a + up * dt, -decel)
        v = max(v + 0.5 * (a + a_next) * dt, v_end if v > v_end else v)
        a = a_next
        out[k] = v
    return np.asarray(np.maximum(out, 0.0), dtype=np.float64)


def _braking_distance(dv: float, a0: float, decel: float) -> float:
    """Distance [m] that :func:`_braking_speeds` takes to lose ``dv`` [m/s] from acceleration a0 with
    the plateau ``decel``: the ramp to the plateau, the plateau, the easing-off (closed form)."""
    up, down = 0.5 * YIELD_JERK, YIELD_JERK
    j1 = -down if a0 > -decel else up
    t1 = abs(-decel - a0) / (down if j1 < 0 else up)
    dv1 = dv + a0 * t1 + 0.5 * j1 * t1 * t1  # what is left after the ramp
    d1 = dv * t1 + 0.5 * a0 * t1 * t1 + j1 * t1**3 / 6.0
    tau = decel / up
    dv3 = decel * decel / (2.0 * up)  # the easing-off loses this much
    if dv1 <= dv3:  # no plateau: ramp straight into the easing-off (approximately)
        return max(d1, 0.0) + max(dv1, 0.0) * tau / 3.0
    d2 = (dv1 * dv1 - dv3 * dv3) / (2.0 * decel)
    return d1 + d2 + dv3 * tau - decel * tau * tau / 3.0


def _plateau_for(dv: float, a0: float, room: float, most: float) -> float:
    """The smallest plateau deceleration in [0.05, ``most``] [m/s^2] whose braking curve loses ``dv``
    within ``room`` [m] (``most`` when none does)."""
    if dv <= 0.0:
        return 0.05
    if room <= 0.0 or _braking_distance(dv, a0, most) > room:
        return most
    lo, hi = 0.05, most
    if _braking_distance(dv, a0, lo) <= room:
        return lo
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _braking_distance(dv, a0, mid) <= room else (mid, hi)
    return hi


def _predicted_s(o: VehicleSnapshot, tk: FloatArray) -> FloatArray:
    """Stations of a vehicle at the knot times: its speed kept, or, when it brakes, its deceleration
    kept until it stands (a hard-braking leader is seen a cycle earlier than by its speed alone; an
    accelerating one is not extrapolated, the conservative side)."""
    if o.a >= 0.0 or o.v <= 0.0:
        return np.asarray(o.s + o.v * tk, dtype=np.float64)
    t = np.minimum(tk, o.v / -o.a)
    return np.asarray(o.s + o.v * t + 0.5 * o.a * t * t, dtype=np.float64)


def _jerk_limited_stop(
    s0: float, v0: float, a0: float, decel: float, jerk: float, tk: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(s, v, a) at the knot times ``tk`` of a stop whose deceleration ramps from the current a0 to
    ``decel`` at ``jerk`` and holds until standstill (then 0), integrated exactly per 1 ms."""
    dt = 1e-3
    n = round(float(tk[-1]) / dt) + 1
    t = np.arange(n) * dt
    a = np.maximum(a0 - jerk * t, -decel)
    v = v0 + np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * dt)])
    stopped = v <= 0.0
    if stopped.any():
        k = int(np.argmax(stopped))
        v[k:], a[k:] = 0.0, 0.0
    s = s0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)])
    idx = np.minimum(np.round(tk / dt).astype(int), n - 1)
    return s[idx], v[idx], a[idx]


def curvature(dl: float, ddl: float) -> float:
    """Curvature of a path y = l(s) on a straight reference line [1/m]."""
    return float(ddl / (1.0 + dl * dl) ** 1.5)


def heading(dl: float) -> float:
    return math.atan(dl)
