"""The planner's speed side (:class:`~lcpersona.sim.planner.Planner`): ST boundaries from the car's
footprint along the planned path, speed limits (road, curvature, friction, a blocked lane), the speed
QP with its relaxed re-solve, and the stopping / following fallback profile.

The path side and the cycle itself are in :mod:`lcpersona.sim.planner`; docs/simulation.md
describes the pipeline.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from lcpersona.params import StyleParams
from lcpersona.planning import SpeedOptimizer, SpeedProblem
from lcpersona.planning.qp import QPStatus
from lcpersona.planning.speed import SpeedPlan
from lcpersona.safety.rules import r79_critical_distance
from lcpersona.sim.merge import catch_up_weights
from lcpersona.sim.road import Road
from lcpersona.sim.traffic import VehicleSnapshot
from lcpersona.vehicle_params import VehicleParams

__all__ = ["PlanStart", "SpeedPlanning"]

FloatArray = npt.NDArray[np.float64]

FOLLOW_MIN_GAP = 5.0  # [m] hard gap to the car ahead (bumper to bumper)
#: Gap kept to a standing vehicle [m] (Apollo's max_stop_distance_obstacle): room to pull out around it.
STOP_GAP = 10.0
FOOTPRINT_POINTS = 7  # points on the car's centre line for the ST footprint check
COMFORT_DECELERATION = -2.0  # [m/s^2] the curvature limit never asks for more braking than this
COMFORT_JERK = -2.0  # [m/s^3] ... nor for braking harder faster than this (half the speed QP's jerk bound)
FOLLOW_HEADWAY = 1.0  # [s] time gap the reference keeps behind a car ahead
LATERAL_MARGIN = 0.3  # [m] extra lateral clearance for an ST overlap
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
CURVATURE_EVERY = 10  # evaluate the reference line's curvature every 10 knots (5 m), interpolate
#: Share of the friction limit mu g the planner may use for the combined longitudinal and lateral
#: acceleration [-]: room for the tyres' nonlinearity, the tracking error and the road's curvature.
FRICTION_SHARE = 0.8


@dataclass(frozen=True)
class PlanStart:
    """Planning start state: rear-axle station s [m], speed v, accel a; lateral (l, l', l'')."""

    s: float
    v: float
    a: float
    l: float
    dl: float
    ddl: float


class SpeedPlanning:
    """The speed side of :class:`~lcpersona.sim.planner.Planner` (a mixin: the attributes below are
    the planner's, set in its ``__init__``)."""

    road: Road
    vehicle: VehicleParams
    cruise: float
    speed_limit: float
    max_lateral_acceleration: float
    friction_limit: float
    safety: bool
    speed_opt: SpeedOptimizer
    front_offset: float
    center_offset: float
    speed_time: float
    #: the decider's merge speed (:attr:`lcpersona.sim.decider.Decision.merge_speed`) for this cycle
    merge_speed: float | None = None
    #: this cycle's speed plan catches up with the merge speed (:func:`lcpersona.sim.merge.catching_up`)
    catching_up: bool = False
    _speed_t: FloatArray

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
        # the station reference runs at the cruise speed (the merge speed while closing in on a gap)
        v_ref = min(self._own_cruise(), float(self.road.speed_limits(np.array([start.s]), self.speed_limit)[0]))
        s_ref = start.s + start.v * tk + 0.5 * (v_ref - start.v) * np.minimum(tk, 4.0) * tk / 4.0
        ahead = [o for o in others if o.s - o.length / 2 > start.s + self.front_offset]
        if ahead:
            # stations the car can reach in the horizon (every second knot: 1 m)
            reach = start.s + max(start.v, self.cruise) * tk[-1] + 20.0
            keep = path_s <= reach
            xs, ls, dls = path_s[keep][::2], path_l[keep][::2], path_dl[keep][::2]
            theta = np.arctan(dls)
            d = np.linspace(veh.rear_offset, veh.front_offset, FOOTPRINT_POINTS)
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

    def _own_cruise(self) -> float:
        """The car's own cruise speed, or the decider's merge speed below it while the car closes in
        on a gap to merge into (:mod:`lcpersona.sim.merge`) [m/s]."""
        return self.cruise if self.merge_speed is None else min(self.merge_speed, self.cruise)

    def _cruise_for(self, start: PlanStart, others: list[VehicleSnapshot]) -> float:
        """The cruise reference: the car's own, raised (up to the road's limit) towards a faster vehicle
        approaching from behind in its lane inside UN R79's critical distance (keep the gap)."""
        if self.merge_speed is not None:  # closing in on a gap to merge into (lcpersona.sim.merge)
            return self._own_cruise()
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
        if self.catching_up:
            params = catch_up_weights(params)  # catching up with the gap to merge into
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
