"""The validity monitor: what happened in a run, judged the same way for every simulator.

Every closed-loop run (``drive``, the sweep and the sensitivity analysis, ``evaluate`` in SUMO
traffic, CommonRoad drives, ``stress``) is judged by :func:`monitor_run` on what was recorded:

- **collision**: the ego's footprint (oriented box, :mod:`lcpersona.safety.geometry`) overlaps a
  recorded vehicle's at a control step, or the traffic model reported one from its own footprints
  or occupancies (SUMO, CommonRoad);
- **offroad**: a corner of the ego's footprint past the road's outer lane edges;
- **loss of control**: above :data:`CONTROL_CHECK_SPEED`, a sideslip past :data:`MAX_SIDESLIP` or a
  heading against the road past :data:`MAX_HEADING_ERROR`; at any speed |a_y| above mu g of the chassis;
- **r79_violations**: lane changes that started with a vehicle approaching in the target lane
  closer than UN R79's critical distance (:func:`lcpersona.safety.rules.r79_critical_distance`);
- **follower_decel_over_3**: lane changes after which the vehicle behind the ego in the target lane
  braked harder than 3 m/s^2 from the start of the change to FOLLOWER_WINDOW after its end (R157);
- and the figures ``min_ttc_s`` and ``min_thw_s`` to the vehicle ahead, ``max_follower_decel`` of
  the vehicle behind, ``max_jerk`` of the ego's longitudinal acceleration.

After a loss of control nothing is a lane change: :attr:`SafetyReport.control_lost_at` bounds the
events :func:`lcpersona.sim.kpi.lane_change_events` extracts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from lcpersona.safety.geometry import body_center, box_corners, boxes_overlap
from lcpersona.safety.rules import R79_DECELERATION, r79_critical_distance

if TYPE_CHECKING:
    from lcpersona.sim.simulation import SimResult
    from lcpersona.sim.traffic import VehicleSnapshot

__all__ = [
    "CONTROL_CHECK_SPEED",
    "FOLLOWER_WINDOW",
    "MAX_HEADING_ERROR",
    "MAX_SIDESLIP",
    "SafetyReport",
    "follower_events",
    "monitor_run",
]

FloatArray = npt.NDArray[np.float64]

#: Sideslip of the centre of gravity beyond which the car has left the stable region [rad] (about
#: 5.7 deg; a motorway lane change stays below 0.02 rad: docs/simulation.md).
MAX_SIDESLIP = 0.1
#: Heading against the road beyond which the car is no longer driving along it [rad] (about 29 deg;
#: a lane change at 10 m/s and 2 s turns the car by at most 0.3 rad).
MAX_HEADING_ERROR = 0.5
#: Below this speed [m/s] sideslip and heading are geometry (a pull-out from standstill), not a skid.
CONTROL_CHECK_SPEED = 10.0
#: How long after a lane change's end the follower's braking still counts [s].
FOLLOWER_WINDOW = 3.0


@dataclass(frozen=True)
class SafetyReport:
    """The monitor's verdict on one run (``safety`` in ``drive --json``).

    Attributes:
        collision, offroad, loss_of_control: the three flags.
        collision_with: the first vehicle hit ("" if none); first_violation: "what at t = ... s".
        min_ttc_s, min_thw_s: smallest time to collision and time headway to the vehicle ahead [s]
            (inf: never closing / nothing ahead).
        max_follower_decel: hardest braking of the vehicle right behind the ego [m/s^2, >= 0].
        r79_violations: lane changes started inside UN R79's critical distance.
        follower_decel_over_3: lane changes after which the target-lane follower braked > 3 m/s^2.
        max_jerk: largest |d a_x / dt| of the ego [m/s^3] (100 Hz differences).
        collision_at, offroad_at, control_lost_at: when each first happened [s] (inf: never).
        loss_of_control_reason: what was lost ("beyond the tyre limit (...)", "unstable sideslip
            (...)", "heading error (...)").
    """

    collision: bool
    offroad: bool
    loss_of_control: bool
    min_ttc_s: float
    min_thw_s: float
    max_follower_decel: float
    r79_violations: int
    follower_decel_over_3: int
    max_jerk: float
    collision_with: str = ""
    first_violation: str = ""
    collision_at: float = math.inf
    offroad_at: float = math.inf
    control_lost_at: float = math.inf
    loss_of_control_reason: str = ""

    @property
    def safe(self) -> bool:
        """No collision, no off-road excursion, no loss of control, no R79 violation."""
        return not (self.collision or self.offroad or self.loss_of_control or self.r79_violations)

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in out.items()}


def _first(mask: npt.NDArray[np.bool_]) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


def _changes(lane: npt.NDArray[np.int64], target: npt.NDArray[np.int64]) -> list[tuple[int, int, int]]:
    """(start index, end index, target lane) of every lane change the decider made: from the step the
    target lane differs from the lane to the step it no longer does."""
    changing = target != lane
    out: list[tuple[int, int, int]] = []
    k, n = 0, len(lane)
    while k < n:
        if changing[k]:
            j = k
            while j + 1 < n and changing[j + 1] and target[j + 1] == target[k]:
                j += 1
            out.append((k, j, int(target[k])))
            k = j + 1
        else:
            k += 1
    return out


def _at(snaps: Sequence[tuple[float, Sequence[VehicleSnapshot]]], times: FloatArray, t: float) -> int:
    return min(int(np.searchsorted(times, t - 1e-9)), len(snaps) - 1)


def follower_events(
    snaps: Sequence[tuple[float, Sequence[VehicleSnapshot]]],
    changes: Sequence[tuple[float, float, float, float]],
    lane_width: float,
) -> list[float]:
    """For each lane change (t_start, t_end, target-lane centre l, ego centre station at the start),
    the hardest braking [m/s^2, >= 0] of the vehicle the ego cuts in front of (the nearest one behind
    it in the target lane at the start) from the start to FOLLOWER_WINDOW after the end."""
    times = np.array([t for t, _ in snaps], dtype=np.float64)
    out = []
    for t0, t1, l_target, s_ego in changes:
        k0 = _at(snaps, times, t0)
        rear = [o for o in snaps[k0][1] if abs(o.l - l_target) < lane_width / 2 and o.s < s_ego]
        behind = {max(rear, key=lambda o: o.s).name} if rear else set()
        worst = 0.0
        for t, others in snaps[k0:]:
            if t > t1 + FOLLOWER_WINDOW:
                break
            for o in others:
                if o.name in behind:
                    worst = max(worst, -o.a)
        out.append(worst)
    return out


def monitor_run(result: SimResult, *, external_collisions: Sequence[tuple[float, str]] = ()) -> SafetyReport:
    """The monitor's verdict on ``result`` (see the module docstring). ``external_collisions`` are
    (t, vehicle) collisions the traffic model found with its own footprints (SUMO, CommonRoad)."""
    tr = result.trace
    veh = result.vehicle
    road = result.scenario.road
    t = tr["t"].to_numpy()
    x, y, yaw = tr["x"].to_numpy(), tr["y"].to_numpy(), tr["heading"].to_numpy()
    s, l, v = tr["s"].to_numpy(), tr["l"].to_numpy(), tr["v"].to_numpy()
    violations: list[tuple[float, str]] = []

    # collision: the ego's box against every recorded vehicle's, every control step
    cx, cy = body_center(x, y, yaw, veh.center_offset)
    mine = box_corners(cx, cy, yaw, veh.length, veh.width)
    hit_t, hit_with = math.inf, ""
    for name, (length, width) in result.traffic_sizes.items():
        col = f"H_{name}"
        heading = tr[col].to_numpy() if col in tr else np.zeros(len(t))
        near = (np.abs(tr[f"X_{name}"].to_numpy() - cx) < 30.0) & (np.abs(tr[f"Y_{name}"].to_numpy() - cy) < 30.0)
        if not near.any():
            continue
        idx = np.flatnonzero(near)
        theirs = box_corners(
            tr[f"X_{name}"].to_numpy()[idx], tr[f"Y_{name}"].to_numpy()[idx], heading[idx], length, width
        )
        k = _first(boxes_overlap(mine[idx], theirs))
        if k is not None and t[idx[k]] < hit_t:
            hit_t, hit_with = float(t[idx[k]]), name
    for tc, name in list(result.collisions) + list(external_collisions):
        if tc < hit_t:
            hit_t, hit_with = float(tc), name
    if math.isfinite(hit_t):
        violations.append((hit_t, f"collision with {hit_with}"))

    # off-road: any footprint corner past the outer lane edges at that corner's own station (an
    # acceleration lane's edge up to its end: a car pulling out at its end has its rear corner over
    # the lane's last metres while its front is already beside the narrowed road)
    psi = yaw - road.reference.headings(s)
    psi = (psi + math.pi) % (2.0 * math.pi) - math.pi
    # the footprint in the road's frame: (station, offset) of each corner
    s_c, l_c = body_center(s, l, psi, veh.center_offset)
    box = box_corners(s_c, l_c, psi, veh.length, veh.width)
    corners = box[..., 1]
    lo, hi = road.edges_at(box[..., 0])
    k_off = _first(np.any((corners < lo - 1e-6) | (corners > hi + 1e-6), axis=1))
    if k_off is not None:
        violations.append((float(t[k_off]), "off the road"))

    # loss of control
    fast = v > CONTROL_CHECK_SPEED
    beta = np.abs(tr["beta"].to_numpy())
    a_y = np.abs(tr["a_y"].to_numpy())
    lost = (fast & ((beta > MAX_SIDESLIP) | (np.abs(psi) > MAX_HEADING_ERROR))) | (a_y > result.friction_limit)
    k_lost = _first(lost)
    lost_at = math.inf
    why = ""
    if k_lost is not None:
        lost_at = float(t[k_lost])
        if a_y[k_lost] > result.friction_limit:
            why = f"beyond the tyre limit (|a_y| = {a_y[k_lost]:.2f} m/s^2 > mu g = {result.friction_limit:.2f} m/s^2"
        elif beta[k_lost] > MAX_SIDESLIP:
            why = f"unstable sideslip (|beta| = {beta[k_lost]:.3f} rad > {MAX_SIDESLIP} rad"
        else:
            why = f"heading error (|psi| = {abs(psi[k_lost]):.3f} rad > {MAX_HEADING_ERROR} rad"
        why += f" at t = {lost_at:.2f} s)"
        violations.append((lost_at, f"loss of control: {why}"))

    # jerk
    a_x = tr["a_x"].to_numpy()
    max_jerk = float(np.max(np.abs(np.diff(a_x) / np.diff(t)))) if len(t) > 1 else 0.0

    # traffic around the ego: from the snapshots the closed loop planned with
    snaps = result.snapshots
    min_ttc = min_thw = math.inf
    max_foll = 0.0
    r79 = 0
    over3 = 0
    if snaps:
        times = np.array([ts for ts, _ in snaps], dtype=np.float64)
        k_of = np.minimum(np.searchsorted(t, times - 1e-9), len(t) - 1)
        half_w = veh.width / 2
        for (_, others), k in zip(snaps, k_of, strict=True):
            es, el, ev = s[k] + veh.center_offset, l[k], v[k]
            lead_gap, lead_v, foll_a = math.inf, 0.0, 0.0
            foll_gap = math.inf
            for o in others:
                if abs(o.l - el) >= half_w + o.width / 2:
                    continue
                gap = abs(o.s - es) - (o.length + veh.length) / 2
                if o.s >= es and gap < lead_gap:
                    lead_gap, lead_v = gap, o.v
                elif o.s < es and gap < foll_gap:
                    foll_gap, foll_a = gap, o.a
            if math.isfinite(lead_gap):
                if ev - lead_v > 1e-3:
                    min_ttc = min(min_ttc, max(lead_gap, 0.0) / (ev - lead_v))
                if ev > 1.0:
                    min_thw = min(min_thw, max(lead_gap, 0.0) / ev)
            max_foll = max(max_foll, -foll_a)
        lane = tr["lane"].to_numpy().astype(np.int64)
        target = tr["target_lane"].to_numpy().astype(np.int64)
        spans = []
        for i0, i1, tl in _changes(lane, target):
            if t[i0] >= lost_at:
                continue
            lo_t, hi_t = road.lane_bounds(tl)
            k = _at(snaps, times, float(t[i0]))
            es, ev = s[i0] + veh.center_offset, v[i0]
            for o in snaps[k][1]:
                if lo_t <= o.l < hi_t and o.s < es and o.v > ev:
                    gap = es - o.s - (o.length + veh.length) / 2
                    if gap < r79_critical_distance(o.v, ev):
                        r79 += 1
                        violations.append((float(t[i0]), f"lane change inside R79's critical distance of {o.name}"))
                        break
            spans.append((float(t[i0]), float(t[i1]), road.lane_center(tl), float(es)))
        over3 = sum(d > R79_DECELERATION for d in follower_events(snaps, spans, road.lane_width))
    first = min(violations, default=None)
    return SafetyReport(
        collision=math.isfinite(hit_t),
        offroad=k_off is not None,
        loss_of_control=k_lost is not None,
        min_ttc_s=min_ttc,
        min_thw_s=min_thw,
        max_follower_decel=max_foll,
        r79_violations=r79,
        follower_decel_over_3=int(over3),
        max_jerk=max_jerk,
        collision_with=hit_with,
        first_violation="" if first is None else f"{first[1]} at t = {first[0]:.2f} s",
        collision_at=hit_t,
        offroad_at=float(t[k_off]) if k_off is not None else math.inf,
        control_lost_at=lost_at,
        loss_of_control_reason=why if k_lost is not None else "",
    )
