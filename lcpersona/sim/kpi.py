"""Lane-change events, per-event KPIs, run validity.

Event convention (ours; no standard exists): an event is a crossing of a lane boundary by the
ego's reference point. Two windows (``window``):

- ``"centre"`` (the default here, the dataset's): from the last instant before the crossing where
  the ego is within eps = 0.1 m of the origin-lane centre to the first instant after it where it is
  within eps of the target-lane centre;
- ``"motion"`` (the system-level evaluation's, the paper's Fig. 2 reading: the manoeuvre from the
  start of the lateral motion to its end): from the last instant before the crossing where the
  lateral speed |dl/dt| is at most MOTION_SPEED to the first instant after it, in the target lane,
  where it is again. The centre window starts and ends while the car still moves sideways (at
  0.2-1 m/s), so it leaves out part of the manoeuvre's acceleration: docs/evaluation.md measures how much.

E_q = integral of q(t)^2 over [t_start, t_end] (trapezoid rule).

A change still under way when the run ends (its last crossing, begun at most ``MAX_CHANGE_TIME``
before the end of the trace and not settled when the trace stops) is **censored**: it is left out
of the events and is not an incomplete change (``censor_end=True``, the default of
:func:`measure_kpis`). The run's window cut it short; the change did not fail. Counting it as
incomplete makes the slowest behaviours invalid exactly because they are slow: a conservative
style that waits for a gap and then changes for 8 s is still changing when a 40 s scenario ends
(docs/dataset.md). ``censor_end=False`` keeps the earlier rule (every unsettled crossing is
incomplete).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt

from lcpersona.safety.monitor import MAX_SIDESLIP, SafetyReport, monitor_run
from lcpersona.sim.simulation import SimResult

__all__ = [
    "EPS",
    "HELD_HEADWAY",
    "KPI_NAMES",
    "MAX_CHANGE_TIME",
    "MAX_STABLE_SIDESLIP",
    "MOTION_SPEED",
    "WINDOWS",
    "LaneChangeEvent",
    "RunReport",
    "free_speed_at_end",
    "lane_change_events",
    "measure_kpis",
]

EPS = 0.1  # [m]
MOTION_SPEED = 0.05  # [m/s] the lateral speed under which the "motion" window's car is not moving sideways
#: The longest a change may have been under way when the trace ends to be censored rather than
#: incomplete [s]: half as long again as the longest per-run mean T_lc of any valid run of the
#: default sweep (10.1 s, docs/dataset.md), so a car that straddles the lane line for longer is
#: still an incomplete change.
MAX_CHANGE_TIME = 15.0
#: A vehicle ahead within this time gap [s] holds the ego to its speed at the end of a run
#: (:func:`free_speed_at_end`): about the 2-3 s at which the speed plan begins to follow a lead.
HELD_HEADWAY = 3.0
WINDOWS = ("centre", "motion")
#: Sideslip beyond which a run leaves the stable region [rad] (the safety monitor's).
MAX_STABLE_SIDESLIP = MAX_SIDESLIP
#: Per-event KPIs, in the order of the paper's clustering features.
KPI_NAMES: tuple[str, ...] = (
    "T_lc",
    "max_abs_ax",
    "E_ax",
    "max_abs_ay",
    "E_ay",
    "max_abs_dsw",
    "E_dsw",
    "max_abs_r",
    "E_r",
)
SIGNALS = {"ax": "a_x", "ay": "a_y", "dsw": "delta_sw", "r": "r"}
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class LaneChangeEvent:
    """One lane change: times [s], lanes, and the KPIs (units: s, m/s^2, m^2/s^3, rad, rad^2 s,
    rad/s, rad^2/s)."""

    t_start: float
    t_end: float
    from_lane: int
    to_lane: int
    T_lc: float
    max_abs_ax: float
    E_ax: float
    max_abs_ay: float
    E_ay: float
    max_abs_dsw: float
    E_dsw: float
    max_abs_r: float
    E_r: float

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


@dataclass(frozen=True)
class RunReport:
    """Events of a run, their means, whether the run is a valid sample (with a reason), and the
    safety monitor's report."""

    events: tuple[LaneChangeEvent, ...]
    valid: bool
    invalid_reason: str
    summary: dict[str, float]
    tracking: dict[str, float]
    safety: SafetyReport | None = None


