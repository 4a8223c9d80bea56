"""Keeping right: a return to the right lane starts only where the monitoring that follows it will
still admit it (``DeciderConfig.keep_right_lookahead``), so that it is not given up half-way in front
of a slower car the ego closes in on."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lcpersona.safety.rules import rss_distance
from lcpersona.sim.decider import KEEP_RIGHT_LOOKAHEAD, LaneChangeDecider
from lcpersona.sim.road import Road
from lcpersona.sim.scenario import DeciderConfig
from lcpersona.sim.traffic import VehicleSnapshot

EGO_LEN = 4.933
ROAD = Road(n_lanes=2, length=5000.0)


def _decider(lookahead: float) -> LaneChangeDecider:
    dec = LaneChangeDecider(
        ROAD, DeciderConfig(keep_right_lookahead=lookahead), cruise_speed=36.0, ego_length=EGO_LEN, safety=True
    )
    dec.lane = 1
    return dec


def _car(name: str, s: float, v: float) -> VehicleSnapshot:
    return VehicleSnapshot(name, s, ROAD.lane_center(0), v, 4.8, 1.9)


def _returns(lookahead: float, others: list[VehicleSnapshot], v: float = 30.0, s: float = 1000.0) -> bool:
    d = _decider(lookahead).update(10.0, s, ROAD.lane_center(1), v, others)
    return d.changing and d.target_lane == 0


def test_a_return_in_front_of_a_slower_car_is_refused_when_it_would_be_given_up() -> None:
    # 30 m/s, a 20 m/s car 85 m ahead in the right lane (bumper to bumper): reached in 8.5 s, past
    # the 8 s keep-right trigger, and RSS's 59.3 m hold now; closing at 10 m/s they are gone in 2.6 s
    half = (4.8 + EGO_LEN) / 2
    slow = _car("slow", 1000.0 + half + 85.0, 20.0)
    assert 85.0 - rss_distance(30.0, 20.0) > 20.0
    assert _returns(0.0, [slow])  # on the state now alone it starts
    assert not _returns(KEEP_RIGHT_LOOKAHEAD, [slow])  # 4 s on, 45 m < 59.3 m: it stays left
    # the same car 200 m ahead (45 m closer in 4 s, still past RSS): it returns either way, as it
    # does into an empty lane
    far = _car("slow", 1000.0 + half + 200.0, 20.0)
    assert _returns(KEEP_RIGHT_LOOKAHEAD, [far]) and _returns(0.0, [far])
    assert _returns(KEEP_RIGHT_LOOKAHEAD, [])


def test_a_return_started_with_the_lookahead_is_not_given_up_at_constant_speeds() -> None:
    """Seeded random situations in the right lane (a car ahead, one behind, or both): every return
    the decider starts with the lookahead is still admitted by the monitoring for the next
    KEEP_RIGHT_LOOKAHEAD seconds while everyone keeps their speed (no abort); without it, some of
    those it starts are given up."""
    rng = np.random.default_rng(20261225)
    started = {0.0: 0, KEEP_RIGHT_LOOKAHEAD: 0}
    given_up = {0.0: 0, KEEP_RIGHT_LOOKAHEAD: 0}
    for _ in range(400):
        v = float(rng.uniform(22.0, 36.0))
        others = []
        if rng.random() < 0.8:
            others.append(_car("ahead", 1000.0 + float(rng.uniform(15.0, 220.0)), v + float(rng.uniform(-12.0, 4.0))))
        if rng.random() < 0.6:
            others.append(_car("behind", 1000.0 - float(rng.uniform(15.0, 160.0)), v + float(rng.uniform(-6.0, 6.0))))
        for lookahead in started:
            dec = _decider(lookahead)
            d = dec.update(0.0, 1000.0, ROAD.lane_center(1), v, others)
            if not (d.changing and d.target_lane == 0):
                continue
            started[lookahead] += 1
            for k in range(1, round(KEEP_RIGHT_LOOKAHEAD / 0.1) + 1):
                t = 0.1 * k
                moved = [VehicleSnapshot(o.name, o.s + o.v * t, o.l, o.v, o.length, o.width) for o in others]
                # the body still on its side of the line, so the monitoring may send it back
                dec.update(t, 1000.0 + v * t, ROAD.lane_center(1) - 0.2, v, moved)
                if dec.aborts:
                    given_up[lookahead] += 1
                    break
    assert started[KEEP_RIGHT_LOOKAHEAD] >= 100 and given_up[KEEP_RIGHT_LOOKAHEAD] == 0
    assert started[0.0] > started[KEEP_RIGHT_LOOKAHEAD] and given_up[0.0] >= 10


def test_a_car_in_an_acceleration_lane_counts_as_in_lane_0_for_a_return() -> None:
    """Seed 3 of the default route at t = 142.9 s: every preset began a return to lane 0 with a
    20.9 m/s truck 20 m ahead in the acceleration lane beside it (lane -1), and gave it up 0.1-0.5 s
    in when the truck moved into lane 0. A vehicle in a lane that ends on the right (``merging``,
    from SUMO's lanes) counts as in lane 0 for a change into it; the same vehicle in a lane that
    does not end (an exit lane) does not."""
    half = (8.0 + EGO_LEN) / 2
    truck = VehicleSnapshot("truck", 1000.0 + half + 20.0, ROAD.lane_center(-1), 20.9, 8.0, 2.5, merging=True)
    assert not _returns(KEEP_RIGHT_LOOKAHEAD, [truck], v=29.0)
    assert not _returns(0.0, [truck], v=29.0)  # the admission itself, not only the lookahead
    assert _returns(KEEP_RIGHT_LOOKAHEAD, [replace(truck, merging=False)], v=29.0)
    # far enough ahead for RSS's distance (50.4 m at 29 behind 20.9) after 4 s of closing: back right
    far = replace(truck, s=1000.0 + half + 90.0)
    assert rss_distance(29.0, 20.9) < 90.0 - 4.0 * (29.0 - 20.9)
    assert _returns(KEEP_RIGHT_LOOKAHEAD, [far], v=29.0)


def test_the_ego_merging_from_its_acceleration_lane_is_not_held_by_cars_in_it() -> None:
    """The ego in the acceleration lane itself merges by its own rules (lcpersona.sim.merge): a car
    ahead of it in the same lane is not moved into lane 0 for its admission."""
    road = Road(n_lanes=2, length=5000.0, entry_end=400.0)
    half = (4.8 + EGO_LEN) / 2

    def merges(other: VehicleSnapshot) -> bool:
        dec = LaneChangeDecider(road, DeciderConfig(), cruise_speed=30.0, ego_length=EGO_LEN)
        dec.lane = -1
        d = dec.update(5.0, 100.0, road.lane_center(-1), 25.0, [other])
        return d.changing and d.target_lane == 0

    ahead = VehicleSnapshot("ahead", 100.0 + half + 6.0, road.lane_center(-1), 25.0, 4.8, 1.9, merging=True)
    assert merges(ahead)
    assert not merges(replace(ahead, l=road.lane_center(0), merging=False))  # in lane 0 it refuses
