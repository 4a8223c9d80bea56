"""Lane-change admission: the same safety margins for every style.

A lane change into a target lane is admitted only when all of these hold, computed from the current
positions and speeds (what a prediction module sees) of every vehicle in the target lane or moving
into it (sources and constants in docs/safety.md):

1. **Apollo's clear-to-change test** (same direction): forward gap >= max(10, 3 (v_ego - v_obs)) m,
   backward gap >= max(10, 3 (v_obs - v_ego)) m, bumper to bumper.
2. **UN R79, critical distance** (03 series, para. 5.6.4.7): an approaching vehicle behind in the
   target lane must be at least ``S = (v_rear - v_ego) t_B + (v_rear - v_ego)^2 / (2 a) + v_ego t_G``
   away, a = 3 m/s^2, t_B = 0.4 s, t_G = 1 s: braking at 3 m/s^2 from t_B on, it keeps at least one
   second of the ego's travel.
3. **UN R157, follower deceleration** (01 series, para. 5.2.6.7.2): the approaching vehicle must not
   need to brake harder than 3 m/s^2, A seconds after the manoeuvre starts, to keep the ego's 1 s
   distance; A = 0.4 s for a vehicle tracked for at least 1 s, 1.4 s otherwise. For a vehicle
   tracked that long it is rule 2; for a new one it asks for more room. The same 3 m/s^2 is also
   predicted with a driver model (``r157``: the braking an IDM driver, :data:`FOLLOWER_MODEL`, would
   apply behind the ego at the current speeds), since real and simulated drivers keep a time gap and
   brake harder than the kinematic minimum.
4. **RSS, safe longitudinal distance to the new leader** (Shalev-Shwartz et al. 2017, Def. 1):
   ``d = v rho + a_acc rho^2 / 2 + (v + rho a_acc)^2 / (2 b_min) - v_f^2 / (2 b_max)``.

The style parameters enter none of them: a style changes how a lane change feels, never whether it
may start. :func:`admit` returns the verdict with the binding rule and its margin [m], which the
decider also uses while a change is under way (monitoring: complete or return, whichever holds).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from lcpersona.sim.car_following import AccParams, desired_gap
from lcpersona.sim.traffic import VehicleSnapshot

__all__ = [
    "ALL_RULES",
    "APOLLO_MIN_GAP",
    "APOLLO_ONLY",
    "FOLLOWER_MODEL",
    "R79_DECELERATION",
    "R79_GAP_TIME",
    "R79_REACTION",
    "R157_LATE_DELAY",
    "R157_TRACKED_FOR",
    "RSS",
    "STATIC_SPEED",
    "Admission",
    "RssParams",
    "admit",
    "follower_deceleration",
    "model_braking",
    "model_gap",
    "r79_critical_distance",
    "rss_distance",
]

#: Apollo's clear-to-change floor and its time factor on the closing speed [m], [s].
APOLLO_MIN_GAP = 10.0
APOLLO_TIME_FACTOR = 3.0
#: Apollo's ``static_obstacle_speed_threshold`` [m/s]: a vehicle no faster is static, and Apollo's
#: clear-to-change test skips it (static obstacles are the path bounds' concern). lcpersona skips only a
#: static vehicle *behind* (it cannot close the gap; R157's driver model still asks for its standstill
#: gap): a static one ahead keeps Apollo's 10 m, since RSS asks almost nothing of it at low speed.
STATIC_SPEED = 0.5
#: UN R79 para. 5.6.4.7: deceleration of the approaching vehicle [m/s^2], the time after the start of the
#: manoeuvre at which it starts braking [s], and the gap it keeps afterwards, in the ego's travel time [s].
R79_DECELERATION = 3.0
R79_REACTION = 0.4
R79_GAP_TIME = 1.0
#: UN R157 para. 5.2.6.7.2: A = 1.4 s instead of 0.4 s for a vehicle detected for less than this [s].
R157_TRACKED_FOR = 1.0
R157_LATE_DELAY = 1.4
#: The driver model that predicts how hard the new follower brakes behind the ego (R157's 3 m/s^2): the
#: IDM (no constant-acceleration heuristic) with a 1.5 s time gap and SUMO's passenger-car acceleration
#: and deceleration; it brakes at least as hard as SUMO's cars (1.2 s) and lcpersona's reactive traffic
#: (the ACC model, 1.4 m/s^2) in the same situation, so holding it holds theirs (docs/safety.md).
FOLLOWER_MODEL = AccParams(accel=2.6, decel=4.5, headway=1.5, min_gap=2.5, coolness=0.0, max_brake=9.0)
#: Every rule of :func:`admit`, and Apollo's test alone (the decider without the safety envelope).
ALL_RULES = frozenset({"apollo", "r79", "r157", "rss"})
APOLLO_ONLY = frozenset({"apollo"})
#: How far ahead [s] a vehicle's lateral motion is extrapolated to decide that it is moving into the
#: target lane (a cut-in under way counts as a target-lane vehicle).
MERGE_HORIZON = 3.0


@dataclass(frozen=True, kw_only=True)
class RssParams:
    """RSS longitudinal parameters.

    Attributes:
        response_time: rho, the ego's response time [s] (10 Hz planning plus the actuator lag).
        accel_max: acceleration the ego may still apply during rho [m/s^2].
        brake_min: braking the ego surely achieves after rho [m/s^2] (its emergency deceleration).
        brake_max: the hardest braking assumed of the vehicle ahead [m/s^2].
    """

    response_time: float = 0.5
    accel_max: float = 1.0
    brake_min: float = 6.0
    brake_max: float = 6.0


#: lcpersona's RSS parameters (docs/safety.md says why they differ from ad-rss-lib's defaults).
RSS = RssParams()


def rss_distance(v_rear: float, v_front: float, params: RssParams = RSS) -> float:
    """RSS's safe longitudinal distance [m] of a rear car at ``v_rear`` behind one at ``v_front`` [m/s]."""
    rho = params.response_time
    v_resp = max(v_rear, 0.0) + rho * params.accel_max
    d = (
        max(v_rear, 0.0) * rho
        + 0.5 * params.accel_max * rho * rho
        + v_resp * v_resp / (2.0 * params.brake_min)
        - max(v_front, 0.0) ** 2 / (2.0 * params.brake_max)
    )
    return max(d, 0.0)


