"""A route that enters the motorway from an on-ramp: the carriageway behind the road's start is
perceived by SUMO's lanes, the background traffic comes from there (not out of nowhere beside the
acceleration lane), and every style merges from the acceleration lane before it ends, with the
same safety margins (no follower braking past UN R157's 3 m/s^2, no collision)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import sumolib

from lcpersona.params import PAPER_TABLE
from lcpersona.safety.rules import R79_DECELERATION
from lcpersona.sim.sumo_bridge import SumoTraffic
from lcpersona.sim.sumo_net import load_route, shipped_networks
from lcpersona.sim.sumo_process import TrafficDemand, routes_xml
from lcpersona.vehicle_params import DEFAULT_VEHICLE

pytestmark = pytest.mark.slow
NET = shipped_networks()["three_lane"]


@pytest.fixture(scope="module")
def route():
    return load_route(NET, "entryramp0", "main2")


def test_the_carriageway_before_an_entering_road_is_mapped_to_its_lanes(route) -> None:
    net = sumolib.net.readNet(str(NET), withInternal=True)
    main0 = net.getEdge("main0")
    assert route.entry_from == ("entryramp0",) and route.road.entry_end == pytest.approx(243.66, abs=0.5)
    assert route.upstream_edges == (("main0", pytest.approx(route.upstream["main0_0"][1])),)
    for k in range(3):
        lane, start = route.upstream[f"main0_{k}"]
        via = route.upstream[f":entry0a_1_{k}"]
        # main0's lane k runs into road lane k; it starts its own length plus the junction before 0
        assert lane == k and via[0] == k
        assert start == pytest.approx(via[1] - main0.getLane(k).getLength(), abs=1e-6)
        assert via[1] < 0.0 and f"main0_{k}" not in route.off_route
    assert route.entry_speed == pytest.approx(80.0 / 3.6, abs=0.01)


def test_the_entering_route_s_traffic_comes_from_the_carriageway_behind_it(route) -> None:
    xml = routes_xml(route, TrafficDemand(density=12.0), 1, DEFAULT_VEHICLE)
    assert '<route id="u0" edges="main0 main1 main2"/>' in xml
    flows = re.findall(r'<flow id="in\.[a-z]+\.\d+" type="[a-z]+" route="(\w+)"', xml)
    assert flows and set(flows) == {"u0"}
    upstream_fill = re.findall(r'id="fill\.\d+" type="\w+" route="u0" depart="0" departLane="(\d)"', xml)
    # main0 is 1197 m long: about 12 vehicles per km on each of its three lanes
    assert 30 <= len(upstream_fill) <= 50 and set(upstream_fill) == {"0", "1", "2"}


def test_vehicles_behind_the_road_s_start_are_perceived_in_their_lanes(route) -> None:
    with SumoTraffic(route, DEFAULT_VEHICLE, demand=TrafficDemand(density=12.0), seed=1, ego_lane=-1) as traffic:
        traffic.start(speed=22.0, min_start=10.0)
        behind = [o for o in traffic.snapshots() if o.s < 0.0]
        lanes = {o.name: traffic._tc.vehicle.getLaneID(o.name) for o in behind}
    assert len(behind) >= 3
    for o in behind:
        k, start = route.upstream[lanes[o.name]]
        lo, hi = route.road.lane_bounds(k)
        assert lo <= o.l < hi and start < o.s < 0.0


@pytest.mark.parametrize("density", [12.0, 30.0])
def test_every_style_merges_from_the_acceleration_lane_with_the_same_margins(density: float) -> None:
    from lcpersona.evaluation.drive import DriveConfig, drive

    cfg = DriveConfig(
        net=NET, start_edge="entryramp0", end_edge="main2", demand=TrafficDemand(density=density), max_duration=30.0
    )
    end = cfg.route().road.entry_end
    for style, level in (("aggressive", "L1"), ("normal", "L2"), ("conservative", "L3")):
        r = drive(PAPER_TABLE[style, level], 2, cfg)
        merges = [e for e in r.events if e["from_lane"] == -1]
        assert len(merges) == 1 and merges[0]["to_lane"] == 0, (style, level, r.events)
        assert merges[0]["s_start"] < end
        assert merges[0]["follower_decel"] <= R79_DECELERATION
        assert r.run["collisions"] == 0 and r.run["offroad"] == 0
        assert r.run["longest_standstill"] == 0.0
        assert np.isfinite(merges[0]["T_lc"])


def test_sumo_s_reference_car_starts_where_the_ego_does_on_an_entering_route(tmp_path) -> None:
    """Random 36 (drawn after the merge work): a 0.68 km route entering from an acceleration lane.
    At density 30 SUMO's reference car was put on the carriageway at START_STATION, found no gap in
    the 39 m before the route's middle and failed the whole row; it now starts on the acceleration
    lane where the ego starts, and drives to the end."""
    from lcpersona.evaluation.drive import DriveConfig, drive, reference_drive
    from lcpersona.sim.sumo_net import netconvert_binary
    from tests.evaluation.random_motorway import random_motorway

    net, _start, end = random_motorway(36, tmp_path, netconvert_binary())
    # its on-ramp on_0 runs into an acceleration lane (benchmarks/any_motorway.py --entry picks it)
    cfg = DriveConfig(net=net, start_edge="on_0", end_edge=end, demand=TrafficDemand(density=30.0))
    route = cfg.route()
    assert route.road.entry_end is not None
    ego = drive(PAPER_TABLE["normal", "L2"], 1, cfg).run
    ref = reference_drive(1, cfg)
    assert ref["start_s"] == ego["start_s"] < route.road.entry_end
    assert ref["distance"] >= route.length - ref["start_s"] - 60.0  # to the route's end (its last edge)
