"""Lane-change decider: when to change, when to return right, freeze times (Apollo's rules), and the
safety envelope's admission and monitoring (:mod:`lcpersona.safety.rules`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from lcpersona.safety.rules import APOLLO_ONLY, Admission, admit
from lcpersona.sim.merge import ALIGN_SPEED, choose_gap, stop_room
from lcpersona.sim.road import Road
from lcpersona.sim.scenario import DeciderConfig
from lcpersona.sim.speed_planning import STOP_GAP
from lcpersona.sim.traffic import VehicleSnapshot

__all__ = [
    "ASK_AFTER", "ASK_AHEAD", "ASK_BESIDE", "FOLLOW_TIME_GAP", "KEEP_RIGHT_LOOKAHEAD", "QUEUE_GAP", "Decision",
    "LaneChangeDecider", "is_clear",
]  # fmt: skip

#: A slower vehicle closer than this ahead blocks the lane whatever the closing speed [m] ...
QUEUE_GAP = 25.0
#: ... and, where the decider's config asks for it (``follow_time_gap``; ``evaluate``: this), so
#: does one the ego follows within that time gap [s] (matched to its speed, the time to reach it is
#: endless; the ego is still held below its cruise speed)
FOLLOW_TIME_GAP = 2.0
#: After this long blocked with the change refused because of a vehicle behind in the target lane,
#: the ego signals and asks that vehicle to let it in [s] (:attr:`Decision.ask`).
ASK_AFTER = 3.0
#: Merging into a gap that must open first (:attr:`lcpersona.sim.merge.Gap.cooperative`), the car
#: asks the gap's rear driver once it is this close to the place it aims for [m], or will be
#: within ASK_AHEAD at the speeds now [s] (a car slow at the end of its lane asks the driver coming
#: up behind in time for it to ease off). So does a car more than half ALIGN_SPEED slower than its
#: gap (nearly stopped at its lane's end): the gap was judged at the gap's speed, which the car
#: cannot match before the gap is beside it.
ASK_BESIDE = 30.0
ASK_AHEAD = 4.0
#: Where the decider's config asks for it (``keep_right_lookahead``; ``evaluate``: this), a return
#: to the right (keeping right, a change nothing forces) starts only if the admission also holds
#: this long from now at the speeds now, by the monitoring's own rules then [s]: about the slowest
#: preset's time to the lane line (conservative L2: T_lc 7.8 s). Admitted on the state now, returns
#: in front of a car 8-11 m/s slower were given up 0.9-2.9 s in, 66-77 m behind it, once the closing
#: speed had used up RSS's distance (11 of the 14 changes given up on the default route, seed 1).
KEEP_RIGHT_LOOKAHEAD = 4.0


def is_clear(
    ego_s: float, ego_v: float, ego_length: float, others: list[VehicleSnapshot], lane_lo: float, lane_hi: float
) -> bool:
    """The full admission test (:func:`lcpersona.safety.rules.admit`) of a change into
    [``lane_lo``, ``lane_hi``): Apollo's gaps, UN R79 / R157 behind, RSS ahead. ``ego_s`` is the
    station of the ego's centre [m]; gaps are bumper to bumper."""
    return admit(ego_s, ego_v, ego_length, others, lane_lo, lane_hi).ok


@dataclass(frozen=True)
class Decision:
    """The lane the planner should plan in, whether a change is in progress, and whether the car's
    own lane is blocked by a slower vehicle with no admissible change (the speed plan then brakes
    for it in good time). ``ask`` names the vehicle behind in the lane the ego wants whose gap
    refuses the change, once the ego has been waiting for ASK_AFTER with its indicator on: a traffic
    model that lets its drivers cooperate (SUMO's, :meth:`~lcpersona.sim.sumo_bridge.SumoTraffic.yield_to`)
    asks it to open the gap; the admission rules stay as they are."""

    target_lane: int
    changing: bool
    blocked: bool = False
    ask: str = ""
    #: in a lane that ends, with the change refused: the reference speed that brings the car beside
    #: the gap it aims for (:func:`lcpersona.sim.merge.choose_gap`) [m/s]; None otherwise
    merge_speed: float | None = None