def r79_critical_distance(v_rear: float, v_ego: float) -> float:
    """UN R79's critical distance S_critical [m] to a vehicle approaching from behind in the target lane
    (0 closing speed or slower: the one-second gap v_ego t_G)."""
    dv = max(v_rear - v_ego, 0.0)
    return dv * R79_REACTION + dv * dv / (2.0 * R79_DECELERATION) + max(v_ego, 0.0) * R79_GAP_TIME


def model_gap(v_rear: float, v_ego: float, braking: float = R79_DECELERATION, model: AccParams | None = None) -> float:
    """The smallest bumper-to-bumper gap [m] at which the driver model :data:`FOLLOWER_MODEL` (an IDM
    driver at its desired speed) brakes no harder than ``braking`` [m/s^2] behind the ego:
    a (s* / s)^2 = braking, s* = s0 + v T + v dv / (2 sqrt(a b))."""
    p = model or FOLLOWER_MODEL
    v = max(v_rear, 0.0)
    return desired_gap(v, v - v_ego, p) * math.sqrt(p.accel / braking)


def model_braking(gap: float, v_rear: float, v_ego: float, model: AccParams | None = None) -> float:
    """The most braking [m/s^2, >= 0] an IDM driver (``model``, default :data:`FOLLOWER_MODEL`) can
    apply because of the ego ``gap`` metres ahead of it (bumper to bumper): the IDM's interaction
    term a (s* / s)^2, the inverse of :func:`model_gap`. The IDM brakes by that term less its free-road
    term a (1 - (v / v0)^delta), which is >= 0 up to its desired speed, so this bounds the braking the
    ego asks of it from above; 0 with no vehicle behind (``gap`` inf)."""
    if not math.isfinite(gap):
        return 0.0
    p = model or FOLLOWER_MODEL
    v = max(v_rear, 0.0)
    return p.accel * (desired_gap(v, v - v_ego, p) / max(gap, 0.1)) ** 2