def _integral(t: FloatArray, q: FloatArray) -> float:
    return float(np.sum(0.5 * (q[1:] ** 2 + q[:-1] ** 2) * np.diff(t)))


def lane_change_events(
    result: SimResult,
    eps: float = EPS,
    *,
    until: float = math.inf,
    window: str = "centre",
    censor_end: bool = False,
) -> tuple[list[LaneChangeEvent], int]:
    """The completed events and the number of incomplete ones (a crossing without a start or end),
    cut by ``window`` (see the module docstring). Only the trace before ``until`` [s] counts (after a
    loss of control nothing is a lane change). ``censor_end``: a change the end of the trace cut
    short is neither an event nor incomplete (module docstring)."""
    events, incomplete, _ = _events(result, eps, until=until, window=window, censor_end=censor_end)
    return events, incomplete


def _events(
    result: SimResult, eps: float, *, until: float, window: str, censor_end: bool
) -> tuple[list[LaneChangeEvent], int, int]:
    """(events, incomplete, censored): see :func:`lane_change_events`."""
    if window not in WINDOWS:
        raise ValueError(f"window must be one of {', '.join(WINDOWS)}. Got {window!r} instead.")
    tr = result.trace
    if math.isfinite(until):
        tr = tr[tr["t"] < until]
    t = tr["t"].to_numpy()
    l = tr["l"].to_numpy()
    w = result.scenario.road.lane_width
    lane_pos = np.floor(l / w + 0.5).astype(int)
    crossings = np.flatnonzero(np.diff(lane_pos) != 0)
    still = np.abs(np.gradient(l, t)) <= MOTION_SPEED if window == "motion" and t.size > 1 else None
    events: list[LaneChangeEvent] = []
    incomplete = censored = 0
    prev_end = 0
    for n, c in enumerate(crossings):
        a, b = int(lane_pos[c]), int(lane_pos[c + 1])
        nxt = int(crossings[n + 1]) + 1 if n + 1 < len(crossings) else len(l)
        if still is None:
            near_a = np.flatnonzero(np.abs(l[prev_end : c + 1] - a * w) < eps)
            near_b = np.flatnonzero(np.abs(l[c + 1 : nxt] - b * w) < eps)
        else:
            near_a = np.flatnonzero(still[prev_end : c + 1])
            near_b = np.flatnonzero(still[c + 1 : nxt] & (lane_pos[c + 1 : nxt] == b))
        if near_a.size == 0 or near_b.size == 0:
            began = t[prev_end + int(near_a[-1])] if near_a.size else -math.inf
            if censor_end and near_a.size and nxt == len(l) and t[-1] - began <= MAX_CHANGE_TIME:
                censored += 1  # still under way when the trace ends
            else:
                incomplete += 1
            continue
        i0 = prev_end + int(near_a[-1])
        i1 = int(c) + 1 + int(near_b[0])
        prev_end = i1
        sl = slice(i0, i1 + 1)
        kp: dict[str, float] = {"T_lc": float(t[i1] - t[i0])}
        for short, col in SIGNALS.items():
            q = tr[col].to_numpy()[sl]
            kp[f"max_abs_{short}"] = float(np.max(np.abs(q)))
            kp[f"E_{short}"] = _integral(t[sl], q)
        events.append(LaneChangeEvent(t_start=float(t[i0]), t_end=float(t[i1]), from_lane=a, to_lane=b, **kp))
    return events, incomplete, censored


def free_speed_at_end(result: SimResult) -> float:
    """The speed the ego is free to drive when the run ends [m/s]: its cruise speed, or the speed of
    a slower vehicle ahead in its lane within ``HELD_HEADWAY`` seconds (bumper to bumper, at the
    ego's final speed) in the last planning snapshot. A run that ends while the ego closes on a
    slower car before passing it (a stated lower cruise speed makes the shipped weave end so) is
    held by traffic, not failing to track its speed."""
    tr = result.trace
    cruise = float(result.scenario.ego.cruise)
    if not result.snapshots or tr.empty:
        return cruise
    veh = result.vehicle
    es = float(tr["s"].iloc[-1]) + veh.center_offset
    el, ev = float(tr["l"].iloc[-1]), float(tr["v"].iloc[-1])
    free = cruise
    for o in result.snapshots[-1][1]:
        if abs(o.l - el) >= (veh.width + o.width) / 2 or o.s < es:
            continue
        gap = o.s - es - (o.length + veh.length) / 2
        if gap <= max(ev, 1.0) * HELD_HEADWAY:
            free = min(free, max(o.v, 0.0))
    return free


