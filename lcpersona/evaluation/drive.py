"""One drive: a style preset from the start of a route to its end, in SUMO traffic.

lcpersona's decider, planner, controller and vehicle model drive the ego
(:func:`lcpersona.sim.simulation.simulate`); SUMO drives everything else
(:class:`lcpersona.sim.sumo_bridge.SumoTraffic`). Every lane change of the drive is an event with
the KPIs of :mod:`lcpersona.sim.kpi` and three safety figures over its window:

- ``min_ttc``: the smallest time to collision to the vehicle ahead (footprints overlapping
  laterally; inf when never closing) [s];
- ``min_thw``: the smallest time headway to it [s];
- ``follower_decel``: the largest deceleration (averaged over 0.5 s) of the vehicle behind the ego
  in the target lane (behind its shadow while the body reaches over the line, then right behind
  it), from the event's start to ``FOLLOWER_WINDOW`` seconds after its end: what the change forced
  on the car it cut in front of [m/s^2, >= 0; 0 with no follower], counted up to the braking that
  car's own car-following model asks for behind the ego (SUMO's IDM:
  :func:`~lcpersona.safety.rules.model_braking`, an upper bound). A car braking behind in the lane
  the ego leaves, or harder than the ego asks of it (for a slower car in the lane to its left that
  SUMO's drivers may not pass on the right, a car cutting in ahead of it), brakes for something else;
- ``follower_decel_observed``: the same vehicle's hardest braking over the same window, whatever it
  braked for.

and the lane change's own lateral acceleration, ``a_y - v^2 kappa_road`` (the curve's share taken
out): ``max_abs_ay_lc`` and ``E_ay_lc``. The run is judged by the safety monitor
(:func:`lcpersona.safety.monitor.monitor_run`): ``offroad``, ``loss_of_control`` (0/1),
``r79_violations`` beside SUMO-footprint ``collisions``, and ``follower_decel_over_3`` counts the events
whose ``follower_decel`` exceeds R157's 3 m/s^2; after a loss of control nothing is a lane change.
On a straight road the own figures equal ``max_abs_ay`` and ``E_ay``; in a curve ``max_abs_ay`` is
what a passenger feels and ``max_abs_ay_lc`` what the change adds.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.errors import NetworkError, SimulationError
from lcpersona.params import StyleParams
from lcpersona.planning.path import path_horizon
from lcpersona.safety.monitor import monitor_run
from lcpersona.safety.rules import R79_DECELERATION, model_braking
from lcpersona.sim.decider import FOLLOW_TIME_GAP, KEEP_RIGHT_LOOKAHEAD
from lcpersona.sim.kpi import WINDOWS, lane_change_events
from lcpersona.sim.live import LiveParams
from lcpersona.sim.road import PolylineLine
from lcpersona.sim.scenario import DeciderConfig, EgoSpec, Scenario
from lcpersona.sim.simulation import SimConfig, SimResult, VehicleModel, simulate
from lcpersona.sim.sumo_bridge import SumoTraffic
from lcpersona.sim.sumo_net import Route, default_network, load_route
from lcpersona.sim.sumo_process import SUMO_CAR, TrafficDemand
from lcpersona.validation import check_closed_ranges

__all__ = ["EVENT_EXTRAS", "FOLLOWER_WINDOW", "DriveConfig", "DriveResult", "drive", "reference_drive"]

#: What a drive adds to each lane-change event's KPIs, in this order.
EVENT_EXTRAS = (
    *("max_abs_ay_lc", "E_ay_lc", "s_start", "x", "y", "min_ttc", "min_thw"),
    *("follower_decel", "follower_decel_observed"),
)
FOLLOWER_WINDOW = 3.0  # [s] after a change's end in which the follower's braking counts
FOLLOWER_AVERAGE = 5  # SUMO steps (0.5 s) over which a follower's braking is averaged
PATH_EVERY = 1.0  # [s] spacing of the ego path kept for the route map
#: The ego starts at the first free place past this station [m]: the inflow enters at the route's
#: start at its desired speed, and needs room to settle behind a slower ego.
START_STATION = 300.0
#: On a route that enters from an on-ramp the ego starts on the acceleration lane, past this station
#: [m] (its head), at ``start_speed`` or the ramp's limit, whichever is lower: it arrives from the
#: ramp, which is not driven.
ENTRY_START = 10.0
STANDSTILL_SPEED = 0.5  # [m/s] below this the ego stands (``longest_standstill``)


@dataclass(frozen=True, kw_only=True)
class DriveConfig:
    """What every drive of an evaluation shares.

    Attributes:
        net: SUMO network (None: the shipped default motorway).
        start_edge, end_edge: the route (both None: the network's longest path).
        demand: the background traffic.
        model: the ego's vehicle model: kinematic by default, as everywhere in lcpersona (the
            dynamic single track is selectable; docs/evaluation.md says where it still loses control).
        start_speed: the ego's speed when it starts [m/s].
        max_duration: a drive that has not reached the end after this long stops there [s].
        log_dir: SUMO's messages and warnings of every drive go to a file here (None: discarded).
        window: how a lane change's events are cut (:mod:`lcpersona.sim.kpi`): "motion" (default:
            from the start of the lateral motion to its end, the paper's reading) or "centre" (from
            0.1 m off the origin lane's centre to 0.1 m off the target's, lcpersona's before).
        keep_right_ttc: the decider's :attr:`~lcpersona.sim.scenario.DeciderConfig.keep_right_ttc`.
        wall_budget: a drive still running after this much wall time stops with "the drive stalled"
            [s] (one drive of the default route takes about 13 s on one core).
        reuse_path: Apollo's path reuse in lane follow (:attr:`~lcpersona.sim.simulation.SimConfig.reuse_path`).
    """

    net: Path | None = None
    start_edge: str | None = None
    end_edge: str | None = None
    demand: TrafficDemand = field(default_factory=TrafficDemand)
    model: VehicleModel = VehicleModel.KINEMATIC
    start_speed: float = 30.0
    max_duration: float = 1800.0
    log_dir: Path | None = None
    window: str = "motion"
    keep_right_ttc: float | None = None
    wall_budget: float = 900.0
    reuse_path: bool = True

    def __post_init__(self) -> None:
        if self.window not in WINDOWS:
            raise SimulationError(f"window must be one of {', '.join(WINDOWS)}. Got {self.window!r} instead.")
        ranges = (("start_speed", 0.0, 60.0), ("max_duration", 10.0, 36000.0), ("wall_budget", 1.0, 86400.0))
        if self.keep_right_ttc is not None and not 0.5 <= self.keep_right_ttc <= 120.0:
            raise SimulationError(f"keep_right_ttc must be in [0.5, 120] s. Got {self.keep_right_ttc!r} instead.")
        check_closed_ranges("DriveConfig", self, ranges, SimulationError)

    def route(self) -> Route:
        """The route (read once per process: every drive of an evaluation in a worker shares it)."""
        return _route(self.net or default_network(), self.start_edge, self.end_edge)


#: the lowest speed limit of a route ``evaluate`` drives [m/s]: it evaluates motorway lane changes
#: (a route whose lanes allow 0.5 m/s would take hours of simulated time per drive)
MIN_ROUTE_SPEED = 30.0 / 3.6


@functools.lru_cache(maxsize=4)
def _route(net: Path, start: str | None, end: str | None) -> Route:
    route = load_route(net, start, end)
    if route.speed_limit < MIN_ROUTE_SPEED:
        raise NetworkError(
            f"{net}: the route's lanes allow at most {route.speed_limit:g} m/s ({route.speed_limit * 3.6:.1f} km/h); "
            f"evaluate drives motorways and needs a limit of at least {MIN_ROUTE_SPEED * 3.6:.0f} km/h."
        )
    return route


@dataclass(frozen=True, eq=False)
class DriveResult:
    """The events (one dict each) and the run summary of one drive, and the ego's path (x, y every
    PATH_EVERY seconds) for maps; a drive with a live parameter source also keeps its whole
    :class:`~lcpersona.sim.simulation.SimResult` (``sim``, switches included)."""

    events: list[dict[str, Any]]
    run: dict[str, Any]
    path: np.ndarray
    sim: SimResult | None = None


def _sustained(accel: np.ndarray, ids: list[str]) -> np.ndarray:
    """The follower's acceleration averaged over FOLLOWER_AVERAGE steps of the same follower: R157's
    3 m/s^2 is a braking a driver has to make, not SUMO's one-step spikes (a truck's -4 m/s^2 for
    0.1 s, 0.4 m/s of speed, when its leader changes)."""
    n = accel.size
    out = accel.copy()
    for i in range(n):
        lo = max(i - FOLLOWER_AVERAGE + 1, 0)
        same = [k for k in range(lo, i + 1) if ids[k] == ids[i]]
        out[i] = float(np.mean(accel[same]))
    return out


def _ego_demand(gap: np.ndarray, v_f: np.ndarray, v_ego: np.ndarray) -> np.ndarray:
    """Per step: the most braking [m/s^2, >= 0] the ego can ask of the vehicle ``gap`` metres behind
    it through that vehicle's own car-following model (SUMO's cars' IDM,
    :data:`~lcpersona.sim.sumo_process.SUMO_CAR`: :func:`~lcpersona.safety.rules.model_braking`);
    0 where there is none. A follower braking harder brakes for something else: a slower car in the
    lane to its left that SUMO's drivers may not pass on the right, a car cutting in ahead of it, a
    cooperative lane change."""
    out = np.zeros(gap.shape, dtype=np.float64)
    for i in np.flatnonzero(np.isfinite(gap)):
        out[i] = model_braking(float(gap[i]), float(v_f[i]), float(v_ego[i]), SUMO_CAR)
    return out


def _longest_run(t: np.ndarray, flag: np.ndarray) -> float:
    """The longest stretch of time [s] over which ``flag`` holds at every sample."""
    best, since = 0.0, None
    for ti, f in zip(t, flag, strict=True):
        if f and since is None:
            since = ti
        elif not f and since is not None:
            best, since = max(best, float(ti - since)), None
    if since is not None:
        best = max(best, float(t[-1] - since))
    return best


def _window_min(t: np.ndarray, q: np.ndarray, t0: float, t1: float) -> float:
    sel = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    vals = q[sel]
    vals = vals[~np.isnan(vals)]
    return float(vals.min()) if vals.size else math.inf


def drive(
    params: StyleParams,
    seed: int,
    config: DriveConfig | None = None,
    *,
    route: Route | None = None,
    log_name: str | None = None,
    live: LiveParams | None = None,
    record: Path | None = None,
) -> DriveResult:
    """Drive ``params`` once from the route's start to its end in traffic seeded by ``seed``; with
    ``config.log_dir``, SUMO's log goes to ``log_name`` (default ``seed<seed>.log``) there; ``live``
    changes the parameters during the drive (:mod:`lcpersona.sim.live`); with ``record``, the
    drive's MCAP (:func:`lcpersona.recording.write_mcap`) is written to that file."""
    cfg = config or DriveConfig()
    route = route or cfg.route()
    sim_cfg = SimConfig(model=cfg.model, stop_when_done=False, reuse_path=cfg.reuse_path)
    veh = sim_cfg.vehicle_params
    sumo_log = cfg.log_dir / (log_name or f"seed{seed}.log") if cfg.log_dir is not None else None
    start = _start_on(route, cfg)
    with SumoTraffic(
        route, veh, demand=cfg.demand, seed=seed, log_path=sumo_log, wall_budget=cfg.wall_budget,
        ego_lane=start.lane,
    ) as traffic:  # fmt: skip
        s0 = traffic.start(speed=start.speed, min_start=start.station)
        scenario = Scenario(
            name=f"{route.net_path.name}:{route.edges[0]}->{route.edges[-1]}", road=route.road,
            speed_limit=route.speed_limit, duration=cfg.max_duration,
            ego=EgoSpec(lane=start.lane, s=s0, speed=traffic.start_speed, cruise=route.speed_limit), traffic=(),
            decider=DeciderConfig(
                keep_right_ttc=cfg.keep_right_ttc,
                follow_time_gap=FOLLOW_TIME_GAP,
                keep_right_lookahead=KEEP_RIGHT_LOOKAHEAD,
            ),
            source=str(route.net_path),
        )  # fmt: skip
        if isinstance(route.road.reference, PolylineLine):
            route.road.reference.seek(s0)  # the route is shared by the drives of a process
        result = simulate(params, scenario, sim_cfg, traffic=traffic, live=live)
    if record is not None:
        from lcpersona.recording import write_mcap

        write_mcap(result, record)
    tr = result.trace
    log = traffic.log.arrays()
    t_log = log["t"]
    follower = _sustained(np.nan_to_num(log["follower_accel"], nan=0.0), traffic.log.follower)
    behind_shadow = _sustained(np.nan_to_num(log["shadow_follower_accel"], nan=0.0), traffic.log.shadow_follower)
    # a follower's braking is the ego's doing up to what its car-following model asks for behind the
    # ego (averaged like the braking); the rest is another vehicle's
    for_ego = -_sustained(_ego_demand(log["follower_gap"], log["follower_v"], log["ego_v"]), traffic.log.follower)
    for_shadow = -_sustained(
        _ego_demand(log["shadow_follower_gap"], log["shadow_follower_v"], log["ego_v"]), traffic.log.shadow_follower
    )
    counted, counted_shadow = np.maximum(follower, for_ego), np.maximum(behind_shadow, for_shadow)

    def in_lane(lane: int, behind: np.ndarray, behind_its_shadow: np.ndarray) -> np.ndarray:
        return np.minimum(
            np.where(log["follower_lane"] == lane, behind, 0.0),
            np.where(log["shadow_lane"] == lane, behind_its_shadow, 0.0),
        )

    safety = monitor_run(result)
    events, incomplete = lane_change_events(result, until=safety.control_lost_at, window=cfg.window)
    t = tr["t"].to_numpy()
    own_ay = tr["a_y"].to_numpy() - tr["v"].to_numpy() ** 2 * route.road.reference.curvatures(tr["s"].to_numpy())
    rows: list[dict[str, Any]] = []
    for k, e in enumerate(events):
        i0 = int(np.searchsorted(t, e.t_start))
        row: dict[str, Any] = {"event": k, **e.as_dict()}
        i1 = int(np.searchsorted(t, e.t_end, side="right"))
        seg_t, seg_ay = t[i0:i1], own_ay[i0:i1]
        row["max_abs_ay_lc"] = float(np.max(np.abs(seg_ay)))
        row["E_ay_lc"] = float(np.sum(0.5 * (seg_ay[1:] ** 2 + seg_ay[:-1] ** 2) * np.diff(seg_t)))
        row["s_start"] = float(tr["s"].iloc[i0])
        row["x"], row["y"] = float(tr["x"].iloc[i0]), float(tr["y"].iloc[i0])
        row["min_ttc"] = _window_min(t_log, log["ttc"], e.t_start, e.t_end)
        row["min_thw"] = _window_min(t_log, log["thw"], e.t_start, e.t_end)
        # the braking of the vehicle behind in the target lane: behind the ego's shadow while its
        # body reaches over the line, then right behind the ego, up to FOLLOWER_WINDOW after the end
        t_until = e.t_end + FOLLOWER_WINDOW
        row["follower_decel"] = max(
            0.0, -_window_min(t_log, in_lane(e.to_lane, counted, counted_shadow), e.t_start, t_until)
        )
        row["follower_decel_observed"] = max(
            0.0, -_window_min(t_log, in_lane(e.to_lane, follower, behind_shadow), e.t_start, t_until)
        )
        rows.append(row)
    s = tr["s"].to_numpy()
    travel = float(t[-1] - t[0])
    distance = float(s[-1] - s[0])
    # simulate() stops once the planner's horizon reaches past the road's end (1 m slack)
    reached = bool(s[-1] >= route.road.length - path_horizon(scenario.ego.cruise) - 1.0)
    step = max(round(PATH_EVERY / sim_cfg.control_dt), 1)
    run = {
        "n_lane_changes": len(events),
        "incomplete": incomplete,
        "collisions": len(traffic.collisions),
        "collision_with": ",".join(v for _, v in traffic.collisions),
        "offroad": int(safety.offroad),
        "loss_of_control": int(safety.loss_of_control),
        "r79_violations": safety.r79_violations,
        # the vehicle SUMO sees right behind the ego, as ``follower_decel`` of the events (the monitor's
        # own count follows the vehicle that was behind at the start, wherever it goes)
        "follower_decel_over_3": sum(1 for r in rows if r["follower_decel"] > R79_DECELERATION),
        "first_violation": safety.first_violation,
        "sumo_collisions": traffic.sumo_collisions,
        "traffic_collisions": traffic.traffic_collisions,
        "travel_time": travel,
        "distance": distance,
        "mean_speed": distance / travel if travel > 0 else math.nan,
        "reached_end": reached,
        "longest_standstill": _longest_run(t, tr["v"].to_numpy() < STANDSTILL_SPEED),
        "min_ttc": float(np.min(log["ttc"])) if t_log.size else math.inf,
        "min_thw": float(np.min(log["thw"])) if t_log.size else math.inf,
        "max_follower_decel": max(0.0, -float(follower.min())) if t_log.size else 0.0,
        "max_abs_ay": float(np.max(np.abs(tr["a_y"].to_numpy()))),
        "plan_failures": result.plan_failures,
        "plan_cycles": result.plan_cycles,
        "paths_reused": result.paths_reused,
        "aborts": result.aborts,
        "max_vehicles_seen": traffic.max_vehicles,
        **traffic.counts.as_dict(),
        "start_s": s0,
        "wall_time": result.wall_time,
    }
    return DriveResult(rows, run, tr[["x", "y"]].to_numpy()[::step], result if live is not None else None)