def follower_deceleration(gap: float, v_rear: float, v_ego: float, *, delay: float) -> float:
    """The constant deceleration [m/s^2] a vehicle ``gap`` metres behind (bumper to bumper) needs,
    starting ``delay`` seconds from now, so that the gap to an ego keeping ``v_ego`` never falls below
    the ego's one-second travel (UN R157); 0 if it is not approaching, inf if no braking suffices."""
    dv = v_rear - v_ego
    if dv <= 0.0:
        return 0.0
    room = gap - dv * delay - max(v_ego, 0.0) * R79_GAP_TIME
    if room <= 0.0:
        return math.inf
    return dv * dv / (2.0 * room)


@dataclass(frozen=True)
class Admission:
    """The verdict on a lane change: ``ok``, the binding rule (``""`` when ok), and the smallest
    margin over the rules [m] (negative: by how much the binding rule is violated)."""

    ok: bool
    rule: str
    margin: float
    vehicle: str = ""

    def describe(self) -> str:
        if self.ok:
            return f"admitted (margin {self.margin:.1f} m)"
        return f"refused by {self.rule} ({self.vehicle}: {-self.margin:.1f} m short)"


def _in_lane(o: VehicleSnapshot, lo: float, hi: float) -> bool:
    """In the lane now, or moving into it within MERGE_HORIZON."""
    if lo <= o.l < hi:
        return True
    if o.dl == 0.0:
        return False
    l_then = o.l + o.dl * MERGE_HORIZON
    return (o.l < lo <= l_then) or (l_then < hi <= o.l)


def admit(
    ego_s: float,
    ego_v: float,
    ego_length: float,
    others: Sequence[VehicleSnapshot],
    lane_lo: float,
    lane_hi: float,
    *,
    tracked: Mapping[str, float] | None = None,
    elapsed: float = 0.0,
    rss: RssParams = RSS,
    rules: frozenset[str] = ALL_RULES,
) -> Admission:
    """Whether a lane change into the lane [``lane_lo``, ``lane_hi``) is admissible now.

    Args:
        ego_s: station of the ego's body centre [m]; ego_v: its speed [m/s].
        others: the perceived vehicles (centres).
        tracked: for how long each vehicle (by name) has been tracked [s]; absent = long enough.
        elapsed: how long the manoeuvre has been under way [s] (0 at admission; monitoring passes the
            time since the start, which uses up R157's delay A).
        rules: the rules to apply (default: all; ``APOLLO_ONLY`` is the decider without the envelope,
            which also takes no account of vehicles moving into the lane).
    """
    worst = Admission(True, "", math.inf)

    def consider(rule: str, margin: float, name: str) -> None:
        nonlocal worst
        if rule in rules and margin < worst.margin:
            worst = Admission(margin >= 0.0, rule if margin < 0.0 else "", margin, name if margin < 0.0 else "")

    merging = rules != APOLLO_ONLY
    for o in others:
        if not (_in_lane(o, lane_lo, lane_hi) if merging else lane_lo <= o.l < lane_hi):
            continue
        half = (o.length + ego_length) / 2.0
        if o.s >= ego_s:
            gap = o.s - ego_s - half
            consider("apollo", gap - max(APOLLO_MIN_GAP, APOLLO_TIME_FACTOR * (ego_v - o.v)), o.name)
            consider("rss", gap - rss_distance(ego_v, o.v, rss), o.name)
        else:
            gap = ego_s - o.s - half
            if o.v > STATIC_SPEED:  # Apollo's clear-to-change test skips a static obstacle
                consider("apollo", gap - max(APOLLO_MIN_GAP, APOLLO_TIME_FACTOR * (o.v - ego_v)), o.name)
            if elapsed == 0.0:  # the driver the ego cuts in front of (at admission; once under way,
                # the kinematic rules below judge whether the follower copes)
                consider("r157", gap - model_gap(o.v, ego_v), o.name)
            if o.v > ego_v:  # an approaching vehicle: R79 / R157
                seen = math.inf if tracked is None else tracked.get(o.name, math.inf)
                a_delay = R79_REACTION if seen >= R157_TRACKED_FOR else R157_LATE_DELAY
                delay = max(a_delay - elapsed, 0.0)
                dv = o.v - ego_v
                need = dv * delay + dv * dv / (2.0 * R79_DECELERATION) + ego_v * R79_GAP_TIME
                consider("r79" if a_delay == R79_REACTION else "r157", gap - need, o.name)
    return worst
