"""Merging from a lane that ends (an acceleration lane): which gap of the target lane to aim for,
and the speed that brings the car beside it.

A driver on an acceleration lane does not wait for a gap to come to them: they pick one in the lane
they merge into and match its position and speed, then change. lcpersona's decider does the same
while the change is refused (:meth:`lcpersona.sim.decider.LaneChangeDecider.update`):

1. the gaps of the target lane are the stretches between consecutive vehicles there (and the open
   stretches ahead of the first and behind the last), each moving at the mean speed of the two
   vehicles that bound it (the one that does, for an open stretch; the ego's speed for an empty lane);
2. in a gap between two vehicles the car aims for the place, of ``PLACES`` along it, that the same
   admission rules that decide the change itself (:func:`lcpersona.safety.rules.admit`: Apollo's
   gaps, UN R79 / R157 behind, RSS ahead) admit nearest to the car, else the place with the largest
   margin (:func:`_place`); at an open end, one ``OPEN_HEADWAY`` from its vehicle;
3. a gap no place of which is admitted is still aimed for as *cooperative* when a driver behind it
   could open it and it is at least the car's length plus ``COOP_GAP`` long (that driver is asked
   to, by the decider); it counts ``COOP_PENALTY`` metres further away;
4. a gap is reachable when the car can come beside its place before the lane ends with room left
   for the change (``MERGE_ROOM``) at ``ALIGN_SPEED`` of relative speed at most; a gap between two
   vehicles the car is already beside always is. A gap ahead out of reach is dropped; one behind is
   the last resort (``late``, ``LATE_PENALTY`` metres further);
5. the nearest gap so counted is chosen (ties: the one ahead; the gap of the last cycle unless
   another is ``STICKY`` metres nearer), and the car's reference speed becomes the gap's speed plus
   ``d / ALIGN_TIME`` (``d``: the place ahead of the car, so it closes in over about ALIGN_TIME
   seconds; at most ALIGN_SPEED faster than the gap, half of it slower: falling back far below the
   flow would make the cars behind close in), within [0, the road's limit].

6. while the car is more than ``CATCH_UP`` below its merge speed and its lane's end is still beyond
   the room it brakes in for it (:func:`stop_room`; no stop wall yet), its speed plan tracks that
   speed at least as firmly as the paper's firmest preset does (:func:`catch_up_weights`:
   aggressive L1's speed weights; the style's acceleration bounds a_min / a_max and its path
   weights stay; :func:`catching_up`). A car braking for the end, or standing at it, pulls out with
   its own weights (``Planner._near_lane_end``, whichever lane it plans in). A
   lane that ends leaves a gentle style too little time: conservative's weights reach about
   1 m/s^2 of its 2.5 allowed, so on a 155 m acceleration lane entered at 22 m/s it stays short of
   the 25 m/s a driver behind asks for until it has to brake for the end, and then waits at the
   end for a gap it can enter from rest (docs/evaluation.md, random 24). Reaching the flow's speed
   is part of merging, not a matter of taste; how the car changes lanes stays the style's.

No gap at all: no merge speed; the car keeps its speed and brakes for the end of its lane once it
is within :func:`stop_room`, and waits there. The admission alone decides when the change starts:
the merge speed only brings the car to where the admission will hold.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lcpersona.params import PAPER_TABLE, Level, Style, StyleParams
from lcpersona.safety.rules import admit
from lcpersona.sim.traffic import VehicleSnapshot

__all__ = [
    "ALIGN_SPEED",
    "ALIGN_TIME",
    "CATCH_UP",
    "LANE_END_DECELERATION",
    "LANE_END_MARGIN",
    "MERGE_ROOM",
    "PULL_OUT_ROOM",
    "Gap",
    "catch_up_weights",
    "catching_up",
    "choose_gap",
    "stop_room",
]  # fmt: skip

#: The time over which the car closes in on its gap's centre [s].
ALIGN_TIME = 4.0
#: The largest relative speed at which the car closes in on a gap [m/s].
ALIGN_SPEED = 8.0
#: The time the change itself needs after the car is beside its gap [s] (a lane change of the
#: paper's presets takes 2.3-7.8 s; its first half takes the car over the line).
MERGE_ROOM = 2.5
#: Gaps further than this from the car are not considered [m].
SEARCH = 150.0
#: How much nearer [m] another gap must be to replace the one the car is aiming for.
STICKY = 30.0
#: A gap the admission refuses is still aimed for when its rear driver can open it (it is asked
#: to, :meth:`lcpersona.sim.sumo_bridge.SumoTraffic.yield_to`, as SUMO's drivers open gaps for
#: merging cars) and it is at least the car's length plus this long [m]: Apollo's 10 m ahead and some
#: room behind; such a gap counts this many metres further away than it is, so that a gap that is
#: already open wins.
COOP_GAP = 15.0
COOP_PENALTY = 60.0
#: A gap behind the car that it cannot drop back to before its lane ends (at ALIGN_SPEED, with
#: MERGE_ROOM left) is still its last resort when no other gap is in reach: the car slows towards
#: it (and stops at the lane's end, :func:`stop_room`, if it has not merged by then) rather than
#: keep its speed beside a lane it cannot enter. Such a gap counts this many metres further away.
LATE_PENALTY = 1000.0
#: Below this room to the lane's end the car brakes for it (:func:`stop_room`): a steady stop at
#: LANE_END_DECELERATION [m/s^2] (a firm stop for any style) plus LANE_END_MARGIN [m].
LANE_END_DECELERATION = 4.0
LANE_END_MARGIN = 10.0
#: A car that has not merged stops this much further back than the speed plan's STOP_GAP before its
#: lane's end [m] (:meth:`lcpersona.sim.planner.Planner._lane_end_wall`), so that its path from a
#: standstill can still clear the end: from rest every preset needs 9-10 m ahead of its front bumper
#: (3.5 m lanes) to 12 m (3.75 m lanes) to move out at all, and STOP_GAP alone leaves it about 9.
PULL_OUT_ROOM = 6.0
#: A car more than this below its merge speed [m/s] closes in with the firmest preset's speed
#: weights (:func:`catch_up_weights`).
CATCH_UP = 0.5
_FIRMEST = PAPER_TABLE[Style.AGGRESSIVE, Level.L1]
#: Positions along a gap between two vehicles at which the admission is tried (:func:`_place`).
PLACES = 9
#: An open end of a gap (ahead of the foremost vehicle, behind the rearmost) is this time headway
#: from its one vehicle [s].
OPEN_HEADWAY = 1.5


@dataclass(frozen=True)
class Gap:
    """The gap aimed for: its centre's station [m] and speed [m/s], the vehicles that bound it
    (front and rear; "" for an open end), and the car's reference speed to close in on it [m/s]."""

    center: float
    speed: float
    front: str
    rear: str
    merge_speed: float
    cooperative: bool = False
    late: bool = False


