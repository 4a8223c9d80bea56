"""CommonRoad scenarios (commonroad-io): the lanelet network as the road, the recorded obstacles
as traffic, the planning problem's initial state as the ego's, and the ego's drive as a solution.

- **Road.** The ego's lanelet (by its initial position) and its successors form the route; at each
  route lanelet the same-direction lanes are counted from the leftmost; the route keeps the
  leftmost ``n`` lanes that exist all along it (as lcpersona's SUMO import does), and the
  reference line is the centre line of the rightmost of them, joined across the lanelets and
  smoothed (a cubic smoothing spline, 2 cm rms residual: recorded lanelets have corners that would
  each be a steering step).
  lcpersona's lanes are of one width: the mean spacing of the lane centres (the median over the
  route), so every lane centre sits where CommonRoad's is, up to the lanes' width differences
  (A9: lanes of 4.0 and 3 x 3.5 m, spacing 3.60 m, centres within 0.33 m). Speed limits: the
  lanelets' ``MAX_SPEED`` signs (the route's lowest per lanelet), else the ego's initial speed.
- **Traffic.** Every dynamic obstacle replays its recorded trajectory, linearly interpolated to
  the control rate and projected into the road's Frenet frame; an obstacle exists from its
  initial to its final time step (CommonRoad's semantics: no occupancy outside its prediction).
  Uncertain recorded values (position sets, ``Interval`` orientations and speeds, as in the 2018b
  benchmarks) are taken at their centre for perception.
- **Collisions** are checked at every CommonRoad time step against each obstacle's occupancy: its
  rectangle swept over the recorded position set and orientation interval (the convex hull of
  the rectangle at the set's corners and the interval's ends), with lcpersona's one overlap test
  (:func:`lcpersona.safety.geometry.polygons_overlap`).
- **Solution** and the drive's verdict: :mod:`lcpersona.interop.commonroad_solution`.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.errors import InteropError, LcPersonaError
from lcpersona.safety.geometry import body_center, box_corners, polygons_overlap
from lcpersona.sim.road import PolylineLine, Road
from lcpersona.sim.scenario import EgoSpec, Scenario
from lcpersona.sim.traffic import MIN_DL, PERCEPTION_BEHIND, PERCEPTION_RADIUS, EgoPose, VehicleSnapshot
from lcpersona.vehicle_params import VehicleParams

__all__ = [
    "CommonRoadScene",
    "CommonRoadTraffic",
    "load_commonroad",
]

#: speed limit where the lanelets carry none and the ego is slower: the German motorway
#: advisory speed [m/s]
ADVISORY_SPEED = 130.0 / 3.6


def _centre(value: Any) -> float:
    """A float, or the centre of an ``Interval``."""
    if hasattr(value, "start") and hasattr(value, "end"):
        return 0.5 * (float(value.start) + float(value.end))
    return float(value)


def _range(value: Any) -> tuple[float, float]:
    if hasattr(value, "start") and hasattr(value, "end"):
        return float(value.start), float(value.end)
    v = float(value)
    return v, v


def _point(position: Any) -> tuple[float, float]:
    """An exact position, or the centre of a position set (rectangle, circle, polygon)."""
    centre = getattr(position, "center", None)
    if centre is not None:
        if hasattr(centre, "x") and hasattr(centre, "y"):  # a shapely point
            return float(centre.x), float(centre.y)
        c = np.asarray(centre, dtype=float).ravel()
        return float(c[0]), float(c[1])
    p = np.asarray(position, dtype=float).ravel()
    return float(p[0]), float(p[1])


def _position_corners(position: Any) -> np.ndarray:
    """The corners of a position set ((1, 2) for an exact position)."""
    verts = getattr(position, "vertices", None)
    if verts is not None:
        return np.asarray(verts, dtype=float)[:, :2]
    return np.asarray([_point(position)])


@dataclass
class _Track:
    """One obstacle's recorded states: time [s], centre x, y [m], yaw [rad], speed [m/s], and per
    state the corners of its position set and its orientation range (for the occupancy)."""

    name: str
    length: float
    width: float
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    v: np.ndarray
    corners: list[np.ndarray]
    yaw_range: list[tuple[float, float]]

    def at(self, t: float) -> tuple[float, float, float, float] | None:
        """Interpolated (x, y, yaw, v), or None outside the recording."""
        if t < self.t[0] - 1e-9 or t > self.t[-1] + 1e-9:
            return None
        if len(self.t) == 1:
            return float(self.x[0]), float(self.y[0]), float(self.yaw[0]), float(self.v[0])
        return (
            float(np.interp(t, self.t, self.x)),
            float(np.interp(t, self.t, self.y)),
            float(np.interp(t, self.t, self.yaw)),
            float(np.interp(t, self.t, self.v)),
        )

    def occupancy(self, k: int) -> np.ndarray:
        """The vertices (n, 2) of the occupancy of recorded state ``k``: the convex hull of the
        rectangle at every corner of its position set and both ends of its orientation interval."""
        from scipy.spatial import ConvexHull

        pts = [
            box_corners(px, py, yaw, self.length, self.width) for yaw in self.yaw_range[k] for px, py in self.corners[k]
        ]
        cloud = np.concatenate(pts, axis=0)
        return np.asarray(cloud[ConvexHull(cloud).vertices], dtype=float)


@dataclass
class CommonRoadScene:
    """A CommonRoad scenario made ready for :func:`lcpersona.sim.simulation.simulate`.

    Attributes:
        scenario: lcpersona's scenario (road, duration, ego start; its own traffic is empty).
        tracks: the dynamic obstacles' recordings.
        dt: CommonRoad's time step [s].
        n_steps: the scenario's last time step (the goal's or the last obstacle's, the later).
        route: the route's lanelet ids (the ego's lane), and ``reference``: the reference lanelets.
        scenario_id: CommonRoad's scenario id; planning_problem_id: the problem the ego solves.
    """

    scenario: Scenario
    tracks: list[_Track]
    dt: float
    n_steps: int
    route: tuple[int, ...]
    reference: tuple[int, ...]
    scenario_id: Any
    planning_problem_id: int
    source: Path
    goal: Any = None  # the planning problem's GoalRegion


def _read(path: Path) -> tuple[Any, Any]:
    if not path.is_file():
        raise InteropError(f"{path}: no such CommonRoad file.")
    from commonroad.common.file_reader import CommonRoadFileReader

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            opened: tuple[Any, Any] = CommonRoadFileReader(str(path)).open()
            return opened
    except Exception as exc:  # lxml / commonroad raise many kinds; one line for the user
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InteropError(f"{path}: not a readable CommonRoad scenario ({first[:200]}).") from None


def _lanes_left_to_right(net: Any, lanelet: Any) -> list[Any]:
    """The same-direction lanes beside ``lanelet``, leftmost first."""
    left = lanelet
    while left.adj_left is not None and left.adj_left_same_direction:
        left = net.find_lanelet_by_id(left.adj_left)
    lanes = [left]
    while lanes[-1].adj_right is not None and lanes[-1].adj_right_same_direction:
        lanes.append(net.find_lanelet_by_id(lanes[-1].adj_right))
    return lanes


def _speed_limit(net: Any, lanelet: Any) -> float | None:
    limits = []
    for sign_id in lanelet.traffic_signs:
        sign = net.find_traffic_sign_by_id(sign_id)
        for el in getattr(sign, "traffic_sign_elements", []):
            if getattr(el.traffic_sign_element_id, "name", "") == "MAX_SPEED" and el.additional_values:
                try:
                    limits.append(float(el.additional_values[0]))
                except ValueError:
                    continue
    return min(limits) if limits else None


def _route(net: Any, start: Any) -> list[Any]:
    """The ego's lanelet and its successors (the one that stays in the same lane count when
    there are several), to the end of the network."""
    chain = [start]
    seen = {start.lanelet_id}
    while chain[-1].successor:
        options = [net.find_lanelet_by_id(i) for i in chain[-1].successor if i not in seen]
        if not options:
            break
        # prefer the successor with the most same-direction lanes beside it (the through road)
        best = max(options, key=lambda ll: len(_lanes_left_to_right(net, ll)))
        chain.append(best)
        seen.add(best.lanelet_id)
    return chain


#: Recorded lanelets are polylines with corners of up to ~2 degrees every 10-30 m; driven as they are,
#: every corner is a steering step (a 3 m/s^2 lateral jolt at 25 m/s). The reference line is a
#: smoothing spline through them instead (as Apollo smooths its reference lines), kept within
#: this distance of the recorded centre line [m].
SMOOTHING_TOLERANCE = 0.02


def _smooth_centre_line(xy: np.ndarray) -> np.ndarray:
    """A cubic smoothing spline through the centre-line vertices (densified to every 2 m), with
    an rms residual of ``SMOOTHING_TOLERANCE``, sampled every metre."""
    from scipy.interpolate import splev, splprep

    seg = np.hypot(*np.diff(xy, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-6])
    xy = xy[keep]
    if len(xy) < 4:
        return np.asarray(xy)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    # densify first, so the spline follows the straight segments and not only the vertices
    dense_s = np.linspace(0.0, s[-1], max(int(s[-1] / 2.0), len(xy)))
    dense = np.stack([np.interp(dense_s, s, xy[:, 0]), np.interp(dense_s, s, xy[:, 1])])
    tck, _ = splprep(dense, u=dense_s, s=len(dense_s) * SMOOTHING_TOLERANCE**2, k=3)
    out_s = np.linspace(0.0, s[-1], max(int(s[-1]), 2))
    x, y = splev(out_s, tck)  # type: ignore[call-overload]
    return np.stack([np.asarray(x), np.asarray(y)], axis=1)


def load_commonroad(path: str | Path, *, planning_problem: int | None = None) -> CommonRoadScene:
    """Read a CommonRoad scenario file and build the road, traffic and ego start from it."""
    p = Path(path)
    sc, pps = _read(p)
    try:
        return _scene(p, sc, pps, planning_problem)
    except LcPersonaError:
        raise
    except Exception as exc:  # shapely, Qhull, NumPy on values the checks below do not name
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InteropError(
            f"{p}: the scenario's geometry cannot be used ({type(exc).__name__}: {first[:160]})."
        ) from None


def _scene(p: Path, sc: Any, pps: Any, planning_problem: int | None) -> CommonRoadScene:
    problems = pps.planning_problem_dict
    if not problems:
        raise InteropError(f"{p}: the scenario has no planning problem (no initial state for the ego).")
    if planning_problem is None:
        pid = sorted(problems)[0]
    elif planning_problem in problems:
        pid = planning_problem
    else:
        raise InteropError(
            f"{p}: no planning problem {planning_problem}; it has {', '.join(map(str, sorted(problems)))}."
        )
    init = problems[pid].initial_state
    net = sc.lanelet_network
    _check_time_step(sc.dt, p)
    _check_signs(net, p)
    if not _states_velocity(p, int(pid)):  # commonroad-io fills a missing one in as 0 m/s
        raise InteropError(
            f"{p}: planning problem {pid}'s initial state has no velocity; lcpersona starts the ego at it."
        )
    x0, y0 = _point(init.position)
    _check_state(p, "the planning problem's initial state", position=(x0, y0), velocity=init.velocity,
                 orientation=init.orientation)  # fmt: skip
    found = net.find_lanelet_by_position([np.array([x0, y0])])[0]
    if not found:
        raise InteropError(f"{p}: the ego's initial position ({x0:.1f}, {y0:.1f}) is on no lanelet.")
    chain = _route(net, net.find_lanelet_by_id(found[0]))
    lane_sets = [_lanes_left_to_right(net, ll) for ll in chain]
    n_through = min(len(ls) for ls in lane_sets)
    ego_pos = [ls.index(ll) for ls, ll in zip(lane_sets, chain, strict=True)]  # 0 = leftmost
    if ego_pos[0] >= n_through:  # the ego starts on a lane the route does not keep (e.g. a ramp)
        n_through = ego_pos[0] + 1
        lane_sets = lane_sets[: next((i for i, ls in enumerate(lane_sets) if len(ls) < n_through), len(lane_sets))]
        chain = chain[: len(lane_sets)]
    refs = [ls[n_through - 1] for ls in lane_sets]
    pts: list[np.ndarray] = []
    widths: list[float] = []
    limits: list[float | None] = []
    for ll, lanes in zip(refs, lane_sets, strict=True):
        cv = np.asarray(ll.center_vertices, dtype=float)
        pts.append(cv if not pts else cv[1:] if np.hypot(*(cv[0] - pts[-1][-1])) < 0.5 else cv)
        for lane in lanes[:n_through]:
            widths.append(float(np.median(np.hypot(*(lane.left_vertices - lane.right_vertices).T))))
        lane_limits = [v for v in (_speed_limit(net, lane) for lane in lanes[:n_through]) if v is not None]
        limits.append(min(lane_limits) if lane_limits else None)
    xy = _smooth_centre_line(np.vstack(pts))
    ref = PolylineLine(xy[:, 0], xy[:, 1])
    width = float(np.median(widths))
    if n_through > 1:  # uniform lanes: the mean spacing of the lane centres (lanes of unequal width)
        spans = []
        for lanes in lane_sets:
            cv = np.asarray(lanes[0].center_vertices, dtype=float)
            mid = cv[len(cv) // 2]
            spans.append(ref.to_sl(float(mid[0]), float(mid[1]))[1] / (n_through - 1))
        width = float(np.median(spans))
    starts: list[float] = []
    for ll in refs:
        cv = np.asarray(ll.center_vertices, dtype=float)
        starts.append(max(0.0, ref.to_sl(float(cv[0, 0]), float(cv[0, 1]))[0]) if starts else 0.0)
    v0 = _centre(init.velocity)
    known = [v for v in limits if v is not None]
    fill = min(known) if known else max(v0, ADVISORY_SPEED)
    filled: list[float] = []
    for v in limits:
        filled.append(v if v is not None else (filled[-1] if filled else fill))
    distinct = len(set(filled)) > 1
    try:
        road = Road(
            n_lanes=n_through, lane_width=width, length=ref.length, reference=ref,
            limit_s=tuple(starts) if distinct else (), limit_v=tuple(filled) if distinct else (),
        )  # fmt: skip
    except Exception as exc:
        raise InteropError(f"{p}: the lanelets do not form a road lcpersona can drive ({exc}).") from None
    # lcpersona's lanes count from the right: lane 0 = the rightmost through lane
    ego_lane = n_through - 1 - ego_pos[0]
    yaw0 = _centre(init.orientation)
    s0, _ = ref.to_sl(x0, y0)
    ref.seek(s0)
    dt = float(sc.dt)
    tracks = [_track(o, dt) for o in sc.dynamic_obstacles]
    for tr in tracks:
        bad = next((a for a in ("t", "x", "y", "yaw", "v") if not np.all(np.isfinite(getattr(tr, a)))), None)
        if bad is not None:
            raise InteropError(f"{p}: obstacle {tr.name[1:]} has a {_STATE_NAMES[bad]} that is not a finite number.")
        if np.any(np.abs(tr.yaw) > MAX_ORIENTATION + 2 * math.pi * len(tr.yaw)):  # unwrapped: a turn per state
            raise InteropError(f"{p}: obstacle {tr.name[1:]} has a heading beyond +-{MAX_ORIENTATION:g} rad.")
        if not all(math.isfinite(d) and 0.1 <= d <= MAX_OBSTACLE_SIZE for d in (tr.length, tr.width)):
            raise InteropError(
                f"{p}: obstacle {tr.name[1:]} is {tr.length:g} m x {tr.width:g} m; allowed: 0.1 to "
                f"{MAX_OBSTACLE_SIZE:g} m each."
            )
    goal_end = 0
    for st in problems[pid].goal.state_list:
        ts = getattr(st, "time_step", None)
        if ts is not None:
            goal_end = max(goal_end, round(_range(ts)[1]))
    last_obstacle = max((round(float(tr.t[-1]) / dt) for tr in tracks), default=0)
    n_steps = max(goal_end, last_obstacle, 1)
    cruise = max(filled[0], 1.0)
    scenario = Scenario(
        name=f"CommonRoad {sc.scenario_id}",
        road=road,
        speed_limit=max(filled),
        duration=n_steps * dt,
        ego=EgoSpec(lane=ego_lane, s=s0, speed=v0, cruise=cruise, pose=(x0, y0, yaw0)),
        traffic=(),
        source=str(p),
    )
    return CommonRoadScene(
        scenario=scenario, tracks=tracks, dt=dt, n_steps=n_steps,
        route=tuple(int(ll.lanelet_id) for ll in chain), reference=tuple(int(ll.lanelet_id) for ll in refs),
        scenario_id=sc.scenario_id, planning_problem_id=int(pid), source=p, goal=problems[pid].goal,
    )  # fmt: skip


#: what a CommonRoad file may give as the ego's initial speed: lcpersona's scenario range (0-250 km/h)
MAX_INITIAL_SPEED = 250.0 / 3.6
#: the longest time step a CommonRoad scenario may have [s] (the benchmark's are 0.1 s or 0.2 s)
MAX_TIME_STEP = 1.0
#: the lowest speed limit a MAX_SPEED sign may give [m/s] (walking pace)
MIN_SPEED_LIMIT = 1.0
#: the largest heading a state may give [rad]: any heading is within a turn of 0; beyond this the
#: value has lost its precision (a float of 1e308 rad says nothing about the direction)
MAX_ORIENTATION = 100.0
#: the largest obstacle a scenario may carry [m] (a road train is about 50 m long)
MAX_OBSTACLE_SIZE = 60.0
_STATE_NAMES = {"t": "time step", "x": "position", "y": "position", "yaw": "orientation", "v": "velocity"}


def _check_signs(net: Any, p: Path) -> None:
    """Every MAX_SPEED sign of the network gives a limit in [MIN_SPEED_LIMIT, 250 km/h]."""
    for sign in getattr(net, "traffic_signs", []):
        for el in getattr(sign, "traffic_sign_elements", []):
            if getattr(el.traffic_sign_element_id, "name", "") != "MAX_SPEED" or not el.additional_values:
                continue
            raw = el.additional_values[0]
            try:
                v = float(raw)
            except (TypeError, ValueError):
                v = math.nan
            if not (math.isfinite(v) and MIN_SPEED_LIMIT <= v <= MAX_INITIAL_SPEED):
                raise InteropError(
                    f"{p}: traffic sign {sign.traffic_sign_id} (MAX_SPEED) gives {raw!s:.30} m/s; allowed: "
                    f"{MIN_SPEED_LIMIT:g} to {MAX_INITIAL_SPEED:.1f} m/s (250 km/h)."
                )


def _states_velocity(p: Path, pid: int) -> bool:
    """Whether the file itself gives planning problem ``pid``'s initial velocity."""
    text = p.read_text(encoding="utf-8", errors="replace")
    block = re.search(rf'<planningProblem\s+id="{pid}"\s*>(.*?)</planningProblem>', text, flags=re.S)
    if block is None:
        return True  # another layout: trust the reader
    init = re.search(r"<initialState>(.*?)</initialState>", block.group(1), flags=re.S)
    return init is None or "<velocity>" in init.group(1)


