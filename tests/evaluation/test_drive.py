"""Drives in real SUMO traffic: end to end, reproducible, reactive, with footprint collisions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lcpersona.errors import TrafficError
from lcpersona.evaluation.drive import START_STATION, DriveConfig, _ego_demand, drive
from lcpersona.params import PAPER_TABLE
from lcpersona.sim.sumo_bridge import START_MIN_CLEARANCE, SumoTraffic
from lcpersona.sim.sumo_net import load_route, netconvert_binary, shipped_networks
from lcpersona.sim.sumo_process import TrafficDemand, load_libsumo
from lcpersona.sim.traffic import EgoPose
from lcpersona.vehicle_params import DEFAULT_VEHICLE
from tests.evaluation.random_motorway import random_motorway

pytestmark = pytest.mark.slow


def test_a_short_route_end_to_end(small_net: Path) -> None:
    # at density 12 this seed's traffic holds the ego behind a 79 km/h car, every gap in the faster
    # left lane refused by R157's follower model, until the car behind is asked to let it in
    res = drive(PAPER_TABLE[("normal", "L2")], 1, DriveConfig(net=small_net))
    run = res.run
    assert run["yielded"] >= 1
    assert run["reached_end"]
    assert run["collisions"] == 0 and run["sumo_collisions"] == 0
    # a fallback cycle or a few where a merge queue brakes in front of a change (at most 1 %)
    assert run["plan_failures"] <= 0.01 * run["plan_cycles"]
    assert run["n_lane_changes"] >= 1
    assert run["incomplete"] <= 1  # a change the end of the route cut short
    assert run["distance"] > 1800.0  # from the start past 300 m to the planner horizon before the end
    assert 20.0 < run["mean_speed"] <= 130 / 3.6 + 0.5
    assert run["max_vehicles_seen"] >= 5  # there is traffic around the ego
    for e in res.events:
        assert 1.0 < e["T_lc"] < 10.0
        assert 0.0 < e["max_abs_ay"] < 10.0
        assert e["min_ttc"] > 0.0 and e["follower_decel"] >= 0.0
        assert abs(e["to_lane"] - e["from_lane"]) == 1
        # the lane change's own a_y differs from the felt one by at most the curve's v^2 / R (R = 1200 m)
        assert abs(e["max_abs_ay_lc"] - e["max_abs_ay"]) <= (130 / 3.6) ** 2 / 1200 + 0.05
        assert e["E_ay_lc"] >= 0.0


def test_a_seed_gives_the_same_drive_twice_and_another_seed_another(small_net: Path) -> None:
    cfg = DriveConfig(net=small_net)
    a = drive(PAPER_TABLE[("aggressive", "L1")], 7, cfg)
    b = drive(PAPER_TABLE[("aggressive", "L1")], 7, cfg)
    c = drive(PAPER_TABLE[("aggressive", "L1")], 8, cfg)
    strip = lambda run: {k: v for k, v in run.items() if k != "wall_time"}  # noqa: E731
    assert strip(a.run) == strip(b.run)
    assert a.events == b.events
    assert np.array_equal(a.path, b.path)
    assert strip(a.run) != strip(c.run)


def _pose(route, t: float, s: float, l: float, v: float) -> EgoPose:
    ref = route.road.reference
    x, y = ref.to_xy(s, l)
    return EgoPose(t, x, y, ref.heading(s), v, 0.0, s, l)


def test_a_sumo_follower_brakes_when_the_ego_cuts_in(small_net: Path) -> None:
    """An empty road but for one SUMO car 12 m behind the ego in the left lane, both at 30 m/s.
    Kept in its lane the ego leaves the car alone; moved into the left lane it makes it brake."""
    route = load_route(small_net)
    tc = load_libsumo()
    decel = {}
    for cut_in in (False, True):
        with SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=0.0, warmup=0.0), seed=1) as traffic:
            s0 = traffic.start(speed=30.0, min_start=300.0)
            back = route.road.reference.to_xy(s0 - 12.0, route.road.lane_center(1))
            tc.vehicle.add("follower", "r0", typeID="car", depart="now", departSpeed="30")
            tc.vehicle.moveToXY("follower", "", -1, back[0], back[1], tc.vehicle.getAngle("ego"), keepRoute=2)
            tc.vehicle.setSpeed("follower", 30.0)
            t, s, accel = 0.0, s0, []
            for k in range(60):  # 6 s at 10 Hz
                l = route.road.lane_center(1) * min(k / 30.0, 1.0) if cut_in else 0.0
                if k == 5:
                    tc.vehicle.setSpeed("follower", -1)  # from here SUMO drives it
                t, s = t + 0.1, s + 3.0
                traffic.step(0.1, _pose(route, t, s, l, 30.0))
                accel.append(tc.vehicle.getAcceleration("follower"))
            decel[cut_in] = -min(accel[6:])
            if cut_in:
                # the car is logged behind the ego's shadow while the body reaches over the line, then
                # right behind the ego: its braking is in one or the other
                log = traffic.log.arrays()
                logged = np.fmin(log["follower_accel"], log["shadow_follower_accel"])
                assert np.nanmin(logged) == pytest.approx(min(accel), abs=1e-9)
                assert set(traffic.log.shadow_follower) == {"", "follower"}
                # what its IDM asks for behind the ego bounds the braking counted against a change:
                # this one it asks for all of
                asked = np.fmax(
                    _ego_demand(log["follower_gap"], log["follower_v"], log["ego_v"]),
                    _ego_demand(log["shadow_follower_gap"], log["shadow_follower_v"], log["ego_v"]),
                )
                k = int(np.nanargmin(logged))
                assert asked[k] > -logged[k] > 1.0
    assert decel[False] < 0.1
    assert decel[True] > 1.0


def test_collisions_come_from_the_footprints(small_net: Path) -> None:
    route = load_route(small_net)
    tc = load_libsumo()
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=0.0, warmup=0.0), seed=1) as traffic:
        s0 = traffic.start(speed=20.0, min_start=300.0)
        ahead = route.road.reference.to_xy(s0 + 40.0, 0.0)
        tc.vehicle.add("slow", "r0", typeID="truck", depart="now", departSpeed="0")
        tc.vehicle.moveToXY("slow", "", -1, ahead[0], ahead[1], tc.vehicle.getAngle("ego"), keepRoute=2)
        tc.vehicle.setSpeed("slow", 0.0)
        t, s = 0.0, s0
        while t < 4.0 and not traffic.collisions:
            t, s = t + 0.1, s + 2.0
            traffic.step(0.1, _pose(route, t, s, 0.0, 20.0))
        assert [v for _, v in traffic.collisions] == ["slow"]
        # the ego's front bumper reached the truck's rear: 40 m ahead of the start, less the truck
        # (16.5 m, its front is at s0 + 40) and the ego's front overhang from the rear axle
        front = DEFAULT_VEHICLE.wheel_base / 2 + DEFAULT_VEHICLE.length / 2
        assert s + front == pytest.approx(s0 + 40.0 - 16.5, abs=2.5)


def test_a_second_simulation_in_one_process_is_refused(small_net: Path) -> None:
    route = load_route(small_net)
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=0.0, warmup=0.0)) as first:
        first.start(speed=20.0)
        second = SumoTraffic(route, DEFAULT_VEHICLE)
        with pytest.raises(TrafficError, match="already running in this process"):
            second.start(speed=20.0)


@pytest.mark.parametrize(
    ("network", "preset"),
    [("three_lane", ("aggressive", "L1")), ("three_lane", ("conservative", "L3")),
     ("lane_drop", ("aggressive", "L1")), ("lane_drop", ("conservative", "L3"))],
)  # fmt: skip
def test_the_shipped_networks_are_driven_end_to_end_without_a_violation(network: str, preset: tuple[str, str]) -> None:
    run = drive(PAPER_TABLE[preset], 1, DriveConfig(net=shipped_networks()[network])).run
    assert run["reached_end"]
    assert run["collisions"] == run["sumo_collisions"] == 0
    assert run["offroad"] == run["loss_of_control"] == run["r79_violations"] == 0
    assert run["follower_decel_over_3"] == 0
    assert run["n_lane_changes"] >= 3
    assert run["longest_standstill"] <= 10.0
    assert run["density_at_start"] == pytest.approx(12.0, rel=0.15)
    assert run["teleports"] == 0


def test_an_unseen_random_motorway_is_driven_end_to_end(tmp_path: Path) -> None:
    """A motorway from the seeded generator (written apart from lcpersona's builder, not tuned on):
    a direct-merge on-ramp and an acceleration-lane one on 3.3 km of two lanes."""
    net, start, end = random_motorway(3, tmp_path, netconvert_binary())
    run = drive(PAPER_TABLE[("normal", "L2")], 1, DriveConfig(net=net, start_edge=start, end_edge=end)).run
    assert run["reached_end"]
    assert run["collisions"] == run["sumo_collisions"] == 0
    assert run["offroad"] == run["loss_of_control"] == run["r79_violations"] == 0
    assert run["n_lane_changes"] >= 3
    assert run["longest_standstill"] <= 10.0


def test_the_ego_does_not_start_in_the_gap_a_ramp_car_merges_into(tmp_path: Path) -> None:
    """Random 33 at density 30 (drawn after the merge work, not tuned on): the rightmost lane's
    largest gap is beside an acceleration lane, where SUMO's drivers open it for a ramp car. Before,
    the ego started in it and the ramp car ran into it 1.3 s later (every preset). Now a vehicle in
    the lane to the right of the ego's counts for the start's room: none is within
    START_MIN_CLEARANCE of the ego's body, and the first 20 s have no collision."""
    net, start, end = random_motorway(33, tmp_path, netconvert_binary())
    cfg = DriveConfig(net=net, start_edge=start, end_edge=end, demand=TrafficDemand(density=30.0), max_duration=20.0)
    route = cfg.route()
    road = route.road
    lo0 = road.lane_bounds(0)[0]
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=cfg.demand, seed=1, ego_lane=0) as traffic:
        s0 = traffic.start(speed=cfg.start_speed, min_start=START_STATION)
        centre = s0 + DEFAULT_VEHICLE.center_offset
        right = [o for o in traffic.snapshots() if lo0 - road.lane_width <= o.l < lo0]
        gaps = [abs(o.s - centre) - (o.length + DEFAULT_VEHICLE.length) / 2 for o in right]
    assert min(gaps, default=math.inf) >= START_MIN_CLEARANCE
    run = drive(PAPER_TABLE[("normal", "L2")], 1, cfg).run
    assert run["start_s"] == s0
    assert run["collisions"] == run["sumo_collisions"] == 0