def choose_gap(
    ego_s: float, ego_v: float, ego_length: float, others: Sequence[VehicleSnapshot], lane_lo: float,
    lane_hi: float, *, room: float, limit: float, prefer: tuple[str, str] | None = None,
) -> Gap | None:  # fmt: skip
    """The gap to merge into the lane [``lane_lo``, ``lane_hi``) for a car whose centre is at
    ``ego_s`` with speed ``ego_v``, ``room`` metres before the end of its own lane, on a road whose
    speed limit is ``limit`` (see the module docstring); None when no gap can be reached. ``prefer``:
    the (front, rear) of the gap aimed for in the last cycle, kept unless another is STICKY metres
    nearer (so the car does not hesitate between two gaps)."""
    lane = sorted(
        (o for o in others if lane_lo <= o.l < lane_hi and abs(o.s - ego_s) < SEARCH + o.length), key=lambda o: o.s
    )
    best: tuple[float, Gap] | None = None
    for front, rear in _pairs(lane):
        lo = rear.s + rear.length / 2 if rear is not None else ego_s - SEARCH
        hi = front.s - front.length / 2 if front is not None else ego_s + SEARCH
        if hi - lo < ego_length:
            continue
        speeds = [o.v for o in (front, rear) if o is not None]
        v_gap = sum(speeds) / len(speeds) if speeds else ego_v
        margin = ego_length / 2 + OPEN_HEADWAY * v_gap  # an open end: this far from its one vehicle
        if front is not None and rear is not None:
            center, admitted = _place(ego_s, v_gap, ego_length, others, lane_lo, lane_hi, lo, hi)
        elif rear is not None:  # ahead of the foremost vehicle
            center, admitted = max(ego_s, lo + margin), None
        elif front is not None:  # behind the rearmost
            center, admitted = min(ego_s, hi - margin), None
        else:  # an empty lane
            center, admitted = ego_s, None
        d = center - ego_s
        # beside it in time: closing in takes |d| / ALIGN_SPEED at about the gap's speed (the car
        # travels the gap's way plus d), then the change itself MERGE_ROOM
        # beside a gap between two vehicles already, the car only adapts its speed within it: no
        # closing in to count (an open end's place is its one vehicle's headway away)
        beside = front is not None and rear is not None and lo + ego_length / 2 <= ego_s <= hi - ego_length / 2
        reach = 0.0 if beside else d
        late = abs(reach) > 1.0 and v_gap * (abs(reach) / ALIGN_SPEED + MERGE_ROOM) + reach > room
        if late and d > 0.0:
            continue  # ahead and out of reach: not even a last resort
        if admitted is None:
            admitted = admit(center, v_gap, ego_length, others, lane_lo, lane_hi).ok
        cooperative = not admitted
        if cooperative and (rear is None or hi - lo < ego_length + COOP_GAP):
            continue  # refused, and no driver behind who could open it (or too short to open in time)
        v_merge = min(max(v_gap + min(max(d / ALIGN_TIME, -0.5 * ALIGN_SPEED), ALIGN_SPEED), 0.0), limit)
        key = abs(d) - (0.1 if d >= 0 else 0.0) - (STICKY if prefer == (_name(front), _name(rear)) else 0.0)
        key += (COOP_PENALTY if cooperative else 0.0) + (LATE_PENALTY if late else 0.0)
        if best is None or key < best[0]:
            best = (key, Gap(center, v_gap, _name(front), _name(rear), v_merge, cooperative, late))
    return best[1] if best is not None else None


