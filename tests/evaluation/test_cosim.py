"""A truthful co-simulation: SUMO sees the ego's true speed and its cut-ins as they start, ramp cars
are beside the road until SUMO moves them on, the requested density is on the road, and what SUMO
dropped, teleported or warned of is counted and logged (not printed)."""

from __future__ import annotations

import contextlib
import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lcpersona.errors import TrafficError
from lcpersona.sim.sumo_bridge import (
    EGO_ID,
    SHADOW_ID,
    STALL_TIME,
    YIELD_DECEL,
    YIELD_FLOOR,
    YIELD_UNDERCUT,
    SumoTraffic,
)
from lcpersona.sim.sumo_net import Route, load_route, netconvert_binary
from lcpersona.sim.sumo_process import TrafficDemand, load_libsumo
from lcpersona.sim.traffic import EgoPose
from lcpersona.vehicle_params import DEFAULT_VEHICLE
from tests.evaluation.random_motorway import plan_motorway, random_motorway

pytestmark = pytest.mark.slow
EMPTY = TrafficDemand(density=0.0, warmup=0.0)


def _pose(route: Route, t: float, s: float, l: float, v: float, indicator: int | None = None) -> EgoPose:
    ref = route.road.reference
    x, y = ref.to_xy(s, l)
    return EgoPose(t, x, y, ref.heading(s), v, 0.0, s, l, indicator)


def test_sumo_knows_the_ego_at_its_true_speed(small_net: Path) -> None:
    """40 m/s on a 130 km/h road: SUMO's speed of the ego is the ego's, not a speed-factor's limit."""
    route = load_route(small_net)
    tc = load_libsumo()
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1) as traffic:
        s0 = traffic.start(speed=40.0, min_start=300.0)
        s = s0
        for k in range(1, 31):
            s += 4.0
            traffic.step(0.1, _pose(route, 0.1 * k, s, 0.0, 40.0))
            assert tc.vehicle.getSpeed(EGO_ID) == pytest.approx(40.0, abs=1e-9)
        assert tc.vehicle.getSpeedFactor(EGO_ID) == 1.0


def _follower_sees(route: Route, l_ego: float, indicator: int | None = None) -> tuple[str | None, float]:
    """A SUMO car 20 m behind in the left lane; the ego drives 1 s at offset l_ego in the right lane
    (indicating the lane ``indicator``). Returns the car's leader and its lowest acceleration."""
    tc = load_libsumo()
    ref = route.road.reference
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1) as traffic:
        s0 = traffic.start(speed=30.0, min_start=300.0)
        back = ref.to_xy(s0 - 20.0, route.road.lane_center(1))
        tc.vehicle.add("f", "r0", typeID="car", depart="now", departSpeed="30")
        tc.vehicle.moveToXY("f", "", -1, back[0], back[1], tc.vehicle.getAngle(EGO_ID), keepRoute=2)
        s, leader, acc = s0, None, math.inf
        for k in range(1, 11):
            s += 3.0
            traffic.step(0.1, _pose(route, 0.1 * k, s, l_ego, 30.0, indicator))
            found = tc.vehicle.getLeader("f", 100.0)
            leader = found[0] if found else None
            acc = min(acc, tc.vehicle.getAcceleration("f"))
            assert all(o.name != SHADOW_ID for o in traffic.snapshots())
        assert traffic.collisions == [] and traffic.sumo_collisions == 0
    return leader, acc


def test_the_lane_the_ego_cuts_into_sees_it_once_its_body_crosses_the_line(small_net: Path) -> None:
    route = load_route(small_net)
    line = route.road.lane_bounds(0)[1]
    half = DEFAULT_VEHICLE.width / 2
    # the body 0.3 m over the line, the centre still 1.3 m or more inside the right lane
    over = line - half + 0.3
    assert line - over > 0.5
    leader, acc = _follower_sees(route, over)
    assert leader == SHADOW_ID
    assert acc < -1.0  # it brakes for the ego cutting in 20 m ahead of it
    leader, acc = _follower_sees(route, line - half - 0.3)  # inside its own lane: no shadow
    assert leader is None and acc > -0.5