def test_a_follower_braking_for_another_car_is_not_the_change_s_doing() -> None:
    """three_lane at density 30, seed 1, normal L1: 45 s in the ego returns from lane 2 to 1 and its
    new follower, 37 m back at 20 m/s, later brakes at 4.5 m/s^2 (SUMO's driver) while the ego 54 m
    ahead of it slows at under 2: it brakes with the car beside it in lane 2, which it may not pass
    on the right and which brakes for its own leader. Before, the whole 4.5 m/s^2 went to the ego
    (the follower was closing in on it); now what the follower's IDM asks for behind the ego bounds
    it. The observed braking is kept beside it."""
    cfg = DriveConfig(net=shipped_networks()["three_lane"], demand=TrafficDemand(density=30.0), max_duration=60.0)
    res = drive(PAPER_TABLE[("normal", "L1")], 1, cfg)
    back = [e for e in res.events if e["from_lane"] == 2 and e["to_lane"] == 1 and 40.0 < e["t_start"] < 50.0]
    assert len(back) == 1
    e = back[0]
    assert e["follower_decel_observed"] > 4.0  # SUMO's driver braked that hard ...
    assert e["follower_decel"] < 2.0  # ... but not for the ego
    assert res.run["follower_decel_over_3"] == 0
    for ev in res.events:
        assert 0.0 <= ev["follower_decel"] <= ev["follower_decel_observed"] + 1e-12


def test_a_return_is_not_begun_beside_a_truck_about_to_merge_from_the_acceleration_lane() -> None:
    """Seed 3 of the default route, normal L1, to 150 s: the code before gave up two returns to
    lane 0. At 142.9 s a truck in the acceleration lane after the second on-ramp (SUMO lane
    main5_0) moved into lane 0 20 m ahead 0.1 s after the return began. A vehicle in an
    acceleration lane (``Route.merging``) now counts as in lane 0 for a change into it, so that
    return is not begun. The other, at 130.4 s, is the ego speeding up behind a slower car once
    under way (docs/evaluation.md, "Returns given up half-way"), and stays."""
    res = drive(PAPER_TABLE[("normal", "L1")], 3, DriveConfig(max_duration=150.0))
    assert res.run["aborts"] == 1
    assert res.run["collisions"] == 0 and res.run["follower_decel_over_3"] == 0
    assert res.run["n_lane_changes"] >= 3
