"""A blocked ego whose change a driver behind refuses asks that driver to let it in (the decider's
``ask``), and SUMO's driver then slows gently: cooperation opens the gap, the admission rules stay
the same."""

from __future__ import annotations

import pytest

from lcpersona.sim.decider import ASK_AFTER, FOLLOW_TIME_GAP, LaneChangeDecider
from lcpersona.sim.road import Road
from lcpersona.sim.scenario import DeciderConfig
from lcpersona.sim.traffic import VehicleSnapshot

EGO_LEN = 4.933


def _snap(name: str, s: float, l: float, v: float) -> VehicleSnapshot:
    return VehicleSnapshot(name, s, l, v, 4.8, 1.9)


def _decide(others: list[VehicleSnapshot], times: list[float], *, safety: bool = True) -> list[str]:
    road = Road(n_lanes=2)
    dec = LaneChangeDecider(road, DeciderConfig(), cruise_speed=33.0, ego_length=EGO_LEN, safety=safety)
    asks = []
    for t in times:
        # the ego (lane 0, 24 m/s) 30 m behind a 24 m/s truck: blocked; everything moves with it
        moved = [VehicleSnapshot(o.name, o.s + 24.0 * t, o.l, o.v, o.length, o.width) for o in others]
        d = dec.update(t, 1000.0 + 24.0 * t, 0.0, 24.0, moved)
        assert d.blocked and not d.changing
        asks.append(d.ask)
    return asks


TRUCK = VehicleSnapshot("truck", 1000.0 + 30.0 + 9.0, 0.0, 20.0, 13.0, 2.55)
TIMES = [0.1 * k for k in range(51)]


def test_the_driver_behind_that_refuses_the_gap_is_asked_after_the_wait() -> None:
    # a car 30 m behind in the left lane at 27 m/s: R157's follower model refuses the change
    asks = _decide([TRUCK, _snap("behind", 970.0, 3.5, 27.0)], TIMES)
    first = next(k for k, a in enumerate(asks) if a)
    assert TIMES[first] == pytest.approx(ASK_AFTER, abs=0.11)
    assert set(asks[:first]) == {""} and set(asks[first:]) == {"behind"}


def test_a_gap_refused_by_a_car_ahead_is_waited_out_not_asked_for() -> None:
    # the left lane's car is beside and ahead of the ego (RSS refuses): nobody behind can help
    asks = _decide([TRUCK, _snap("ahead", 1008.0, 3.5, 24.0)], TIMES)
    assert set(asks) == {""}


def test_without_the_safety_envelope_nobody_is_asked() -> None:
    # Apollo's test alone refuses a car 8 m behind; the decider before the envelope asked nobody
    asks = _decide([TRUCK, _snap("behind", 992.0, 3.5, 24.0)], TIMES, safety=False)
    assert set(asks) == {""}


def test_a_slower_car_within_the_follow_gap_blocks_the_own_lane_not_the_return_right() -> None:
    # one lane: the ego (25 m/s) 40 m behind a 24.5 m/s car: 80 s to reach it, but inside the 2 s
    # follow gap, so its lane is blocked (the yield braking applies); 60 m behind it is not, nor
    # 40 m behind without the follow gap (the scenarios' and the dataset's decider)
    for gap, follow, blocked in ((40.0, FOLLOW_TIME_GAP, True), (60.0, FOLLOW_TIME_GAP, False), (40.0, 0.0, False)):
        config = DeciderConfig(follow_time_gap=follow)
        dec = LaneChangeDecider(Road(n_lanes=1), config, cruise_speed=33.0, ego_length=EGO_LEN)
        d = dec.update(0.0, 1000.0, 0.0, 25.0, [VehicleSnapshot("lead", 1000.0 + gap, 0.0, 24.5, 4.8, 1.9)])
        assert d.blocked is blocked
    # two lanes, the ego in the left one: a car as slow 40 m ahead in the right lane does not keep
    # it from returning there (the keep-right test is the time to reach it, 80 s)
    config = DeciderConfig(follow_time_gap=FOLLOW_TIME_GAP)
    dec = LaneChangeDecider(Road(n_lanes=2), config, cruise_speed=33.0, ego_length=EGO_LEN)
    d = dec.update(0.0, 1000.0, 3.75, 25.0, [VehicleSnapshot("right", 1040.0, 0.0, 24.5, 4.8, 1.9)])
    assert d.changing and d.target_lane == 0
