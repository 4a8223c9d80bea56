"""Merging from an acceleration lane (lane -1 of a road with ``entry_end``): which gap the car aims
for and where in it, the driver it asks to open a gap, and what the decider does with a lane that
ends (never back into it once over the line, never into it to keep right)."""

from __future__ import annotations

import pytest

from lcpersona.safety.rules import admit
from lcpersona.sim.decider import ASK_AHEAD, ASK_BESIDE, LaneChangeDecider
from lcpersona.sim.merge import LANE_END_DECELERATION, LANE_END_MARGIN, PULL_OUT_ROOM, choose_gap, stop_room
from lcpersona.sim.road import Road
from lcpersona.sim.scenario import DeciderConfig
from lcpersona.sim.speed_planning import STOP_GAP
from lcpersona.sim.traffic import VehicleSnapshot

EGO_LEN = 4.933
ROAD = Road(n_lanes=2, length=2000.0, entry_end=250.0)
LO, HI = ROAD.lane_bounds(0)


def _car(name: str, s: float, v: float, lane: int = 0) -> VehicleSnapshot:
    return VehicleSnapshot(name, s, ROAD.lane_center(lane), v, 4.8, 1.9)


def test_stop_room_is_a_steady_stop_at_the_lane_end_deceleration_plus_the_margin() -> None:
    assert stop_room(24.0) == pytest.approx(24.0**2 / (2 * LANE_END_DECELERATION) + LANE_END_MARGIN)
    assert stop_room(24.0, margin=False) == pytest.approx(72.0)  # 4 m/s^2


def test_the_car_aims_for_the_admitted_place_in_a_gap_not_its_centre() -> None:
    # a 60 m gap at 21 m/s beside the car: at its centre R157's follower model refuses (a follower
    # needs more room than a leader), further forward it is admitted
    rear, front = _car("rear", 75.0, 21.0), _car("front", 140.0, 21.0)
    centre = 0.5 * (rear.s + rear.length / 2 + front.s - front.length / 2)
    assert not admit(centre, 21.0, EGO_LEN, [rear, front], LO, HI).ok
    gap = choose_gap(100.0, 21.0, EGO_LEN, [rear, front], LO, HI, room=150.0, limit=33.0)
    assert gap is not None and (gap.front, gap.rear) == ("front", "rear")
    assert not gap.cooperative and gap.center > centre + 5.0
    assert admit(gap.center, 21.0, EGO_LEN, [rear, front], LO, HI).ok
    # it closes in on that place: faster than the gap, by the distance over ALIGN_TIME
    assert gap.merge_speed > 21.0


def test_a_refused_gap_with_a_driver_behind_is_aimed_for_as_cooperative() -> None:
    # dense traffic: 30 m from front to front at 20 m/s, no place admitted anywhere
    lane = [_car(f"c{k}", 40.0 + 30.0 * k, 20.0) for k in range(6)]
    gap = choose_gap(100.0, 20.0, EGO_LEN, lane, LO, HI, room=150.0, limit=33.0)
    assert gap is not None and gap.cooperative and not gap.late
    assert gap.rear != "" and abs(gap.center - 100.0) < 30.0


def test_a_gap_too_short_to_open_is_not_aimed_for() -> None:
    lane = [_car(f"c{k}", 40.0 + 12.0 * k, 20.0) for k in range(12)]  # 7 m bumper to bumper
    gap = choose_gap(100.0, 20.0, EGO_LEN, lane, LO, HI, room=150.0, limit=33.0)
    # only the open stretch behind them all (its one vehicle, c0, ahead of it) is left
    assert gap is not None and (gap.front, gap.rear) == ("c0", "") and gap.center < 40.0


def test_a_gap_ahead_out_of_reach_is_dropped_and_one_behind_is_the_last_resort() -> None:
    # 20 m of lane left at 20 m/s, the car beside the first of the cars: nothing ahead can be
    # reached; the car drops back behind them all
    lane = [_car(f"c{k}", 95.0 + 30.0 * k, 20.0) for k in range(4)]
    gap = choose_gap(90.0, 20.0, EGO_LEN, lane, LO, HI, room=20.0, limit=33.0)
    assert gap is not None and gap.late and (gap.front, gap.rear) == ("c0", "")
    assert gap.center < 90.0 and gap.merge_speed < 20.0