def _check_time_step(dt: Any, p: Path) -> None:
    try:
        ok = math.isfinite(float(dt)) and 0.0 < float(dt) <= MAX_TIME_STEP
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InteropError(f"{p}: timeStepSize must be a number in (0, {MAX_TIME_STEP:g}] s. Got {dt!r} instead.")


def _check_state(p: Path, what: str, *, position: tuple[float, float], velocity: Any, orientation: Any) -> None:
    """The ego's initial state: a finite position and orientation, a speed in [0, 250 km/h]."""
    if not all(math.isfinite(c) for c in position):
        raise InteropError(f"{p}: {what} has a position that is not finite. Got {position!r}.")
    lo, hi = _range(orientation)
    if not all(math.isfinite(v) and abs(v) <= MAX_ORIENTATION for v in (lo, hi)):
        raise InteropError(
            f"{p}: {what} has orientation {orientation!r}; allowed: a finite angle within +-{MAX_ORIENTATION:g} rad."
        )
    v_lo, v_hi = _range(velocity)
    if not all(math.isfinite(v) and 0.0 <= v <= MAX_INITIAL_SPEED for v in (v_lo, v_hi)):
        raise InteropError(
            f"{p}: {what} has velocity {velocity!r} m/s; allowed: 0 to {MAX_INITIAL_SPEED:.1f} m/s (250 km/h)."
        )


