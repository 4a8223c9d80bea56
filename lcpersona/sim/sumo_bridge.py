"""Co-simulation with Eclipse SUMO: stochastic, reactive traffic around lcpersona's ego.

SUMO runs in-process through libsumo (one simulation per process at a time: parallel drives run in
separate processes). Every SUMO step (0.1 s, the planning period) the ego's pose from lcpersona's
vehicle model is written into SUMO (``moveToXY``), so SUMO's drivers see it and react (IDM car
following, SUMO's LC2013 lane changes), and the vehicles around the ego are read back, projected
onto the road's Frenet frame, and handed to the decider and planner. Collisions are checked on the
footprints (oriented boxes) of the ego and every vehicle near it, not left to SUMO's own check.

The demand, SUMO's configuration and its log are in :mod:`lcpersona.sim.sumo_process`.

**Perception** places vehicles by SUMO's lanes (:attr:`Route.lane_index`, :attr:`Route.off_route`),
with their footprint's extent along and across the road; while the ego indicates a change, or its
body reaches over a lane line, its shadow stands in the other lane (:meth:`SumoTraffic._place_shadow`),
so SUMO's drivers there react as to a lane-changing SUMO vehicle.
"""

from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from lcpersona.errors import TrafficError
from lcpersona.safety.geometry import body_center, box_corners, boxes_overlap
from lcpersona.sim.road import PolylineLine
from lcpersona.sim.sumo_net import Route
from lcpersona.sim.sumo_process import (
    SUMO_STEP,
    SumoProcess,
    TrafficDemand,
    first_line,
)
from lcpersona.sim.traffic import MIN_DL, PERCEPTION_BEHIND, PERCEPTION_RADIUS, EgoPose, VehicleSnapshot
from lcpersona.vehicle_params import VehicleParams

__all__ = ["EGO_ID", "REFERENCE_ID", "ReferenceDrive", "SafetyLog", "SumoTraffic"]

FloatArray = npt.NDArray[np.float64]
EGO_ID = "ego"
REFERENCE_ID = "reference"  # SUMO's own car driving the ego's route (SumoTraffic.drive_reference)
SHADOW_ID = "ego.shadow"  # the ego's shadow in the lane its body reaches into (see SumoTraffic._place_shadow)
NO_LANE = -99  # SafetyLog's lane of no vehicle
SHADOW_OVERLAP = 0.1  # [m] the ego's body reaches this far over a lane line before its shadow appears
#: a drive whose ego averages less than STALL_SPEED over STALL_TIME of simulated time has stalled
#: (a dead jam, or a route it cannot drive): it stops with an error instead of running on to the
#: drive's maximum duration (at 100 Hz, 1800 s of standing is 15 minutes of wall time)
STALL_TIME = 300.0  # [s]
STALL_SPEED = 0.5  # [m/s]
LATERAL_REACH = 8.0  # [m] beyond the road edges a vehicle is on another road
COLLISION_CHECK = 25.0  # [m] centre distance under which the footprints are checked
MAX_DL = 3.0  # [m/s] cap of an estimated lateral speed (a jump is a lane reassignment, not motion)
OFF_ROUTE_CLEARANCE = 0.3  # [m] a ramp vehicle's side is at least this far right of the road's edge
START_MIN_CLEARANCE = 10.0  # [m] the least room ahead and behind the ego where it starts
#: An ego starting on an acceleration lane starts at least this far before its end [m].
ENTRY_ROOM = 150.0
OFF_ROUTE_HEADING = math.radians(30.0)  # an off-route vehicle heading further from the road's is on a crossing road
DL_SMOOTHING = 0.5  # weight of the newest difference in the lateral-speed estimate
#: Cooperation (SumoTraffic.yield_to): a driver asked to let the ego in slows at this rate [m/s^2]
#: (gentle: a third of R157's 3 m/s^2), in ramps of YIELD_RAMP [s] renewed while the ego asks, to
#: YIELD_UNDERCUT [m/s] below the slower of its own speed when first asked and the ego's (so that the
#: gap opens, also in front of a driver that the faster ego is about to pass: it eases off) ...
YIELD_DECEL = 1.0
YIELD_RAMP = 1.0
YIELD_UNDERCUT = 2.0
#: ... and to no less than this share of its speed when first asked (nobody stops for a car that
#: waits behind a broken-down one).
YIELD_FLOOR = 0.6


