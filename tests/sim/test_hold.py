"""Holding back during a change (``DeciderConfig.hold_behind_target``): once a change is under way
the speed plan's reference stays at what keeps RSS's distance behind the vehicles ahead in the target
lane, so that a car that speeds up once its leader in the lane it leaves drops out does not close in
on the target lane's leader until the monitoring gives the change up."""

from __future__ import annotations

import math

import pytest

from lcpersona.params import PAPER_TABLE
from lcpersona.safety.rules import rss_distance, rss_speed
from lcpersona.sim.decider import FOLLOW_TIME_GAP, HOLD_MARGIN, KEEP_RIGHT_LOOKAHEAD, LaneChangeDecider
from lcpersona.sim.road import Road
from lcpersona.sim.scenario import DeciderConfig, EgoSpec, Scenario, TrafficSpec
from lcpersona.sim.simulation import SimConfig, simulate
from lcpersona.sim.traffic import VehicleSnapshot

KMH = 1 / 3.6
EGO_LEN = 4.933
ROAD = Road(n_lanes=2, length=3000.0)


def _changing(hold: bool, others: list[VehicleSnapshot]) -> tuple[LaneChangeDecider, float | None]:
    dec = LaneChangeDecider(
        ROAD, DeciderConfig(hold_behind_target=hold), cruise_speed=36.0, ego_length=EGO_LEN, safety=True
    )
    dec.lane = 1
    d = dec.update(10.0, 1000.0, ROAD.lane_center(1), 26.4, others)
    assert d.changing and d.target_lane == 0
    return dec, d.hold_speed


def test_the_hold_speed_keeps_rss_behind_the_target_lane_s_leader() -> None:
    half = (4.8 + EGO_LEN) / 2
    slow = VehicleSnapshot("slow", 1000.0 + half + 80.0, ROAD.lane_center(0), 22.4, 4.8, 1.9)
    far = VehicleSnapshot("far", 1000.0 + half + 150.0, ROAD.lane_center(0), 20.0, 4.8, 1.9)
    behind = VehicleSnapshot("behind", 1000.0 - 120.0, ROAD.lane_center(0), 25.0, 4.8, 1.9)
    dec, hold = _changing(True, [slow, far, behind])
    # the nearest binds: the speed at which RSS's distance plus the margin is just the gap
    assert hold == pytest.approx(rss_speed(80.0 - HOLD_MARGIN, 22.4), rel=1e-12)
    assert rss_distance(hold, 22.4) == pytest.approx(80.0 - HOLD_MARGIN, rel=1e-9)
    assert 26.4 < hold < 36.0  # above the speed now: the car may still speed up, not past it
    # monitoring the change, 1 s on, the gap 4 m shorter: the hold follows it down
    moved = [VehicleSnapshot(o.name, o.s + o.v, o.l, o.v, o.length, o.width) for o in (slow, far, behind)]
    d = dec.update(11.0, 1000.0 + 26.4, ROAD.lane_center(1) - 0.3, 26.4, moved)
    assert d.changing and d.hold_speed == pytest.approx(rss_speed(80.0 - 4.0 - HOLD_MARGIN, 22.4), rel=1e-9)
    # off (the scenarios' and the dataset's default), or nobody ahead in the target lane: no hold
    assert _changing(False, [slow, behind])[1] is None
    assert _changing(True, [behind])[1] is None
    # a change to the left is not held: speeding up there spares the car behind in that lane
    left = LaneChangeDecider(
        ROAD, DeciderConfig(hold_behind_target=True), cruise_speed=36.0, ego_length=EGO_LEN, safety=True
    )
    ahead_own = VehicleSnapshot("own", 1000.0 + half + 40.0, ROAD.lane_center(0), 20.0, 4.8, 1.9)
    ahead_left = VehicleSnapshot("left", 1000.0 + half + 80.0, ROAD.lane_center(1), 22.4, 4.8, 1.9)
    d = left.update(10.0, 1000.0, ROAD.lane_center(0), 26.4, [ahead_own, ahead_left])
    assert d.changing and d.target_lane == 1 and d.hold_speed is None


def test_rss_speed_is_the_inverse_of_rss_distance() -> None:
    for v_front in (0.0, 15.0, 30.0):
        for v in (5.0, 25.0, 40.0):
            d = rss_distance(v, v_front)
            if d > 0.0:
                assert rss_speed(d, v_front) == pytest.approx(v, rel=1e-9)
            else:  # a faster car ahead: any gap holds at this speed, and at a higher one too
                assert rss_speed(0.0, v_front) > v
    assert rss_speed(0.0, 0.0) == 0.0  # closer than RSS allows even standing
    assert rss_speed(50.0, 20.0) > rss_speed(40.0, 20.0) > rss_speed(40.0, 15.0)
    assert math.isfinite(rss_speed(1e4, 0.0))


def _return_right(hold: bool) -> Scenario:
    # in the left lane at 26.4 m/s behind a car at that speed, a car at 22.4 m/s 80 m ahead in the
    # right lane (seed 3 of the paper table, 130 s in): the return right is admitted (4 s on too),
    # and once under way the leader left behind no longer holds the car's speed
    return Scenario(
        name="hold", road=ROAD, speed_limit=130 * KMH, duration=20.0,
        ego=EgoSpec(lane=1, s=0.0, speed=26.4, cruise=130 * KMH),
        traffic=(
            TrafficSpec(name="lead", lane=1, s=35.0, speed=26.4),
            TrafficSpec(name="slow", lane=0, s=80.0, speed=22.4),
        ),
        decider=DeciderConfig(
            keep_right_lookahead=KEEP_RIGHT_LOOKAHEAD, follow_time_gap=FOLLOW_TIME_GAP, hold_behind_target=hold
        ),
    )  # fmt: skip


def test_a_return_right_behind_a_slower_car_is_not_given_up_with_the_hold() -> None:
    """Conservative L3 (the slowest change, 7.8 s): without the hold the car speeds up to 30.7 m/s
    during the return and the monitoring gives it up (RSS) 3.1 s in, so that it is back in the right
    lane only at its second try (11.7 s); with it the first try completes (5.6 s)."""
    params = PAPER_TABLE[("conservative", "L3")]
    runs = {hold: simulate(params, _return_right(hold), SimConfig()) for hold in (False, True)}
    assert runs[False].aborts == 1
    assert runs[True].aborts == 0
    back = {hold: float(r.trace["t"][r.trace["lane"] == 0].iloc[0]) for hold, r in runs.items()}
    assert back[True] < 7.0 < 9.0 < back[False]
    first = {hold: r.trace[r.trace["t"] < 5.0]["v"].max() for hold, r in runs.items()}
    assert first[True] < first[False]  # it sped up less while changing
