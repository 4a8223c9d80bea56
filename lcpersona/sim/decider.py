"""Lane-change decider: when to change, when to return right, freeze times (Apollo's rules)."""

from __future__ import annotations

from dataclasses import dataclass

from lcpersona.sim.road import Road
from lcpersona.sim.scenario import DeciderConfig
from lcpersona.sim.traffic import VehicleSnapshot

__all__ = ["Decision", "LaneChangeDecider", "is_clear"]

#: A slower vehicle closer than this ahead blocks the lane whatever the closing speed [m].
QUEUE_GAP = 25.0


def is_clear(
    ego_s: float, ego_v: float, ego_length: float, others: list[VehicleSnapshot], lane_lo: float, lane_hi: float
) -> bool:
    """Apollo's clear-to-change test (same direction) against every vehicle in the target lane:
    forward gap >= max(10, 3 (v_ego - v_obs)) m, backward gap >= max(10, 3 (v_obs - v_ego)) m.
    ``ego_s`` is the station of the ego's centre [m]; gaps are bumper to bumper."""
    for o in others:
        if not (lane_lo <= o.l < lane_hi):
            continue
        half = (o.length + ego_length) / 2
        if o.s >= ego_s:
            if o.s - ego_s - half < max(10.0, 3.0 * (ego_v - o.v)):
                return False
        elif ego_s - o.s - half < max(10.0, 3.0 * (o.v - ego_v)):
            return False
    return True


@dataclass(frozen=True)
class Decision:
    """The lane the planner should plan in, and whether a change is in progress."""

    target_lane: int
    changing: bool


class LaneChangeDecider:
    """Keeps right when it can; changes left when a slower car ahead blocks the cruise speed.

    A change starts only when the target lane is clear by :func:`is_clear`; it finishes when the
    car is within ``finish_tolerance`` of the target-lane centre (then a freeze of
    ``freeze_after_change``); it is aborted if the target lane stops being clear before the car's
    centre crosses the lane boundary (then a freeze of ``freeze_after_abort``).
    """

    def __init__(self, road: Road, config: DeciderConfig, *, cruise_speed: float, ego_length: float) -> None:
        self.road = road
        self.config = config
        self.cruise = cruise_speed
        self.ego_length = ego_length
        self.lane: int | None = None
        self.target: int | None = None
        self.frozen_until = -1.0
        self.changes = 0
        self.aborts = 0

    def _clear(self, lane: int, s: float, v: float, others: list[VehicleSnapshot]) -> bool:
        lo, hi = self.road.lane_bounds(lane)
        return is_clear(s, v, self.ego_length, others, lo, hi)

    def _blocked(self, lane: int, s: float, v: float, others: list[VehicleSnapshot]) -> bool:
        """A slower vehicle ahead in ``lane`` that the car reaches within ``trigger_ttc``, or that it
        already queues behind (within QUEUE_GAP, e.g. stopped behind a broken-down car)."""
        lo, hi = self.road.lane_bounds(lane)
        for o in others:
            if lo <= o.l < hi and o.s > s and o.v < self.cruise - 0.5:
                gap = o.s - s - (o.length + self.ego_length) / 2
                closing = max(v - o.v, 1e-3)
                if gap / closing < self.config.trigger_ttc or gap < QUEUE_GAP:
                    return True
        return False

    def update(self, t: float, s: float, l: float, v: float, others: list[VehicleSnapshot]) -> Decision:
        """Decide at time t [s] for the ego centre at (s, l) with speed v."""
        road = self.road
        if self.lane is None:
            self.lane = road.lane_of(l)
        if self.target is not None:
            target_center = road.lane_center(self.target)
            if abs(l - target_center) < self.config.finish_tolerance:
                self.lane, self.target = self.target, None
                self.frozen_until = t + self.config.freeze_after_change
                self.changes += 1
            elif road.lane_of(l) != self.target and not self._clear(self.target, s, v, others):
                self.target = None
                self.aborts += 1
                self.frozen_until = t + self.config.freeze_after_abort
            else:
                return Decision(self.target, True)
        if t >= self.frozen_until:
            left, right = self.lane + 1, self.lane - 1
            if self._blocked(self.lane, s, v, others) and road.has_lane(left) and self._clear(left, s, v, others):
                self.target = left
            elif road.has_lane(right) and self._clear(right, s, v, others) and not self._blocked(right, s, v, others):
                self.target = right
            if self.target is not None:
                return Decision(self.target, True)
        return Decision(self.lane, False)