@dataclass(frozen=True)
class ReferenceDrive:
    """SUMO's own car on the ego's route and traffic: lane changes between through lanes, distance
    [m] and time [s] from its start (``start_s``, the ego's start station) to the route's end."""

    lane_changes: int
    distance: float
    travel_time: float
    start_s: float

    @property
    def changes_per_km(self) -> float:
        return self.lane_changes / (self.distance / 1000.0) if self.distance > 0 else math.nan


@dataclass
class SafetyLog:
    """Per SUMO step: time [s] (from the ego's start), gap to the vehicle ahead [m] (bumper to
    bumper, inf: none), time to collision [s] (inf: not closing), time headway [s]; the vehicle
    right behind the ego (footprints overlapping laterally): its acceleration [m/s^2] (nan: none),
    id ("": none), lane (NO_LANE: none), gap [m] and speed [m/s]; the lane of the ego's shadow
    (NO_LANE: none) and the vehicle right behind the shadow in it: its acceleration, id, gap and
    speed; the ego's speed."""

    t: list[float] = field(default_factory=list)
    gap: list[float] = field(default_factory=list)
    ttc: list[float] = field(default_factory=list)
    thw: list[float] = field(default_factory=list)
    follower_accel: list[float] = field(default_factory=list)
    follower: list[str] = field(default_factory=list)
    follower_lane: list[int] = field(default_factory=list)
    follower_gap: list[float] = field(default_factory=list)
    follower_v: list[float] = field(default_factory=list)
    shadow_lane: list[int] = field(default_factory=list)
    shadow_follower_accel: list[float] = field(default_factory=list)
    shadow_follower: list[str] = field(default_factory=list)
    shadow_follower_gap: list[float] = field(default_factory=list)
    shadow_follower_v: list[float] = field(default_factory=list)
    ego_v: list[float] = field(default_factory=list)

    def arrays(self) -> dict[str, FloatArray]:
        keys = (
            *("t", "gap", "ttc", "thw", "follower_accel", "follower_lane", "follower_gap", "follower_v"),
            *("shadow_lane", "shadow_follower_accel", "shadow_follower_gap", "shadow_follower_v", "ego_v"),
        )
        return {k: np.asarray(getattr(self, k), dtype=np.float64) for k in keys}


