"""One planning cycle (10 Hz): both QPs from the style parameters, Apollo-style.

The path QP plans in the frame of the lane the decider chose (l = 0 at its centre) over
max(100 m, 8 s x cruise speed); the speed QP plans 7 s with ST boundaries from the vehicles ahead
whose lane the planned path occupies when the ego would reach them.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from lcpersona.params import StyleParams
from lcpersona.planning import PathOptimizer, PathPlan, PathProblem, SpeedOptimizer, SpeedProblem, lane_change_corridor
from lcpersona.planning.path import LateralWeightScaling, path_horizon
from lcpersona.planning.qp import QPStatus
from lcpersona.sim.merge import PULL_OUT_ROOM, catching_up, stop_room
from lcpersona.sim.road import Road
from lcpersona.sim.speed_planning import CURVATURE_EVERY, FRICTION_SHARE, STOP_GAP, PlanStart, SpeedPlanning
from lcpersona.sim.traffic import VehicleSnapshot
from lcpersona.vehicle_params import VehicleParams

__all__ = ["Plan", "PlanStart", "Planner"]

FloatArray = npt.NDArray[np.float64]

#: Floor of the speed that scales the path weights [m/s]: below it a pull-out from standstill would be
#: planned with near-zero lateral weights (a kink the car cannot follow without overshooting).
MIN_WEIGHT_SPEED = 5.0
PATH_BUFFER = 0.5  # [m] lateral and longitudinal clearance of a carved-out vehicle in the path bounds
#: Curvature speed limit: sqrt(a_lat_max / |kappa|) [m/s^2]. 4 m/s^2 is about 0.4 g, above every
#: paper preset's lane change (max 3.5 m/s^2), so on a straight road it only acts in tight manoeuvres.
MAX_LATERAL_ACCELERATION = 4.0
#: Lateral deceleration [m/s^2] assumed when the path corridor makes room for the car's lateral motion
#: to die out (an aborted lane change is still moving out when it turns back).
ABORT_LATERAL_ACCELERATION = 5.0
SPEED_GRID = 0.5  # [m/s] resolution of the speed the path weights are evaluated at
PATH_DS = 0.5  # [m] path knot spacing (Apollo's)
#: Lateral clearance [m] the car's body keeps from the road edge in the path bounds: a body turned by
#: the heading of a lane change (<= 0.1 rad) reaches past its centre's half width by about this much.
ROAD_EDGE_MARGIN = 0.25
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
#: The virtual stop wall at the end of an acceleration lane (:meth:`Planner._lane_end_wall`): its name
#: in the planner's view and its length along the road [m].
LANE_END = "lane end"
WALL_LENGTH = 1.0
#: The path weights an emergency swerve may use when the style's path cannot clear a blocking vehicle
#: (the sweep ranges' most dynamic end; docs/safety.md): safety overrides comfort.
EVASIVE_WEIGHTS = {"w_l": 4.0, "w_dl": 5.0, "w_ddl": 100.0, "w_dddl": 3000.0}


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
    i = bisect.bisect_left(x, q) - 1  # np.searchsorted's index, without its call overhead for one value
    w = (q - x[i]) / (x[i + 1] - x[i])
    return (
        float(a[i] + w * (a[i + 1] - a[i])),
        float(b[i] + w * (b[i + 1] - b[i])),
        float(c[i] + w * (c[i + 1] - c[i])),
    )


class Planner(SpeedPlanning):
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

    def _lane_end_wall(self, start: PlanStart, lane: int) -> VehicleSnapshot | None:
        """Apollo's virtual stop wall at the end of the lane the car is in (an acceleration lane): a
        standing obstacle there, so the speed plan stops before it when no change takes the car out
        and the path keeps clear of it; None on a through lane, and while the end is further than
        :func:`lcpersona.sim.merge.stop_room` (a style's gentle braking would otherwise start
        hundreds of metres early, and slow the car below the flow it has to merge into). While the
        car plans to stay in its lane (``lane``), the wall stands PULL_OUT_ROOM before the end, so
        that the car stops with room to pull out from rest; a change out of the lane, or a car that
        is already nearer the end than that wall's stopping room, sees it at the end."""
        current = self.road.lane_of(start.l)
        end = self.road.lane_end(current)
        if not math.isfinite(end):
            return None  # a through lane
        room = end - (start.s + self.front_offset)
        # the earlier wall while the car can still stop for it at its full deceleration (half the
        # pull-out room as slack, so that a car standing at it keeps it)
        slack = room - PULL_OUT_ROOM / 2 - STOP_GAP
        if lane == current and slack >= start.v * start.v / (2.0 * self.vehicle.max_deceleration):
            end -= PULL_OUT_ROOM
            room -= PULL_OUT_ROOM
        if room > stop_room(start.v):
            return None  # the end still beyond the room the car brakes in for it
        return VehicleSnapshot(
            name=LANE_END, s=end + WALL_LENGTH / 2, l=self.road.lane_center(current), v=0.0, length=WALL_LENGTH,
            width=self.road.lane_width - 0.2,
        )  # fmt: skip

    def _near_lane_end(self, start: PlanStart) -> bool:
        """Whether the car is where it would brake for the end of the lane it is in, had it to stay
        there (the stop wall PULL_OUT_ROOM before the end within :func:`~lcpersona.sim.merge.stop_room`),
        whichever lane it plans in: a change out of the lane started there is a pull-out, which the
        style's own speed weights drive (:func:`lcpersona.sim.merge.catching_up`)."""
        end = self.road.lane_end(self.road.lane_of(start.l))
        return math.isfinite(end) and end - (start.s + self.front_offset) - PULL_OUT_ROOM <= stop_room(start.v)

    @property
    def qp_setups(self) -> int:
        """OSQP workspaces the two optimizers have set up (one per QP shape; new weights set up none)."""
        return self.speed_opt.setups + self.path_opt.setups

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
            lo, hi = self._clip_to_road(lo, hi, l0, center, start.s)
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

    def _clip_to_road(
        self, lo: FloatArray, hi: FloatArray, l0: float, center: float, s0: float
    ) -> tuple[FloatArray, FloatArray]:
        """Path bounds inside the drivable road: the body's half width plus ROAD_EDGE_MARGIN inside the
        outer lane edges (at each knot's station: an acceleration lane ends) at every knot but the
        first (which holds the start). A car already past that line (a start pose off the lane) gets
        a straight ramp back over PATH_RAMP metres."""
        n = len(lo)
        edge_lo, edge_hi = self.road.edges_at(self._edge_stations(s0, n, PATH_DS, center))
        half = self.vehicle.width / 2 + ROAD_EDGE_MARGIN
        lo_road, hi_road = edge_lo - center + half, edge_hi - center - half
        narrow = lo_road > hi_road  # a road barely wider than the car: its centre line
        lo_road[narrow] = hi_road[narrow] = 0.5 * (lo_road[narrow] + hi_road[narrow])
        ramp = np.minimum(np.arange(n) * PATH_DS / PATH_RAMP, 1.0)
        floor = np.where(l0 < lo_road, l0 + (lo_road - l0) * ramp, lo_road)
        ceil = np.where(l0 > hi_road, l0 + (hi_road - l0) * ramp, hi_road)
        lo, hi = np.maximum(lo, floor), np.minimum(hi, ceil)
        lo[0], hi[0] = min(lo[0], l0), max(hi[0], l0)
        return lo, np.maximum(hi, lo)

    def _edge_stations(self, s0: float, n: int, ds: float, center: float) -> FloatArray:
        """The stations at which a path's knots meet the road edges; in a lane that ends (planned in its
        own frame, ``center``), none past its end: there the speed plan stops at the wall, and the path
        beyond it only continues the lane (a path that changes out of it meets the narrowed road)."""
        xs = s0 + self.center_offset + np.arange(n) * ds
        end = self.road.lane_end(self.road.lane_of(center))
        return np.minimum(xs, end - 1e-3) if math.isfinite(end) else xs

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
                path = self._keep_body_on_road(path, problem, params, center, start.s)
            if path.ok:
                return path, ln
        return None

    def _keep_body_on_road(
        self, path: PathPlan, problem: PathProblem, params: StyleParams, center: float, s0: float
    ) -> PathPlan:
        """Re-solve with tighter bounds where the body's corners (at the path's heading) would cross
        the road edge: the path QP bounds the rear axle's offset, the body turns with the heading.
        At most FOOTPRINT_PASSES re-solves; a path that still leaves the road is refused."""
        veh = self.vehicle
        edge_lo, edge_hi = self.road.edges_at(self._edge_stations(s0, problem.n, problem.ds, center))
        edge_lo, edge_hi = edge_lo - center + EDGE_TOLERANCE, edge_hi - center - EDGE_TOLERANCE
        d = np.array([veh.rear_offset, veh.front_offset])  # rear and front bumper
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

    def plan(
        self, t: float, start: PlanStart, lane: int, params: StyleParams, others: list[VehicleSnapshot],
        period: float, *, blocked: bool = False,
    ) -> Plan:  # fmt: skip
        """One cycle's plan in ``lane`` (``blocked``: the decider found the car's lane blocked by a
        slower vehicle and no admissible change, so the speed plan brakes for it in good time)."""
        fallback = ""
        if start.v < 0.0:  # numerical dust of a stop: the speed QP's v0 bound is v >= 0
            start = PlanStart(s=start.s, v=0.0, a=max(start.a, 0.0), l=start.l, dl=start.dl, ddl=start.ddl)
        wall = self._lane_end_wall(start, lane)
        if wall is not None:
            others = [*others, wall]
        self.catching_up = catching_up(self.merge_speed, start.v, braking_for_end=self._near_lane_end(start))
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


def curvature(dl: float, ddl: float) -> float:
    """Curvature of a path y = l(s) on a straight reference line [1/m]."""
    return float(ddl / (1.0 + dl * dl) ** 1.5)


def heading(dl: float) -> float:
    return math.atan(dl)