def _track(obstacle: Any, dt: float) -> _Track:
    states = [obstacle.initial_state]
    traj = getattr(obstacle.prediction, "trajectory", None)
    if traj is not None:
        states += [s for s in traj.state_list if s.time_step > obstacle.initial_state.time_step]
    t = np.array([_centre(s.time_step) * dt for s in states])
    xs, ys = zip(*(_point(s.position) for s in states), strict=True)
    shape = obstacle.obstacle_shape
    length = float(getattr(shape, "length", 2 * getattr(shape, "radius", 1.0)))
    width = float(getattr(shape, "width", 2 * getattr(shape, "radius", 1.0)))
    return _Track(
        name=f"O{obstacle.obstacle_id}",
        length=length,
        width=width,
        t=t,
        x=np.array(xs),
        y=np.array(ys),
        yaw=np.unwrap([_centre(s.orientation) for s in states]),  # continuous, for interpolation
        v=np.array([_centre(getattr(s, "velocity", 0.0) or 0.0) for s in states]),
        corners=[_position_corners(s.position) for s in states],
        yaw_range=[_range(s.orientation) for s in states],
    )


class CommonRoadTraffic:
    """The recorded obstacles as a :class:`~lcpersona.sim.traffic.TrafficModel`, with the
    occupancy collision check at every CommonRoad time step."""

    def __init__(self, scene: CommonRoadScene, ego: VehicleParams) -> None:
        self.scene = scene
        self.road = scene.scenario.road
        ref = self.road.reference
        assert isinstance(ref, PolylineLine)  # load_commonroad builds one
        self.ref = ref
        self.ego = ego
        self.center_offset = ego.center_offset
        self.names = tuple(tr.name for tr in scene.tracks)
        self.t = 0.0
        self.collisions: list[tuple[float, str]] = []
        self.checked_steps = 0
        self._hit: set[str] = set()
        self._last_l: dict[str, float] = {}
        self._snaps: list[VehicleSnapshot] = []
        ego0 = scene.scenario.ego
        if ego0.pose is not None:  # time step 0: the planning problem's initial state
            x, y, yaw = ego0.pose
            self._check(0, EgoPose(0.0, x, y, yaw, ego0.speed, 0.0, ego0.s, 0.0))
        self._perceive(ego0.s)

    def _perceive(self, ego_s: float) -> None:
        """The obstacles recorded now, in the Frenet frame, with their lateral speed over the next
        recorded step (two vectorised projections: now and one step later)."""
        live = [(tr, now) for tr in self.scene.tracks if (now := tr.at(self.t)) is not None]
        if not live:
            self._snaps = []
            return
        ahead = [min(self.t + self.scene.dt, float(tr.t[-1])) for tr, _ in live]
        later = [tr.at(t2) or now for (tr, now), t2 in zip(live, ahead, strict=True)]
        window = PERCEPTION_RADIUS + 100.0
        s_now, l_now = self.ref.to_sl_near(np.array([n[0] for _, n in live]), np.array([n[1] for _, n in live]),
                                           ego_s, window=window)  # fmt: skip
        _, l_next = self.ref.to_sl_near(np.array([p[0] for p in later]), np.array([p[1] for p in later]), ego_s,
                                        window=window)  # fmt: skip
        snaps = []
        for k, ((tr, (_, _, yaw, v)), t2) in enumerate(zip(live, ahead, strict=True)):
            s_, l_ = float(s_now[k]), float(l_now[k])
            if not (ego_s - PERCEPTION_BEHIND <= s_ <= ego_s + PERCEPTION_RADIUS):
                continue
            dl = (float(l_next[k]) - l_) / (t2 - self.t) if t2 - self.t > 1e-6 else 0.0
            v_along = v * math.cos(yaw - self.ref.heading(s_))
            snaps.append(
                VehicleSnapshot(tr.name, s_, l_, v_along, tr.length, tr.width, dl if abs(dl) >= MIN_DL else 0.0)
            )
        self._snaps = snaps

    def snapshots(self) -> list[VehicleSnapshot]:
        return self._snaps

    def poses(self) -> list[tuple[float, float, float]]:
        out = []
        for tr in self.scene.tracks:
            now = tr.at(self.t)
            out.append((now[0], now[1], now[2]) if now is not None else (math.nan, math.nan, math.nan))
        return out

    def step(self, dt: float, ego: EgoPose) -> None:
        self.t = ego.t
        k = round(ego.t / self.scene.dt)
        if abs(k * self.scene.dt - ego.t) < 1e-6:
            self._check(k, ego)
        self._perceive(ego.s + self.center_offset)

    def _check(self, k: int, ego: EgoPose) -> None:
        self.checked_steps += 1
        cx, cy = body_center(ego.x, ego.y, ego.yaw, self.ego.center_offset)
        mine = box_corners(cx, cy, ego.yaw, self.ego.length, self.ego.width)
        for tr in self.scene.tracks:
            if tr.name in self._hit:
                continue
            idx = np.flatnonzero(np.abs(tr.t - k * self.scene.dt) < 1e-6)
            if idx.size == 0:
                continue
            if abs(tr.x[idx[0]] - cx) > 30.0 or abs(tr.y[idx[0]] - cy) > 30.0:
                continue
            if polygons_overlap(mine, tr.occupancy(int(idx[0]))):
                self._hit.add(tr.name)
                self.collisions.append((ego.t, tr.name))