def measure_kpis(
    result: SimResult, *, min_lane_changes: int = 1, eps: float = EPS, censor_end: bool = True
) -> RunReport:
    """Events, KPI means and validity. Reasons, checked in this order: the safety monitor's
    (:func:`lcpersona.safety.monitor.monitor_run`) collision, road-boundary violation (a footprint
    corner past the road edge), loss of control (beyond the tyre limit |a_y| > mu g, unstable
    sideslip, heading error) and lane changes inside UN R79's critical distance; then planning
    failure (cycles on a fallback plan), no lane change, incomplete lane change, speed-tracking
    failure (off the plan by over 1 m/s, or ending below 90 % of the speed it is free to drive,
    :func:`free_speed_at_end`), repeated corrections (aborts beyond the ones the scenario forces, ``forced_aborts``).
    A change the end of the run cut short is censored (module docstring; ``censor_end=False``
    counts it as incomplete, the earlier rule); ``summary["censored"]`` counts them."""
    tr = result.trace
    safety = monitor_run(result)
    until = safety.control_lost_at
    events, incomplete, censored = _events(
        result, eps, until=until, window="centre", censor_end=censor_end and not math.isfinite(until)
    )
    reason = ""
    if safety.collision:
        reason = f"collision with {safety.collision_with} at t = {safety.collision_at:.2f} s"
    elif safety.offroad:
        reason = f"road-boundary violation at t = {safety.offroad_at:.2f} s"
    elif safety.loss_of_control:
        reason = safety.loss_of_control_reason
    elif safety.r79_violations:
        reason = f"{safety.r79_violations} lane change(s) inside UN R79's critical distance"
    l = tr["l"].to_numpy()
    if not reason and result.plan_failures:
        reason = f"planning failure ({result.plan_failures} of {result.plan_cycles} cycles on a fallback plan)"
    if not reason and len(events) + incomplete < min_lane_changes:
        reason = "no lane change" + (f" (and {censored} cut short by the end of the run)" if censored else "")
    if not reason and incomplete:
        reason = f"incomplete lane change ({incomplete} of {len(events) + incomplete})"
    v = tr["v"].to_numpy()
    v_err = np.abs(tr["v_ref"].to_numpy() - v)
    free = free_speed_at_end(result)
    if not reason and (v_err.max() > 1.0 or v[-1] < 0.9 * free):
        reason = f"speed-tracking failure (max |v_ref - v| = {v_err.max():.2f} m/s, final v = {v[-1]:.1f} m/s)"
        if free < result.scenario.ego.cruise:
            reason = reason[:-1] + f", held to {free:.1f} m/s by the vehicle ahead)"
    if not reason and result.aborts > result.scenario.forced_aborts:
        reason = f"repeated corrections ({result.aborts} aborted lane change(s))"
    summary: dict[str, float] = {"n_lane_changes": float(len(events)), "censored": float(censored)}
    for k in KPI_NAMES:
        vals = [getattr(e, k) for e in events]
        summary[f"{k}_mean"] = float(np.mean(vals)) if vals else float("nan")
    summary["max_abs_ay"] = float(max((e.max_abs_ay for e in events), default=float("nan")))
    # run-level longitudinal behaviour (where the speed weights and bounds act outside the changes)
    a_x = tr["a_x"].to_numpy()
    summary["min_a_x"] = float(a_x.min())
    summary["max_a_x"] = float(a_x.max())
    target = 0.98 * min(result.scenario.ego.cruise, result.scenario.speed_limit)
    below = np.flatnonzero(v < target)
    t_arr = tr["t"].to_numpy()
    if below.size == 0:
        summary["t_cruise"] = 0.0  # at cruise all the time
    elif below[-1] + 1 < len(v):
        summary["t_cruise"] = float(t_arr[below[-1] + 1])  # when it last reached cruise speed
    else:
        summary["t_cruise"] = float("nan")  # ends below it
    tracking = {
        "max_lateral_error": float(np.max(np.abs(tr["l_ref"].to_numpy() - l))),
        "rms_lateral_error": float(np.sqrt(np.mean((tr["l_ref"].to_numpy() - l) ** 2))),
        "max_speed_error": float(v_err.max()),
    }
    return RunReport(tuple(events), not reason, reason, summary, tracking, safety)