@dataclass(frozen=True)
class _Start:
    """Where a drive of a route starts: the lane, the first station it may start at [m] and the speed
    [m/s]."""

    lane: int
    station: float
    speed: float


def _start_on(route: Route, cfg: DriveConfig) -> _Start:
    """The start of the ego's drives and of SUMO's reference car: on a route entering from an on-ramp,
    the acceleration lane from ENTRY_START at no more than the ramp's limit; else lane 0 from
    START_STATION at the config's start speed."""
    if route.road.entry_end is not None:
        return _Start(-1, ENTRY_START, min(cfg.start_speed, route.entry_speed or cfg.start_speed))
    return _Start(0, START_STATION, cfg.start_speed)


def reference_drive(seed: int, config: DriveConfig | None = None) -> dict[str, Any]:
    """SUMO's own car (LC2013, the ego's size, the limit as its desired speed) from the ego's start
    (on an entering route: the acceleration lane) to the route's end in the traffic of ``seed``: its
    lane changes between through lanes per km, beside the decider's."""
    cfg = config or DriveConfig()
    route = cfg.route()
    veh = SimConfig(model=cfg.model).vehicle_params
    # where the ego starts (it started on the carriageway at START_STATION before, and found no gap
    # there in dense traffic on a short entering route: random 36 at density 30)
    start = _start_on(route, cfg)
    if isinstance(route.road.reference, PolylineLine):
        route.road.reference.seek(start.station)
    ref = SumoTraffic(route, veh, demand=cfg.demand, seed=seed, ego_lane=start.lane).drive_reference(
        speed=start.speed, min_start=start.station, max_duration=cfg.max_duration
    )
    return {
        "seed": seed, "lane_changes": ref.lane_changes, "distance": ref.distance, "travel_time": ref.travel_time,
        "changes_per_km": ref.changes_per_km, "start_s": ref.start_s,
    }  # fmt: skip