def _place(
    ego_s: float, v_gap: float, ego_length: float, others: Sequence[VehicleSnapshot], lane_lo: float, lane_hi: float,
    lo: float, hi: float,
) -> tuple[float, bool]:  # fmt: skip
    """Where in the gap between two vehicles (bumpers at ``lo`` and ``hi``) the car aims: of
    PLACES positions along it, the admitted one nearest the car, else the one with the largest
    admission margin (the room a follower needs behind, UN R157, is larger than what the new leader
    needs ahead, so the gap's centre is often not where it is admitted first); and whether the
    admission holds there."""
    half = ego_length / 2 + 0.5
    if hi - lo <= 2 * half:
        return 0.5 * (lo + hi), False
    best: tuple[float, float] | None = None  # (margin, station) of the best refused position
    admitted: list[float] = []
    for pos in np.linspace(lo + half, hi - half, PLACES):
        verdict = admit(float(pos), v_gap, ego_length, others, lane_lo, lane_hi)
        if verdict.ok:
            admitted.append(float(pos))
        elif best is None or verdict.margin > best[0]:
            best = (verdict.margin, float(pos))
    if admitted:
        return min(admitted, key=lambda p: abs(p - ego_s)), True
    return (best[1] if best is not None else 0.5 * (lo + hi)), False


def catching_up(merge_speed: float | None, v: float, *, braking_for_end: bool) -> bool:
    """Whether a car at ``v`` [m/s] with the decider's ``merge_speed`` plans its speed with
    :func:`catch_up_weights` (module docstring, step 6); ``braking_for_end``: the car is where it
    would brake for its lane's end."""
    return merge_speed is not None and not braking_for_end and merge_speed > v + CATCH_UP


def catch_up_weights(params: StyleParams) -> StyleParams:
    """``params`` with speed-tracking weights at least as firm as the paper's aggressive L1 (w_v no
    lower, w_a and w_j no higher): the speed plan of a car catching up with its merge speed (module
    docstring, step 6). Its a_min / a_max and every path weight are the style's."""
    return params.replace(
        w_v=max(params.w_v, _FIRMEST.w_v), w_a=min(params.w_a, _FIRMEST.w_a), w_j=min(params.w_j, _FIRMEST.w_j)
    )


def stop_room(v: float, *, margin: bool = True) -> float:
    """The room [m] before the end of its lane in which a car at ``v`` [m/s] that has not merged
    brakes for the end: a steady stop at LANE_END_DECELERATION, plus LANE_END_MARGIN unless
    ``margin`` is False (then: the room it cannot stop in at all)."""
    return v * v / (2.0 * LANE_END_DECELERATION) + (LANE_END_MARGIN if margin else 0.0)


def _name(o: VehicleSnapshot | None) -> str:
    return o.name if o is not None else ""


def _pairs(lane: list[VehicleSnapshot]) -> list[tuple[VehicleSnapshot | None, VehicleSnapshot | None]]:
    """(front, rear) of every gap of a lane sorted by station, the open ends included."""
    if not lane:
        return [(None, None)]
    out: list[tuple[VehicleSnapshot | None, VehicleSnapshot | None]] = [(lane[0], None)]
    out += [(lane[k + 1], lane[k]) for k in range(len(lane) - 1)]
    out.append((None, lane[-1]))
    return out