def test_a_gap_the_car_is_beside_is_never_out_of_reach() -> None:
    # the same lane, the car 5 m ahead of c0 (inside the gap to c1): it only adapts its speed there
    lane = [_car(f"c{k}", 95.0 + 30.0 * k, 20.0) for k in range(4)]
    gap = choose_gap(105.0, 20.0, EGO_LEN, lane, LO, HI, room=20.0, limit=33.0)
    assert gap is not None and not gap.late and (gap.front, gap.rear) == ("c1", "c0")


def _decider() -> LaneChangeDecider:
    return LaneChangeDecider(ROAD, DeciderConfig(), cruise_speed=33.0, ego_length=EGO_LEN, safety=True)


def test_the_change_left_of_an_ending_lane_is_mandatory_and_asks_the_gap_s_driver() -> None:
    dec = _decider()
    lane = [_car(f"c{k}", 40.0 + 30.0 * k, 20.0) for k in range(6)]
    d = dec.update(0.0, 100.0, ROAD.lane_center(-1), 20.0, lane)
    assert not d.changing and d.merge_speed is not None
    assert dec.gap is not None and d.ask == dec.gap[1]  # beside its cooperative gap: asks at once
    rear = next(o for o in lane if o.name == d.ask)
    assert rear.s < 100.0 and abs(100.0 - rear.s) < ASK_BESIDE + 30.0


@pytest.mark.parametrize("rear_s", [110.0, 130.0, 150.0])
def test_a_car_slow_at_its_lane_s_end_asks_the_driver_coming_up_in_time(rear_s: float) -> None:
    # 25 m before the end at 2 m/s, beside the rear of a car ("a") that leaves no gap ahead the car
    # could reach; the next gap ("b" / "c", at 22 m/s) comes up from behind: its place is more than
    # ASK_BESIDE behind the car but reaches it within ASK_AHEAD, so its rear driver is asked now to
    # ease off, whether the gap was judged open (at its own speed) or one to be opened
    lane = [_car("a", 228.0, 22.0), _car("b", 206.0, 22.0), _car("c", rear_s, 22.0)]
    dec = _decider()
    d = dec.update(0.0, 225.0, ROAD.lane_center(-1), 2.0, lane)
    gap = choose_gap(225.0, 2.0, EGO_LEN, lane, LO, HI, room=25.0, limit=33.0)
    assert gap is not None and (gap.front, gap.rear) == ("b", "c") and dec.gap == ("b", "c")
    assert ASK_BESIDE < 225.0 - gap.center < ASK_AHEAD * (22.0 - 2.0)
    assert d.ask == "c" and not d.changing
    # the same gap at the same distance, the car at the gap's speed: it is not coming up yet
    d = _decider().update(0.0, 225.0, ROAD.lane_center(-1), 22.0, lane)
    assert d.ask == ""


def test_the_asked_driver_is_asked_through_the_change() -> None:
    dec = _decider()
    dec.update(0.0, 100.0, ROAD.lane_center(-1), 20.0, [_car("f", 160.0, 20.0), _car("r", 90.0, 20.0)])
    dec.asked = "r"  # asked in the last cycle; now the gap is open: the change starts
    d = dec.update(0.1, 102.0, ROAD.lane_center(-1), 20.0, [_car("f", 190.0, 20.0), _car("r", 40.0, 20.0)])
    assert d.changing and d.target_lane == 0 and d.ask == "r"
    d = dec.update(0.2, 104.0, -1.0, 20.0, [_car("f", 192.0, 20.0), _car("r", 42.0, 20.0)])
    assert d.changing and d.ask == "r"


def test_over_the_line_from_an_ending_lane_the_change_completes_even_when_refused() -> None:
    dec = _decider()
    d = dec.update(0.0, 150.0, ROAD.lane_center(-1), 24.0, [])
    assert d.changing and d.target_lane == 0
    # a fast car closes in behind in lane 0: the change is refused now, but the car is over the line
    # (l = -0.6, lane 0) and the lane it left ends 100 m on: returning is no option
    fast = _car("fast", 130.0, 32.0)
    assert not admit(152.0, 24.0, EGO_LEN, [fast], LO, HI).ok
    d = dec.update(0.1, 152.0, -0.6, 24.0, [fast])
    assert d.changing and d.target_lane == 0 and dec.aborts == 0