def test_the_lane_the_ego_indicates_sees_it_from_the_start_of_the_change(small_net: Path) -> None:
    """three_lane entering at density 12, seed 1, normal L1-L3: 110 s in, the ego began a change
    from lane 2 to lane 1 while a SUMO car 18 m behind in lane 0 changed into lane 1 too, seeing the
    ego there only once its body was over the line, and braked at 4.7-5.5 m/s^2 (R157's bound: 3).
    While the ego indicates a lane its shadow stands there, body over the line or not."""
    route = load_route(small_net)
    line = route.road.lane_bounds(0)[1]
    half = DEFAULT_VEHICLE.width / 2
    inside = line - half - 0.3  # the body inside the right lane
    leader, acc = _follower_sees(route, inside, indicator=1)
    assert leader == SHADOW_ID
    assert acc < -1.0
    leader, acc = _follower_sees(route, inside, indicator=0)  # indicating its own lane: nothing
    assert leader is None and acc > -0.5


def _direct_merge_seed() -> int:
    for seed in range(40):
        lay = plan_motorway(seed)
        if any(f.kind == "on" and not f.parallel for f in lay.features):
            return seed
    raise AssertionError("no random motorway with a direct merge in 40 seeds")


def test_a_ramp_car_waiting_at_a_direct_merge_is_beside_the_road(tmp_path: Path) -> None:
    """On a random motorway with a direct merge (no acceleration lane), a car stopped at the end
    of the ramp is perceived beside the road, at its station, until it enters the junction."""
    seed = _direct_merge_seed()
    net, start, end = random_motorway(seed, tmp_path, netconvert_binary())
    route = load_route(net, start, end)
    lay = plan_motorway(seed)
    ramp = next(i for i, f in enumerate(f for f in lay.features if f.kind == "on") if not f.parallel)
    ramp_edge = f"on_{ramp}"
    tc = load_libsumo()
    ref = route.road.reference
    lo_edge = route.road.edges[0]
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1) as traffic:
        traffic.start(speed=20.0, min_start=50.0)
        length = tc.lane.getLength(f"{ramp_edge}_0")
        joins = next(j for r, j in route.on_ramps if r == ramp_edge)
        tc.route.add("ramp_route", [ramp_edge, *route.edges[route.edges.index(joins) :]])
        tc.vehicle.add("rampcar", "ramp_route", typeID="car", depart="now", departPos=f"{length - 1.0:.2f}",
                       departSpeed="0")  # fmt: skip
        tc.vehicle.setSpeed("rampcar", 0.0)
        tc.simulationStep()
        x, y = tc.vehicle.getPosition("rampcar")  # its front
        s_arr, _ = ref.to_sl_near(np.array([x]), np.array([y]), 0.0, window=route.length * 2)
        s_r = float(s_arr[0])
        traffic.step(0.1, _pose(route, 0.1, s_r - 40.0, 0.0, 20.0))
        seen = {o.name: o for o in traffic.snapshots()}
        car = seen["rampcar"]
        assert car.l + car.width / 2 <= lo_edge - 0.3 + 1e-9
        assert car.s == pytest.approx(s_r - 2.3, abs=1.5)  # its centre
        assert car.dl == 0.0


def _overpass_network(d: Path) -> Path:
    """A straight 3 km two-lane carriageway and, 1.5 km along, a road crossing over it at right
    angles (no junction: a bridge)."""
    (d / "o.nod.xml").write_text(
        '<nodes><node id="a" x="0" y="0"/><node id="b" x="3000" y="0"/>'
        '<node id="c" x="1500" y="-300"/><node id="d" x="1500" y="300"/></nodes>'
    )
    (d / "o.edg.xml").write_text(
        '<edges><edge id="main" from="a" to="b" numLanes="2" speed="33.33" width="3.75"/>'
        '<edge id="bridge" from="c" to="d" numLanes="1" speed="20" width="3.5"/></edges>'
    )
    out = d / "overpass.net.xml"
    subprocess.run(
        [netconvert_binary(), "-n", str(d / "o.nod.xml"), "-e", str(d / "o.edg.xml"), "-o", str(out),
         "--no-turnarounds", "true", "--no-warnings", "true"],
        check=True, capture_output=True,
    )  # fmt: skip
    return out