class LaneChangeDecider:
    """Keeps right when it can; changes left when a slower car ahead blocks the cruise speed.

    A change starts only when the target lane is admissible (:func:`lcpersona.safety.rules.admit`);
    it finishes when the car is within ``finish_tolerance`` of the target-lane centre (then a freeze
    of ``freeze_after_change``). While it is under way the admission is re-checked every cycle
    (monitoring); when it stops holding, the car returns to its origin lane if it has not crossed the
    lane boundary yet, and after crossing it returns only if the origin lane is admissible with the
    larger margin, else it completes the change. A return is counted as an abort (then a freeze of
    ``freeze_after_abort``).
    """

    def __init__(
        self, road: Road, config: DeciderConfig, *, cruise_speed: float, ego_length: float, safety: bool = True
    ) -> None:
        self.road = road
        #: False: Apollo's clear-to-change test alone, and no monitoring after the boundary crossing
        #: (the decider as before the safety envelope, kept for side-by-side measurements)
        self.safety = safety
        self.config = config
        self.cruise = cruise_speed
        self.ego_length = ego_length
        self.lane: int | None = None
        self.target: int | None = None
        self.frozen_until = -1.0
        self.started_at = 0.0
        self.changes = 0
        self.aborts = 0
        self.first_seen: dict[str, float] = {}
        self.waiting_since: float | None = None  # blocked, the change refused by a vehicle behind
        self.gap: tuple[str, str] | None = None  # (front, rear) of the gap a merge aims for
        self.asked = ""  # the driver asked to let the car in, in the last cycle or through its change

    def _admit(
        self, lane: int, s: float, v: float, others: list[VehicleSnapshot], t: float, elapsed: float
    ) -> Admission:
        lo, hi = self.road.lane_bounds(lane)
        if not self.safety:
            return admit(s, v, self.ego_length, others, lo, hi, rules=APOLLO_ONLY)
        if lane == 0 and self.lane is not None and self.lane >= 0 and any(o.merging for o in others):
            # a vehicle in a lane that ends on the right (an acceleration lane) moves into lane 0
            # whenever it finds a gap: a change into lane 0 counts it as there already (the ego in
            # that lane itself merges by its own rules, lcpersona.sim.merge)
            centre = self.road.lane_center(0)
            others = [replace(o, l=centre, dl=0.0) if o.merging else o for o in others]
        tracked = {name: t - t0 for name, t0 in self.first_seen.items()}
        return admit(s, v, self.ego_length, others, lo, hi, tracked=tracked, elapsed=elapsed)

    def _holds_ahead(self, lane: int, s: float, v: float, others: list[VehicleSnapshot], t: float) -> bool:
        """The admission into ``lane`` the config's ``keep_right_lookahead`` from now, every vehicle
        (the ego too) moved on at its speed, as the monitoring would judge it then (the manoeuvre
        that long under way); True when that is off or without the envelope."""
        dt = self.config.keep_right_lookahead
        if dt <= 0.0 or not self.safety:
            return True
        moved = [replace(o, s=o.predict_s(dt)) for o in others]
        return self._admit(lane, s + v * dt, v, moved, t + dt, dt).ok

    def _blocked(
        self, lane: int, s: float, v: float, others: list[VehicleSnapshot], ttc: float | None = None, *,
        own: bool = True,
    ) -> bool:  # fmt: skip
        """A slower vehicle ahead in ``lane`` that the car reaches within ``ttc`` (default
        ``trigger_ttc``), that it already queues behind (within QUEUE_GAP, e.g. stopped behind a
        broken-down car) or, in its own lane (``own``), that it follows (within the config's
        ``follow_time_gap`` at the ego's speed; applied to the lane on the right it kept a car in
        dense traffic from ever returning there)."""
        horizon = self.config.trigger_ttc if ttc is None else ttc
        lo, hi = self.road.lane_bounds(lane)
        # the follow gap: in the own lane, with the envelope, where the config asks for it
        near = max(QUEUE_GAP, self.config.follow_time_gap * v if self.safety and own else 0.0)
        for o in others:
            if lo <= o.l < hi and o.s > s and o.v < self.cruise - 0.5:
                gap = o.s - s - (o.length + self.ego_length) / 2
                closing = max(v - o.v, 1e-3)
                if gap / closing < horizon or gap < near:
                    return True
        return False

    def _track(self, t: float, others: list[VehicleSnapshot]) -> None:
        seen = {o.name for o in others}
        for name in seen:
            self.first_seen.setdefault(name, t)
        for name in [n for n in self.first_seen if n not in seen]:
            del self.first_seen[name]  # lost track: a vehicle seen again is a new detection

    def update(self, t: float, s: float, l: float, v: float, others: list[VehicleSnapshot]) -> Decision:
        """Decide at time t [s] for the ego centre at (s, l) with speed v."""
        road = self.road
        self._track(t, others)
        if self.lane is None:
            self.lane = road.lane_of(l)
        if self.target is not None:
            target_center = road.lane_center(self.target)
            if abs(l - target_center) < self.config.finish_tolerance:
                self.lane, self.target = self.target, None
                self.asked = ""
                self.frozen_until = t + self.config.freeze_after_change
                self.changes += 1
            else:
                verdict = self._admit(self.target, s, v, others, t, t - self.started_at)
                if verdict.ok:
                    return Decision(self.target, True, ask=self._still_asked(s, others))
                crossed = road.lane_of(l) == self.target
                # the lane it leaves ends: over the line, or without room left to stop in it, it
                # completes; the room is the front bumper's less the speed plan's STOP_GAP before the
                # end's wall, where a car back in that lane is held (random 22 at density 30: sent back
                # 14 m before the end at 6 m/s, aggressive L3 ran off the road where the lane ended)
                origin_end = road.lane_end(self.lane) - s - self.ego_length / 2 - STOP_GAP
                if math.isfinite(origin_end) and (crossed or origin_end < stop_room(v, margin=False)):
                    return Decision(self.target, True, ask=self._still_asked(s, others))
                back = self._admit(self.lane, s, v, others, t, t - self.started_at) if crossed else None
                if back is not None and (not self.safety or not back.ok or back.margin <= verdict.margin):
                    # completing holds the larger margin
                    return Decision(self.target, True, ask=self._still_asked(s, others))
                self.target = None
                self.aborts += 1
                self.frozen_until = t + self.config.freeze_after_abort
                self.asked = ""
        # a lane that ends (an acceleration lane): the change left is mandatory from the start; the
        # car counts as blocked (it brakes in good time) once the end is within stop_room
        ending = road.lane_end(self.lane) - s
        must = math.isfinite(ending)
        blocked = self._blocked(self.lane, s, v, others)
        ask, waiting, merge_speed = "", False, None
        if t >= self.frozen_until or must:
            left, right = self.lane + 1, self.lane - 1
            if (blocked or must) and road.has_lane(left):
                verdict = self._admit(left, s, v, others, t, 0.0)
                if verdict.ok:
                    self.target = left
                else:
                    waiting = True
                    ask = self._asks(verdict, s, t, others)
                    if must and self.safety:
                        merge_speed, coop = self._aim(left, s, v, others, ending)
                        ask = coop or ask
            if (
                self.target is None
                and not must
                and road.has_lane(right)
                and not math.isfinite(road.lane_end(right))  # never into a lane that ends
                and not self._blocked(right, s, v, others, self.config.keep_right_ttc, own=False)
                and self._admit(right, s, v, others, t, 0.0).ok
                and self._holds_ahead(right, s, v, others, t)
            ):
                self.target = right
            if self.target is not None:
                self.started_at = t
                self.waiting_since = None
                return Decision(self.target, True, ask=self._still_asked(s, others))
        if must and merge_speed is None:  # no gap to aim for: brake in good time for the lane's end
            blocked = blocked or ending < stop_room(v)
        if not waiting:
            self.waiting_since = None
        self.asked = ask
        return Decision(self.lane, False, blocked, ask, merge_speed)

    def _still_asked(self, s: float, others: list[VehicleSnapshot]) -> str:
        """During a change: the driver asked to let the car in before it started, asked on until the
        change ends while it is still behind (a driver who opened a gap keeps it open for the car that
        signalled, rather than closing in again mid-change)."""
        if self.asked and not any(o.name == self.asked and o.s < s for o in others):
            self.asked = ""
        return self.asked

    def _aim(
        self, lane: int, s: float, v: float, others: list[VehicleSnapshot], room: float
    ) -> tuple[float | None, str]:
        """Merging into ``lane`` from a lane that ends ``room`` metres ahead: the reference speed that
        brings the car beside the gap it aims for (:func:`lcpersona.sim.merge.choose_gap`; None: no
        gap, brake for the end) and the driver to ask to open that gap ("" when it needs no opening
        or the car is not yet beside it)."""
        lo, hi = self.road.lane_bounds(lane)
        gap = choose_gap(s, v, self.ego_length, others, lo, hi, room=room, limit=self.cruise, prefer=self.gap)
        self.gap = (gap.front, gap.rear) if gap is not None else None
        if gap is None:
            return None, ""
        d, closing = gap.center - s, v - gap.speed  # the place ahead of the car, and how fast it nears
        near = abs(d) < ASK_BESIDE or (d * closing > 0.0 and abs(d) < ASK_AHEAD * abs(closing))
        beside = (gap.cooperative or closing < -0.5 * ALIGN_SPEED) and gap.rear and near
        # a driver asked keeps being asked while the car aims for the gap in front of it (an opened
        # gap is then no longer refused, but closes again if its driver is let go)
        return gap.merge_speed, gap.rear if beside or (gap.rear and gap.rear == self.asked) else ""

    def _asks(self, verdict: Admission, s: float, t: float, others: list[VehicleSnapshot]) -> str:
        """The vehicle to ask for the gap: the one behind that refused it, once the ego has waited
        ASK_AFTER (a refusal by a vehicle ahead is waited out: nobody can open that gap for it)."""
        if not self.safety or not any(o.name == verdict.vehicle and o.s < s for o in others):
            self.waiting_since = None
            return ""
        if self.waiting_since is None:
            self.waiting_since = t
        return verdict.vehicle if t - self.waiting_since >= ASK_AFTER else ""