@pytest.mark.parametrize(("s", "returns"), [(230.0, False), (200.0, True)])
def test_a_refused_change_returns_only_where_the_car_can_stop_before_its_lane_s_end(s: float, returns: bool) -> None:
    # random 22 at density 30: refused half-way 14 m before the end at 6 m/s, aggressive L3 was sent
    # back and ran off the road's edge where its lane ended. At 10 m/s, 20 m before the end (centre;
    # front bumper 17.5 m), the car cannot stop the speed plan's STOP_GAP before the end: it goes on
    dec = _decider()
    d = dec.update(0.0, s, ROAD.lane_center(-1), 10.0, [])
    assert d.changing and d.target_lane == 0
    fast = _car("fast", s - 25.0, 24.0)  # closing in behind in lane 0: refused now
    assert not admit(s + 1.0, 10.0, EGO_LEN, [fast], LO, HI).ok
    d = dec.update(0.1, s + 1.0, ROAD.lane_center(-1) + 0.3, 10.0, [fast])
    room = ROAD.entry_end - (s + 1.0) - EGO_LEN / 2 - STOP_GAP
    assert (room >= stop_room(10.0, margin=False)) is returns  # 12.5 m at 4 m/s^2
    assert d.changing is not returns and dec.aborts == int(returns)


def test_the_same_refusal_on_a_through_lane_returns_the_car() -> None:
    road = Road(n_lanes=3, length=2000.0)
    dec = LaneChangeDecider(road, DeciderConfig(), cruise_speed=33.0, ego_length=EGO_LEN, safety=True)
    slow = VehicleSnapshot("slow", 175.0, road.lane_center(0), 15.0, 4.8, 1.9)
    d = dec.update(0.0, 150.0, road.lane_center(0), 24.0, [slow])
    assert d.changing and d.target_lane == 1
    lo, hi = road.lane_bounds(1)
    fast = VehicleSnapshot("fast", 130.0, road.lane_center(1), 32.0, 4.8, 1.9)
    assert not admit(152.0, 24.0, EGO_LEN, [fast], lo, hi).ok
    d = dec.update(0.1, 152.0, 1.9, 24.0, [fast])  # over the line into lane 1; its own lane is clear
    assert not d.changing and d.target_lane == 0 and dec.aborts == 1  # it goes back


def test_keeping_right_never_moves_into_a_lane_that_ends() -> None:
    dec = _decider()
    dec.lane = 0  # merged already, the acceleration lane still beside the car, and empty
    for k in range(30):
        d = dec.update(10.0 + 0.1 * k, 60.0 + 2.0 * k, ROAD.lane_center(0), 24.0, [])
        assert not d.changing and d.target_lane == 0


def _stand_then_pull_out(road: Road, key: tuple[str, str]) -> tuple[float, float, float]:
    """The planner alone (real OSQP QPs) on an acceleration lane ending at 250 m: 20 m/s with lane 0
    refused (it plans in lane -1) until it stands, then 8 s of a change into lane 0. Returns (room
    to the end when it stood [m], metres moved while changing, l at the end)."""
    from lcpersona.params import PAPER_TABLE
    from lcpersona.sim.planner import Planner
    from lcpersona.sim.speed_planning import PlanStart
    from lcpersona.vehicle_params import DEFAULT_VEHICLE

    veh = DEFAULT_VEHICLE
    params = PAPER_TABLE[key]
    planner = Planner(road, veh, cruise_speed=30.0, speed_limit=36.1)
    st = PlanStart(s=100.0, v=20.0, a=0.0, l=road.lane_center(-1), dl=0.0, ddl=0.0)
    t = 0.0
    for lane, cycles in ((-1, 300), (0, 80)):
        if lane == 0:
            room, s0 = road.entry_end - (st.s + veh.front_offset), st.s
        for _ in range(cycles):
            plan = planner.plan(t, st, lane, params, [], 0.1)
            t += 0.1
            s, v, a = plan.at_time(t)
            l, dl, ddl = plan.at_station(s) if lane == 0 else (st.l, 0.0, 0.0)
            st = PlanStart(s=s, v=max(v, 0.0), a=a, l=l, dl=dl, ddl=ddl)
    return room, st.s - s0, st.l


@pytest.mark.parametrize("key", [("conservative", "L2"), ("aggressive", "L3")])
def test_a_car_that_stood_at_its_lane_s_end_can_pull_out_from_rest(key: tuple[str, str]) -> None:
    # random 24's stall: conservative L2 stood 9.4 m before the end (the speed plan's 10 m before the
    # wall at the end), too close to move out from rest: it crept 6 m to l = -2.7 and stood for good
    road = Road(n_lanes=2, length=2000.0, entry_end=250.0, lane_width=3.5)
    room, moved, l_end = _stand_then_pull_out(road, key)
    assert room == pytest.approx(STOP_GAP + PULL_OUT_ROOM, abs=1.0)  # measured 15.4 m
    # 8 s later the car is in lane 0 (its centre within a metre of the lane's) and under way
    assert moved > 50.0 and abs(l_end) < 1.0