def test_a_car_on_an_overpass_is_not_in_the_ego_lane(tmp_path: Path) -> None:
    """By its position alone a car on a bridge over the motorway stands in the ego's lane (and
    crosses it at 20 m/s); by SUMO's lanes it is on another road and not perceived."""
    route = load_route(_overpass_network(tmp_path), "main", "main")
    tc = load_libsumo()
    ref = route.road.reference
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1) as traffic:
        traffic.start(speed=20.0, min_start=50.0)
        tc.route.add("over", ["bridge"])
        half = tc.lane.getLength("bridge_0") / 2
        tc.vehicle.add("bridgecar", "over", typeID="car", depart="now", departPos=f"{half:.2f}", departSpeed="20")
        tc.simulationStep()
        x, y = tc.vehicle.getPosition("bridgecar")
        s_arr, l_arr = ref.to_sl_near(np.array([x]), np.array([y]), 1500.0, window=400.0)
        assert route.road.edges[0] < float(l_arr[0]) < route.road.edges[1]  # the precondition
        traffic.step(0.1, _pose(route, 0.1, float(s_arr[0]) - 30.0, 0.0, 20.0))
        assert "bridgecar" in tc.vehicle.getIDList()
        assert [o.name for o in traffic.snapshots()] == []


@pytest.mark.parametrize("density", [12.0, 30.0])
def test_the_requested_density_is_on_the_road_before_and_during_the_drive(small_net: Path, density: float) -> None:
    route = load_route(small_net)
    demand = TrafficDemand(density=density, warmup=10.0)
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=demand, seed=3) as traffic:
        s0 = traffic.start(speed=25.0, min_start=100.0)
        assert traffic.counts.density_at_start == pytest.approx(density, rel=0.15)
        s = s0
        for k in range(1, 301):  # 30 s, the ego at 25 m/s in the right lane
            s += 2.5
            traffic.step(0.1, _pose(route, 0.1 * k, s, 0.0, 25.0))
    c = traffic.counts
    assert c.density_requested == density
    assert c.density_mean == pytest.approx(density, rel=0.15)
    assert c.teleports == 0


def test_a_vehicle_sumo_cannot_insert_is_counted_as_dropped(small_net: Path) -> None:
    route = load_route(small_net)
    tc = load_libsumo()
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1) as traffic:
        traffic.start(speed=20.0, min_start=300.0)
        lane, pos = tc.vehicle.getLaneID(EGO_ID), tc.vehicle.getLanePosition(EGO_ID)
        # onto the ego's own place, at 30 m/s: never safe, so dropped after --max-depart-delay (1 s)
        tc.vehicle.add("late", "r0", typeID="car", depart="now", departLane=lane.rsplit("_", 1)[1],
                       departPos=f"{pos - 2.0:.2f}", departSpeed="30")  # fmt: skip
        s = traffic.route.road.reference.to_sl(*tc.vehicle.getPosition(EGO_ID))[0]
        for k in range(1, 31):
            traffic.step(0.1, _pose(route, 0.1 * k, s, 0.0, 0.0))
    assert traffic.counts.vehicles_dropped == 1


def test_a_density_the_lanes_cannot_hold_is_refused(small_net: Path) -> None:
    route = load_route(small_net)
    with pytest.raises(TrafficError, match=r"does not fit: with 0.6 trucks the right lane holds at most \d+"):
        SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=60.0, truck_share=0.6)).start(speed=20.0)
    assert not load_libsumo().simulation.isLoaded()


def test_sumo_warnings_go_to_the_log_and_emergency_brakings_are_counted(
    small_net: Path, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """A SUMO car at 33 m/s towards a truck stopped 45 m ahead of it must brake at its emergency
    deceleration: SUMO warns, the warning is in the log file, not on the console, and counted."""
    route = load_route(small_net)
    tc = load_libsumo()
    ref = route.road.reference
    log = tmp_path / "logs" / "drive.log"
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1, log_path=log) as traffic:
        s0 = traffic.start(speed=20.0, min_start=300.0)
        lane1 = route.road.lane_center(1)
        for vid, vtype, ds, speed in (("stopped", "truck", 200.0, "0"), ("fast", "car", 200.0 - 16.5 - 45.0, "33")):
            x, y = ref.to_xy(s0 + ds, lane1)
            tc.vehicle.add(vid, "r0", typeID=vtype, depart="now", departSpeed=speed)
            tc.vehicle.moveToXY(vid, "", -1, x, y, tc.vehicle.getAngle(EGO_ID), keepRoute=2)
        tc.vehicle.setSpeed("stopped", 0.0)
        tc.vehicle.setSpeed("fast", 33.0)
        s = s0
        for k in range(1, 41):
            if k == 2:
                tc.vehicle.setSpeed("fast", -1)  # from here SUMO drives it
            s += 2.0
            traffic.step(0.1, _pose(route, 0.1 * k, s, 0.0, 20.0))
    assert traffic.counts.emergency_brakings >= 1
    text = log.read_text()
    assert "Vehicle 'fast' performs emergency braking" in text
    assert "emergency braking" not in capfd.readouterr().err