class SumoTraffic(SumoProcess):
    """SUMO's vehicles as lcpersona's :class:`~lcpersona.sim.traffic.TrafficModel`.

    Use: ``start()`` (fills the road, warms up, finds a free place for the ego and returns its
    station), hand the object to :func:`~lcpersona.sim.simulation.simulate` as ``traffic``, then
    ``close()``. Collisions (footprints) are in :attr:`collisions`, safety signals in :attr:`log`,
    SUMO's own count of collisions with the ego in :attr:`sumo_collisions`, and of collisions among
    the background vehicles (SUMO's driver models, not lcpersona's) in :attr:`traffic_collisions`.
    """

    names: tuple[str, ...] = ()
    own_ids = (EGO_ID, SHADOW_ID)

    def __init__(
        self, route: Route, ego: VehicleParams, *, demand: TrafficDemand | None = None, seed: int = 1,
        ego_lane: int = 0, log_path: str | Path | None = None, wall_budget: float | None = None,
    ) -> None:  # fmt: skip
        super().__init__(route, ego, demand=demand, seed=seed, log_path=log_path)
        self.ref: PolylineLine = route.road.reference  # type: ignore[assignment]
        self.ego_lane = ego_lane
        self.log = SafetyLog()
        self.collisions: list[tuple[float, str]] = []
        self.sumo_collisions = 0
        self._clock = 0.0  # [s] since the ego started (the closed loop's time)
        self._since_step = 0.0
        self._snaps: list[VehicleSnapshot] = []
        self._accel: dict[str, float] = {}
        self._last_l: dict[str, tuple[float, float]] = {}  # id -> (offset, smoothed lateral speed)
        self._hit: set[str] = set()
        self._box_ids: list[str] = []
        self._boxes: FloatArray = np.zeros((0, 4, 2))
        self._pairs: set[tuple[str, str]] = set()
        self.traffic_collisions = 0
        self.traffic_collision_log: list[tuple[float, str, str, str]] = []
        self.front_offset = ego.front_offset  # rear axle -> front bumper [m]
        self.center_offset = ego.center_offset
        self.max_vehicles = 0
        self._shadow_lane: int | None = None
        self.start_speed = 0.0  # [m/s] the speed the ego started at (start() lowers it behind a slower car)
        self._progress: collections.deque[tuple[float, float]] = collections.deque()  # (t, s) per SUMO step
        #: the wall time a drive may take [s] (None: no limit); counted from the first step
        self.wall_budget = wall_budget
        self._wall0: float | None = None
        self._yielded: dict[str, float] = {}  # driver asked to let the ego in -> its speed then

    # ------------------------------------------------------------------ life cycle
    def start(self, *, speed: float, min_start: float = 50.0, clearance: float = 40.0) -> float:
        """Start SUMO, warm up, and insert the ego at ``speed`` [m/s] in lane ``ego_lane`` at the
        first station past ``min_start`` with ``clearance`` metres free ahead and behind (in denser
        traffic: see ``_free_station``, which may lower the speed to :attr:`start_speed`); return
        that station (rear axle) [m]."""
        self._launch()
        tc = self._tc
        with self._closed_on_failure():
            s0, speed = self._free_station(min_start, clearance, speed)
            self.start_speed = speed
            fx, fy, angle = self._start_pose(s0)
            # inserted standing (SUMO refuses a departure speed above the limit), then given its speed
            tc.vehicle.add(EGO_ID, "r0", typeID="ego", depart="now", departSpeed="0")
            tc.vehicle.setSpeedMode(EGO_ID, 0)
            tc.vehicle.setLaneChangeMode(EGO_ID, 0)
            tc.vehicle.moveToXY(EGO_ID, "", -1, fx, fy, angle, keepRoute=2)
            self._t0 = float(tc.simulation.getTime())
            self._sumo_step()
            if EGO_ID not in tc.vehicle.getIDList():
                raise TrafficError("SUMO did not insert the ego vehicle.")
            tc.vehicle.setPreviousSpeed(EGO_ID, max(speed, 0.0), 0.0)
            c = tc.constants
            tc.vehicle.subscribeContext(
                EGO_ID, c.CMD_GET_VEHICLE_VARIABLE, PERCEPTION_RADIUS,
                [c.VAR_POSITION, c.VAR_ANGLE, c.VAR_SPEED, c.VAR_LENGTH, c.VAR_WIDTH, c.VAR_ACCELERATION,
                 c.VAR_LANE_ID, c.VAR_LANEPOSITION, c.VAR_LANEPOSITION_LAT],
            )  # fmt: skip
            self._perceive(s0)
        return s0

    def _start_pose(self, s0: float) -> tuple[float, float, float]:
        """Front bumper (x, y) and SUMO angle of a car whose rear axle is at station ``s0`` in lane
        ``ego_lane`` (the ego's start, and SUMO's reference car's)."""
        x, y = self.ref.to_xy(s0 + self.center_offset, self.road.lane_center(self.ego_lane))
        yaw = self.ref.heading(s0)
        half = self.ego.length / 2
        return x + half * math.cos(yaw), y + half * math.sin(yaw), _sumo_angle(yaw)

    def drive_reference(
        self, *, speed: float, min_start: float = 50.0, clearance: float = 40.0, max_duration: float = 1800.0
    ) -> ReferenceDrive:
        """SUMO's own car instead of the ego: the same traffic (seed, demand, warm-up), a SUMO car of
        the ego's size, desired speed the limit (speed factor 1) and SUMO's LC2013 lane changes,
        inserted where the ego would start, driven to the route's end. Its lane changes between
        through lanes are counted (a reference for the decider's)."""
        self._launch()
        tc = self._tc
        try:
            s0, speed = self._free_station(min_start, clearance, speed)
            fx, fy, angle = self._start_pose(s0)
            tc.vehicle.add(REFERENCE_ID, "r0", typeID="reference", depart="now", departSpeed="0")
            tc.vehicle.moveToXY(REFERENCE_ID, "", -1, fx, fy, angle, keepRoute=2)
            self._sumo_step()
            tc.vehicle.setPreviousSpeed(REFERENCE_ID, max(speed, 0.0), 0.0)
            t0 = float(tc.simulation.getTime())
            odometer0 = float(tc.vehicle.getDistance(REFERENCE_ID))  # from the route's start, not from s0
            lane: int | None = None
            changes, distance = 0, 0.0
            while REFERENCE_ID in tc.vehicle.getIDList() and tc.simulation.getTime() - t0 < max_duration:
                k = self.route.lane_index.get(tc.vehicle.getLaneID(REFERENCE_ID))
                if k is not None and k >= 0:
                    changes += int(lane is not None and k != lane)
                    lane = k
                distance = float(tc.vehicle.getDistance(REFERENCE_ID)) - odometer0
                self._sumo_step()
            return ReferenceDrive(
                lane_changes=changes, distance=distance, travel_time=float(tc.simulation.getTime()) - t0,
                start_s=s0,
            )  # fmt: skip
        except Exception as exc:
            raise TrafficError(f"SUMO failed while driving its reference car: {first_line(exc)}") from None
        finally:
            self.close()

    def _own(self) -> tuple[str, ...]:
        return (EGO_ID, SHADOW_ID) if self._shadow_lane is not None else (EGO_ID,)

    def _finish_counts(self) -> None:
        super()._finish_counts()
        self.counts.yielded = len(self._yielded)

    # ---------------------------------------------------------------- perception
    def _free_station(self, min_start: float, clearance: float, speed: float) -> tuple[float, float]:
        """The ego's start (rear-axle station, speed): the first station past ``min_start`` with
        ``clearance`` metres free ahead and behind in its lane (from the rightmost through lane, and
        in the lane on its right, whose drivers merge into its gaps); in denser traffic, the station with
        the most room on its tighter side (at least START_MIN_CLEARANCE), at no more than the speed
        of the vehicle ahead when that one is closer than two seconds."""
        tc = self._tc
        ids = [v for v in tc.vehicle.getIDList() if v != EGO_ID]
        if not ids:
            return min_start, speed
        front = np.array([tc.vehicle.getPosition(v) for v in ids], dtype=np.float64)
        lengths = np.array([tc.vehicle.getLength(v) for v in ids], dtype=np.float64)
        speeds = np.array([tc.vehicle.getSpeed(v) for v in ids], dtype=np.float64)
        lo_l, hi_l = self.road.lane_bounds(self.ego_lane)
        if self.ego_lane == 0:
            # from the rightmost through lane, the lane beside it on the right too (an acceleration lane,
            # a ramp's last metres): its drivers merge into the ego lane's gaps, and SUMO's drivers open
            # the largest gaps where they do (random 33 at density 30: the ego started in the gap a ramp
            # car was merging into, and the ramp car ran into it 1.3 s later)
            lo_l -= self.road.lane_width
        s_all, l_all = self.ref.to_sl_near(front[:, 0], front[:, 1], min_start + 500.0, window=1200.0)
        keep = (l_all >= lo_l - 1.0) & (l_all < hi_l + 1.0)
        o_front, o_rear, o_v = s_all[keep], s_all[keep] - lengths[keep], speeds[keep]
        limit = min(self.road.length * 0.5, 3000.0)
        if self.ego_lane < 0 and self.road.entry_end is not None:  # on the acceleration lane, with room to merge
            limit = min(limit, max(self.road.entry_end - ENTRY_ROOM, min_start + 5.0))
        cand = np.arange(min_start, limit, 5.0)
        if not o_front.size and cand.size:  # nobody in the ego's lane (an acceleration lane, often)
            return float(cand[0]), speed
        e_front = cand[:, None] + self.front_offset
        e_rear = e_front - self.ego.length
        ahead = np.where(o_rear[None, :] >= e_front, o_rear[None, :] - e_front, np.inf)
        behind = np.where(o_front[None, :] <= e_rear, e_rear - o_front[None, :], np.inf)
        overlap = ~((o_rear[None, :] >= e_front) | (o_front[None, :] <= e_rear))
        room = np.minimum(ahead.min(axis=1), behind.min(axis=1))
        room[overlap.any(axis=1)] = -np.inf
        if not cand.size or room.max() < START_MIN_CLEARANCE:
            raise TrafficError(
                f"no gap of {2 * START_MIN_CLEARANCE + self.ego.length:.0f} m for the ego in the first {limit:.0f} m "
                f"of the route (density {self.demand.density:g} vehicles per km and lane is too high)."
            )
        ok = np.flatnonzero(room >= clearance)
        k = int(ok[0]) if ok.size else int(np.argmax(room))
        gap_ahead = float(ahead[k].min())
        if gap_ahead < 2.0 * speed:
            speed = min(speed, float(o_v[int(np.argmin(ahead[k]))]))
        return float(cand[k]), speed

    def _perceive(self, ego_s: float) -> None:
        """Read the vehicles around the ego from SUMO into Frenet snapshots."""
        tc = self._tc
        c = tc.constants
        res = tc.vehicle.getContextSubscriptionResults(EGO_ID)
        ids = [v for v in res if v not in (EGO_ID, SHADOW_ID)]
        self.max_vehicles = max(self.max_vehicles, len(ids))
        if not ids:
            self._snaps, self._box_ids, self._boxes = [], [], np.zeros((0, 4, 2))
            return
        length = np.array([res[v][c.VAR_LENGTH] for v in ids])
        width = np.array([res[v][c.VAR_WIDTH] for v in ids])
        ang = np.radians(90.0 - np.array([res[v][c.VAR_ANGLE] for v in ids]))
        fx = np.array([res[v][c.VAR_POSITION][0] for v in ids])
        fy = np.array([res[v][c.VAR_POSITION][1] for v in ids])
        cx, cy = fx - length / 2 * np.cos(ang), fy - length / 2 * np.sin(ang)
        s_arr, l_arr = self.ref.to_sl_near(cx, cy, ego_s, window=PERCEPTION_RADIUS + 50.0)
        lo_edge, hi_edge = self.road.edges
        snaps: list[VehicleSnapshot] = []
        accel: dict[str, float] = {}
        last_l: dict[str, tuple[float, float]] = {}
        # per vehicle in Python floats (the same doubles; a list is indexed faster than an array)
        s_list, l_list, ang_list = s_arr.tolist(), l_arr.tolist(), ang.tolist()
        len_list, wid_list = length.tolist(), width.tolist()
        upstream, off_route, heading, seen = self.route.upstream, self.route.off_route, self.ref.heading, self._last_l
        merging = self.route.merging
        var_lane, var_accel, var_speed = c.VAR_LANE_ID, c.VAR_ACCELERATION, c.VAR_SPEED
        for k, vid in enumerate(ids):
            r = res[vid]
            s, l = s_list[k], l_list[k]
            up = upstream.get(r[var_lane])
            if up is not None:  # on the carriageway before the road's start: by its SUMO lane
                s = up[1] + float(r[c.VAR_LANEPOSITION]) - 0.5 * len_list[k]
                l = self.road.lane_center(up[0]) + float(r[c.VAR_LANEPOSITION_LAT])
            if not (lo_edge - LATERAL_REACH <= l <= hi_edge + LATERAL_REACH):
                continue
            # its heading against the road's (before the road's start: along its lane)
            dpsi = _wrap(ang_list[k] - heading(s)) if up is None else 0.0
            if r[var_lane] in off_route:
                # on another road: a ramp beside the carriageway (beside it whatever its position says,
                # until SUMO moves it on), or one that crosses it (an overpass: not there at all)
                if abs(dpsi) > OFF_ROUTE_HEADING:
                    continue
                l = min(l, lo_edge - 0.5 * wid_list[k] - OFF_ROUTE_CLEARANCE)
            if not (ego_s - PERCEPTION_BEHIND <= s <= ego_s + PERCEPTION_RADIUS):
                continue
            prev = seen.get(vid)
            raw = 0.0 if prev is None else min(max((l - prev[0]) / SUMO_STEP, -MAX_DL), MAX_DL)
            rate = raw if prev is None else DL_SMOOTHING * raw + (1.0 - DL_SMOOTHING) * prev[1]
            last_l[vid] = (l, rate)
            # below MIN_DL it is the lane shapes' wiggle against the reference line, not a lane change
            dl = rate if abs(rate) >= MIN_DL else 0.0
            accel[vid] = a_k = float(r[var_accel])
            # the footprint's extent along and across the road: a vehicle at an angle to it (a slow
            # lane change, a merge) reaches further sideways than its width
            cos_d, sin_d = abs(math.cos(dpsi)), abs(math.sin(dpsi))
            along = len_list[k] * cos_d + wid_list[k] * sin_d
            across = wid_list[k] * cos_d + len_list[k] * sin_d
            ends = r[var_lane] in merging  # in a lane that ends into lane 0 (an acceleration lane)
            snaps.append(VehicleSnapshot(vid, s, l, float(r[var_speed]), along, across, dl, a_k, ends))
        self._snaps = snaps
        self._accel = accel
        self._last_l = last_l
        self._box_ids = ids
        self._boxes = box_corners(cx, cy, ang, length, width)

    def snapshots(self) -> list[VehicleSnapshot]:
        return self._snaps

    def yield_to(self, name: str, ego_v: float) -> None:
        """Ask the SUMO driver ``name`` (behind the ego in the lane it wants) to let the ego in, as
        SUMO's lane-change model has a blocked car's follower adapt its speed (LC2013's cooperative
        speed adjustment, which an ego moved by TraCI does not get): it slows by YIELD_DECEL for
        YIELD_RAMP, no lower than YIELD_UNDERCUT below the slower of the ego's speed and its own when
        first asked, nor YIELD_FLOOR of the latter, and drives on by its own model once the ego stops
        asking. Whether the gap is then enough is the admission's decision. ``counts.yielded``: the
        drivers asked."""
        tc = self._tc
        if tc is None or name in (EGO_ID, SHADOW_ID) or name not in self._accel:
            return
        try:
            v = float(tc.vehicle.getSpeed(name))
            first = self._yielded.setdefault(name, v)
            floor = max(min(ego_v, first) - YIELD_UNDERCUT, YIELD_FLOOR * first)
            if v > floor:
                tc.vehicle.slowDown(name, max(v - YIELD_DECEL * YIELD_RAMP, floor), YIELD_RAMP)
        except Exception as exc:
            raise TrafficError(f"SUMO failed to slow {name!r} for the ego: {first_line(exc)}") from None

    def poses(self) -> list[tuple[float, float, float]]:
        return []  # a changing population: nothing goes into the trace (see :attr:`log`)

    # ---------------------------------------------------------------------- step
    def step(self, dt: float, ego: EgoPose) -> None:
        self._clock = ego.t
        self._since_step += dt
        if self._since_step < SUMO_STEP - 1e-9:
            return
        self._since_step = 0.0
        tc = self._tc
        if tc is None:
            raise TrafficError("the SUMO traffic was not started (call start() first).")
        fx = ego.x + self.front_offset * math.cos(ego.yaw)
        fy = ego.y + self.front_offset * math.sin(ego.yaw)
        try:
            tc.vehicle.moveToXY(EGO_ID, "", -1, fx, fy, _sumo_angle(ego.yaw), keepRoute=2)
            self._place_shadow(ego)
            self._sumo_step()
            # the speed and acceleration SUMO's drivers see are the ego's own, not the ones SUMO
            # would derive from the moved distance (which includes the lateral motion)
            tc.vehicle.setPreviousSpeed(EGO_ID, max(ego.v, 0.0), ego.a)
            if self._shadow_lane is not None:
                tc.vehicle.setPreviousSpeed(SHADOW_ID, max(ego.v, 0.0), ego.a)
            collisions = tc.simulation.getCollisions()
        except Exception as exc:
            raise TrafficError(f"SUMO failed at t = {ego.t:.1f} s of the drive: {first_line(exc)}") from None
        for col in collisions:  # SUMO's own check: each pair once (it repeats while they overlap)
            pair = (col.collider, col.victim)
            if SHADOW_ID in pair:
                continue  # the shadow stands where the ego's body is: lcpersona's footprints judge it
            if pair not in self._pairs:
                self._pairs.add(pair)
                if EGO_ID in pair:
                    self.sumo_collisions += 1
                else:
                    self.traffic_collisions += 1
                    self.traffic_collision_log.append((ego.t, col.collider, col.victim, col.type))
        self._perceive(ego.s + self.center_offset)
        self._check(ego)
        self._watch_progress(ego)

    def _watch_progress(self, ego: EgoPose) -> None:
        """Raise :class:`TrafficError` when the ego has stalled (see STALL_TIME) or the drive has
        used up its wall-time budget."""
        now = time.monotonic()
        if self._wall0 is None:
            self._wall0 = now
        elif self.wall_budget is not None and now - self._wall0 > self.wall_budget:
            raise TrafficError(
                f"the drive stalled: {now - self._wall0:.0f} s of wall time (the budget is {self.wall_budget:g} s) "
                f"and at t = {ego.t:.0f} s it is {self.road.length - ego.s:.0f} m from the route's end"
            )
        self._progress.append((ego.t, ego.s))
        t_old, s_old = self._progress[0]
        while len(self._progress) > 1 and self._progress[1][0] <= ego.t - STALL_TIME:
            self._progress.popleft()
            t_old, s_old = self._progress[0]
        if ego.t - t_old >= STALL_TIME and ego.s - s_old < STALL_SPEED * (ego.t - t_old):
            raise TrafficError(
                f"the drive stalled: the ego moved {ego.s - s_old:.0f} m from t = {t_old:.0f} s to "
                f"{ego.t:.0f} s of the drive (less than {STALL_SPEED:g} m/s on average); the traffic is "
                "at a standstill on this route"
            )

    def _place_shadow(self, ego: EgoPose) -> None:
        """SUMO puts a vehicle moved by TraCI in one lane, the one its centre is in, so the drivers
        of a lane the ego cuts into would see it only once its centre crossed the line. While the
        ego's body reaches over a lane line, a shadow of it (SHADOW_ID, the ego's size and speed)
        stands in the other lane beside it, as SUMO's own lane-changing vehicles occupy a shadow lane:
        the drivers behind react from the moment a wheel crosses the marking. So it does from the
        start of a change, while the ego indicates the lane next to its own (``EgoPose.indicator``):
        SUMO's drivers do not read an indicator, and one changing into the same lane from the other
        side saw the ego there only once its wheel was over the line (three_lane, entering at
        density 12: braking at 5.5 m/s^2)."""
        road = self.road
        ref = self.ref
        dpsi = ego.yaw - ref.heading(ego.s)
        lc = ego.l + self.center_offset * math.sin(dpsi)  # the body centre's offset
        reach = 0.5 * self.ego.width * abs(math.cos(dpsi)) + 0.5 * self.ego.length * abs(math.sin(dpsi))
        lane = road.lane_of(lc)
        lo, hi = road.lane_bounds(lane)
        target = None
        if ego.indicator is not None and abs(ego.indicator - lane) == 1 and road.has_lane(ego.indicator):
            target = ego.indicator  # indicating: the drivers there see it coming before a wheel is over
        elif lc + reach > hi + SHADOW_OVERLAP and road.has_lane(lane + 1):
            target = lane + 1
        elif lc - reach < lo - SHADOW_OVERLAP and road.has_lane(lane - 1):
            target = lane - 1
        tc = self._tc
        if target is None:
            if self._shadow_lane is not None:
                tc.vehicle.remove(SHADOW_ID)
                self._shadow_lane = None
            return
        sc = ego.s + self.center_offset * math.cos(dpsi) + 0.5 * self.ego.length  # its front, on the road
        x, y = ref.to_xy(sc, road.lane_center(target))
        if self._shadow_lane is None:
            tc.vehicle.add(SHADOW_ID, "r0", typeID="ego", depart="now", departSpeed="0")  # its speed: after the step
            tc.vehicle.setSpeedMode(SHADOW_ID, 0)
            tc.vehicle.setLaneChangeMode(SHADOW_ID, 0)
        tc.vehicle.moveToXY(SHADOW_ID, "", -1, x, y, _sumo_angle(ref.heading(sc)), keepRoute=2)
        self._shadow_lane = target

    def _check(self, ego: EgoPose) -> None:
        """Footprint collisions, and the gap / TTC / headway / follower signals of this step."""
        cx, cy = body_center(ego.x, ego.y, ego.yaw, self.center_offset)
        mine = box_corners(cx, cy, ego.yaw, self.ego.length, self.ego.width)
        if len(self._box_ids):
            centre = self._boxes.mean(axis=1)
            near = np.flatnonzero(
                (np.abs(centre[:, 0] - cx) < COLLISION_CHECK) & (np.abs(centre[:, 1] - cy) < COLLISION_CHECK)
            )
            for k in near[boxes_overlap(mine[None], self._boxes[near])] if near.size else ():
                vid = self._box_ids[int(k)]
                if vid not in self._hit:
                    self._hit.add(vid)
                    self.collisions.append((ego.t, vid))
        es = ego.s + self.center_offset
        half_w = self.ego.width / 2
        lead_gap, lead_dv = math.inf, 0.0
        foll: tuple[float, float, str, int, float] = (math.inf, math.nan, "", NO_LANE, math.nan)  # gap, a, id, lane, v
        back: tuple[float, float, str, float] = (math.inf, math.nan, "", math.nan)  # behind the shadow: gap, a, id, v
        shadow = self.road.lane_bounds(self._shadow_lane) if self._shadow_lane is not None else None
        for o in self._snaps:
            gap = abs(o.s - es) - (o.length + self.ego.length) / 2
            if shadow is not None and o.s < es and shadow[0] <= o.l < shadow[1] and gap < back[0]:
                back = (gap, self._accel.get(o.name, math.nan), o.name, o.v)
            if abs(o.l - ego.l) >= half_w + o.width / 2:
                continue
            if o.s >= es and gap < lead_gap:
                lead_gap, lead_dv = gap, ego.v - o.v
            elif o.s < es and gap < foll[0]:
                foll = (gap, self._accel.get(o.name, math.nan), o.name, self.road.lane_of(o.l), o.v)
        log = self.log
        log.t.append(ego.t)
        log.gap.append(lead_gap)
        log.ttc.append(max(lead_gap, 0.0) / lead_dv if lead_dv > 1e-3 and math.isfinite(lead_gap) else math.inf)
        log.thw.append(max(lead_gap, 0.0) / ego.v if ego.v > 1.0 and math.isfinite(lead_gap) else math.inf)
        log.ego_v.append(ego.v)
        log.follower_accel.append(foll[1])
        log.follower.append(foll[2])
        log.follower_lane.append(foll[3])
        log.follower_gap.append(foll[0])
        log.follower_v.append(foll[4])
        log.shadow_lane.append(self._shadow_lane if self._shadow_lane is not None else NO_LANE)
        log.shadow_follower_accel.append(back[1])
        log.shadow_follower.append(back[2])
        log.shadow_follower_gap.append(back[0])
        log.shadow_follower_v.append(back[3])


def _wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def _sumo_angle(yaw: float) -> float:
    """SUMO's heading: degrees, clockwise from north."""
    return (90.0 - math.degrees(yaw)) % 360.0