def _catch_up(params_key: tuple[str, str], merge_speed: float | None) -> tuple[float, float]:
    """The planner alone (real OSQP QPs) on an acceleration lane ending at 250 m, from 22.2 m/s at
    s = 60 m, planning to stay in lane -1 with the decider's merge speed: (speed after 2.5 s,
    largest acceleration over them)."""
    from lcpersona.params import PAPER_TABLE
    from lcpersona.sim.planner import Planner
    from lcpersona.sim.speed_planning import PlanStart
    from lcpersona.vehicle_params import DEFAULT_VEHICLE

    road = Road(n_lanes=2, length=2000.0, entry_end=250.0, lane_width=3.5)
    planner = Planner(road, DEFAULT_VEHICLE, cruise_speed=30.0, speed_limit=36.1)
    planner.merge_speed = merge_speed
    st = PlanStart(s=60.0, v=22.2, a=0.0, l=road.lane_center(-1), dl=0.0, ddl=0.0)
    t, a_max = 0.0, 0.0
    for _ in range(25):
        plan = planner.plan(t, st, -1, PAPER_TABLE[params_key], [], 0.1)
        t += 0.1
        s, v, a = plan.at_time(t)
        st = PlanStart(s=s, v=v, a=a, l=st.l, dl=0.0, ddl=0.0)
        a_max = max(a_max, a)
    return st.v, a_max


def test_a_gentle_style_catches_up_with_its_merge_speed_as_firmly_as_the_firmest_preset(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from lcpersona.params import PAPER_TABLE
    from lcpersona.sim.merge import catch_up_weights

    calm = PAPER_TABLE["conservative", "L2"]
    firm = catch_up_weights(calm)
    assert (firm.w_v, firm.w_a, firm.w_j) == (30.0, 0.3, 0.2)  # aggressive L1's speed weights
    assert firm.replace(w_v=calm.w_v, w_a=calm.w_a, w_j=calm.w_j) == calm  # the rest is the style's
    assert catch_up_weights(PAPER_TABLE["aggressive", "L1"]) == PAPER_TABLE["aggressive", "L1"]
    # random 24 (docs/evaluation.md): 22.2 m/s, the gap's driver behind at 24.9 m/s
    v_calm, a_calm = _catch_up(("conservative", "L2"), 24.9)
    v_aggr, _ = _catch_up(("aggressive", "L1"), 24.9)
    # within 0.2 m/s of the gap's speed after 2.5 s, as aggressive L1 (measured 24.96 and 24.91
    # m/s), at no more than conservative's own a_max (measured 2.28 m/s^2)
    assert v_calm > 24.7 and v_aggr > 24.7 and a_calm <= calm.a_max + 1e-6
    # the style's own weights (catching up switched off): 24.27 m/s, at most 1.14 m/s^2
    import lcpersona.sim.merge as merge

    monkeypatch.setattr(merge, "CATCH_UP", float("inf"))
    v_own, a_own = _catch_up(("conservative", "L2"), 24.9)
    assert v_own < 24.5 and a_own < 1.5


def test_a_car_braking_for_its_lane_s_end_pulls_out_with_its_own_weights() -> None:
    from lcpersona.params import PAPER_TABLE
    from lcpersona.sim.merge import catching_up, stop_room
    from lcpersona.sim.planner import Planner
    from lcpersona.sim.speed_planning import PlanStart
    from lcpersona.vehicle_params import DEFAULT_VEHICLE

    road = Road(n_lanes=2, length=2000.0, entry_end=250.0, lane_width=3.5)
    planner = Planner(road, DEFAULT_VEHICLE, cruise_speed=30.0, speed_limit=36.1)
    planner.merge_speed = 24.9
    for s, up in ((60.0, True), (200.0, False)):  # 186 m and 46 m before the end, stop room 71.6 m
        st = PlanStart(s=s, v=22.2, a=0.0, l=road.lane_center(-1), dl=0.0, ddl=0.0)
        planner.plan(0.0, st, -1, PAPER_TABLE["conservative", "L2"], [], 0.1)
        assert planner.catching_up is up
    assert 250.0 - 200.0 < stop_room(22.2) < 250.0 - 60.0
    assert catching_up(24.9, 22.2, braking_for_end=False) and not catching_up(24.9, 22.2, braking_for_end=True)
    assert not catching_up(None, 22.2, braking_for_end=False) and not catching_up(22.6, 22.2, braking_for_end=False)