def test_a_vehicle_at_an_angle_to_the_road_is_perceived_with_its_extent_across_it(small_net: Path) -> None:
    """A truck turned 8 degrees towards the ego's lane (a slow lane change) reaches 1.1 m further
    sideways than its width; the planner sees that extent, not its width."""
    route = load_route(small_net)
    tc = load_libsumo()
    ref = route.road.reference
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1) as traffic:
        s0 = traffic.start(speed=5.0, min_start=300.0)
        yaw = ref.heading(s0 + 30.0) - math.radians(8.0)
        cx, cy = ref.to_xy(s0 + 30.0, route.road.lane_center(1))
        fx, fy = cx + 8.25 * math.cos(yaw), cy + 8.25 * math.sin(yaw)  # its front bumper
        tc.vehicle.add("angled", "r0", typeID="truck", depart="now", departSpeed="0")
        tc.vehicle.moveToXY("angled", "", -1, fx, fy, (90.0 - math.degrees(yaw)) % 360.0, keepRoute=2)
        tc.vehicle.setSpeed("angled", 0.0)
        traffic.step(0.1, _pose(route, 0.1, s0 + 0.5, 0.0, 5.0))
        truck = next(o for o in traffic.snapshots() if o.name == "angled")
        c, s = math.cos(math.radians(8.0)), math.sin(math.radians(8.0))
        assert truck.width == pytest.approx(2.55 * c + 16.5 * s, abs=0.05)
        assert truck.length == pytest.approx(16.5 * c + 2.55 * s, abs=0.05)
        assert truck.l == pytest.approx(route.road.lane_center(1), abs=0.05)


def test_sumo_reference_car_drives_the_route_and_counts_its_lane_changes(small_net: Path) -> None:
    route = load_route(small_net)
    empty = SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=0.0, warmup=0.0), seed=1)
    ref = empty.drive_reference(speed=30.0, min_start=300.0)
    assert ref.lane_changes == 0  # nothing to overtake: it keeps right
    assert ref.distance == pytest.approx(route.length - ref.start_s, abs=40.0)
    assert ref.travel_time == pytest.approx(ref.distance / (130 / 3.6), rel=0.1)
    assert not load_libsumo().simulation.isLoaded()
    busy = SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=12.0), seed=1)
    again = SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=12.0), seed=1)
    a, b = busy.drive_reference(speed=30.0, min_start=300.0), again.drive_reference(speed=30.0, min_start=300.0)
    assert a == b  # a seed gives one drive
    # in traffic too it drives from the ego's start to the route's end, at no more than the limit
    assert a.distance == pytest.approx(route.length - a.start_s, abs=40.0)
    assert a.travel_time >= a.distance / (130 / 3.6) - 1.0


def test_a_drive_that_stalls_stops_with_an_error(small_net: Path) -> None:
    """An ego averaging under 0.5 m/s over 300 s of simulated time has stalled; at 0.6 m/s it has not."""
    route = load_route(small_net)
    for v, stalls in ((0.6, False), (0.3, True)):
        with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1) as traffic:
            s = traffic.start(speed=v, min_start=300.0)
            t = 0.0
            with pytest.raises(TrafficError) if stalls else contextlib.nullcontext() as info:
                while t < STALL_TIME + 20.0:
                    t += 0.1
                    s += 0.1 * v
                    traffic.step(0.1, _pose(route, t, s, 0.0, v))
        if stalls:
            assert info is not None
            assert str(info.value).startswith(f"the drive stalled: the ego moved {0.3 * STALL_TIME:.0f} m from t = ")
            assert t == pytest.approx(STALL_TIME, abs=0.25)
        else:
            assert t > STALL_TIME + 19.0


def test_a_drive_over_its_wall_time_budget_stops_with_an_error(small_net: Path) -> None:
    route = load_route(small_net)
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=EMPTY, seed=1, wall_budget=0.2) as traffic:
        s = traffic.start(speed=30.0, min_start=300.0)
        t = 0.0
        with pytest.raises(TrafficError, match=r"the drive stalled: \d+ s of wall time \(the budget is 0.2 s\)"):
            for _ in range(200_000):
                t += 0.1
                s += 3.0
                traffic.step(0.1, _pose(route, t, s, 0.0, 30.0))
        assert t < 10_000.0  # it stopped on the budget, not at the end of the loop


def test_evaluate_refuses_a_route_slower_than_30_kmh(
    small_net: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A network whose lanes allow 0.5 m/s used to run past 300 s per drive."""
    from lcpersona.cli import run

    slow = tmp_path / "slow.net.xml"
    slow.write_text(re.sub(r'speed="[0-9.]+"', 'speed="0.50"', small_net.read_text()))
    assert (
        run(["evaluate", "--net", str(slow), "--styles", "normal", "--levels", "L2", "--out", str(tmp_path / "o")]) == 2
    )
    err = capsys.readouterr().err
    assert err.strip() == (
        f"Error: {slow}: the route's lanes allow at most 0.5 m/s (1.8 km/h); evaluate drives motorways and "
        "needs a limit of at least 30 km/h."
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("ego_v", [24.0, 0.0, 34.0])
def test_a_sumo_driver_asked_to_let_the_ego_in_slows_gently(small_net: Path, ego_v: float) -> None:
    """The ego asks a car 40 m behind in the left lane (30 m/s) to let it in, every cycle for 15 s:
    the car slows at YIELD_DECEL, down to the ego's speed less YIELD_UNDERCUT, and for an ego that
    stands (behind a broken-down car) to YIELD_FLOOR of its speed, not to a stop. Behind an ego
    faster than itself (passing it to merge in front) it eases off by YIELD_UNDERCUT."""
    route = load_route(small_net)
    ref = route.road.reference
    tc = load_libsumo()
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=0.0, warmup=0.0), seed=1) as traffic:
        s0 = traffic.start(speed=24.0, min_start=300.0)
        x, y = ref.to_xy(s0 - 40.0, route.road.lane_center(1))
        tc.vehicle.add("car", "r0", typeID="car", depart="now", departSpeed="30")
        tc.vehicle.moveToXY("car", "", -1, x, y, tc.vehicle.getAngle("ego"), keepRoute=2)
        tc.vehicle.setSpeed("car", 30.0)
        t, s = 0.0, s0
        for k in range(10):  # settle at 30 m/s
            if k == 5:
                tc.vehicle.setSpeed("car", -1)
            t, s = t + 0.1, s + 2.4
            traffic.step(0.1, EgoPose(t, *ref.to_xy(s, 0.0), ref.heading(s), 24.0, 0.0, s, 0.0))
        v0, speeds = tc.vehicle.getSpeed("car"), []
        for _ in range(150):  # 15 s of asking, every planning cycle
            traffic.yield_to("car", ego_v)
            t, s = t + 0.1, s + 2.4
            traffic.step(0.1, EgoPose(t, *ref.to_xy(s, 0.0), ref.heading(s), 24.0, 0.0, s, 0.0))
            speeds.append(tc.vehicle.getSpeed("car"))
        traffic.yield_to("ego", 24.0)  # itself, and names SUMO does not know: nothing happens
        traffic.yield_to("nobody", 24.0)
    # about YIELD_DECEL over the first second (SUMO's slowDown ramps; the first step starts from the
    # settled speed)
    assert v0 - speeds[9] == pytest.approx(1.0 * YIELD_DECEL, abs=0.25)
    assert min(b - a for a, b in zip(speeds[1:], speeds[:-1], strict=True)) >= -1e-6  # it only slows
    assert max(a - b for a, b in zip(speeds[1:], speeds[:-1], strict=True)) <= 0.1 * YIELD_DECEL + 0.02
    floor = max(min(ego_v, v0) - YIELD_UNDERCUT, YIELD_FLOOR * v0)
    assert min(speeds) == pytest.approx(floor, abs=0.15)  # and no lower than that
    assert traffic.counts.yielded == 1
