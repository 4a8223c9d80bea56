"""Roads from SUMO networks: the shipped motorway, its description, routes, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lcpersona.errors import NetworkError
from lcpersona.sim.sumo_net import (
    build_network,
    default_network,
    load_description,
    load_route,
    netconvert_binary,
    parse_description,
    resolve_network,
    shipped_networks,
)
from tests.evaluation.conftest import SMALL
from tests.evaluation.random_motorway import plan_motorway, random_motorway


def test_the_default_route_is_the_motorway_the_issue_asks_for() -> None:
    route = load_route(default_network())
    assert route.length >= 8000.0
    assert route.road.n_lanes == 2
    assert route.road.lane_width == pytest.approx(3.75)
    assert set(route.n_lanes) == {2, 3}  # a third lane at the junctions only
    assert len(route.on_ramps) >= 1 and len(route.off_ramps) >= 1
    assert route.speed_limit == pytest.approx(130 / 3.6, abs=0.01)
    kappa = np.abs(route.road.reference.curvatures(np.arange(0.0, route.length, 5.0)))
    curved = kappa[kappa > 2e-4]
    assert 1 / curved.max() == pytest.approx(800.0, rel=0.08)  # the tightest curve, R = 800 m
    assert 1 / np.median(curved) < 3000.0 * 1.08
    # lane 1's centre is one lane width left of the reference line everywhere on the route
    for s in np.arange(100.0, route.length - 100.0, 700.0):
        x, y = route.road.reference.to_xy(float(s), route.road.lane_center(1))
        assert route.road.reference.to_sl(x, y)[1] == pytest.approx(3.75, abs=1e-3)


@pytest.mark.parametrize("name", ["motorway", "three_lane", "lane_drop"])
def test_each_shipped_network_is_what_netconvert_builds_from_its_description(tmp_path: Path, name: str) -> None:
    net = shipped_networks()[name]
    rebuilt = load_route(build_network(load_description(net.with_name(f"{name}.yaml")), tmp_path / "m.net.xml"))
    shipped = load_route(net)
    assert rebuilt.edges == shipped.edges
    assert rebuilt.n_lanes == shipped.n_lanes
    assert rebuilt.length == pytest.approx(shipped.length, abs=0.5)
    assert len(rebuilt.lane_shapes) == len(shipped.lane_shapes)
    for a, b in zip(rebuilt.lane_shapes, shipped.lane_shapes, strict=True):
        assert np.allclose(a, b, atol=0.02)


def test_the_three_lane_and_lane_drop_networks_are_what_they_say() -> None:
    three = load_route(shipped_networks()["three_lane"])
    assert three.road.n_lanes == 3 and three.road.lane_width == pytest.approx(3.5)
    assert len(three.on_ramps) == 2 and len(three.off_ramps) == 1
    assert three.speed_limit == pytest.approx(120 / 3.6, abs=0.01)
    drop = load_route(shipped_networks()["lane_drop"])
    assert drop.road.n_lanes == 2
    # three lanes from the start, the right one ending after 1.6 km: an extra lane with no successor
    assert drop.n_lanes[0] == 3 and drop.edge_starts[1] == pytest.approx(1600.0, abs=30.0)
    first_extra = f"{drop.edges[0]}_0"
    assert drop.lane_index[first_extra] == -1
    assert not any(k.startswith(":") and v == -1 for k, v in drop.lane_index.items() if "main0" in k)
    assert resolve_network("lane_drop") == shipped_networks()["lane_drop"]
    assert resolve_network("x/y.net.xml") == Path("x/y.net.xml")
    with pytest.raises(NetworkError, match="no network 'lanedrop': give a .net.xml path or one of the shipped"):
        resolve_network("lanedrop")


def test_route_lanes_are_mapped_by_sumo_lane_id() -> None:
    route = load_route(default_network())
    # the acceleration lane of the first on-ramp is lane -1, the through lanes 0 and 1
    assert [route.lane_index[f"main1_{k}"] for k in range(3)] == [-1, 0, 1]
    assert [route.lane_index[f"main0_{k}"] for k in range(2)] == [0, 1]
    # the ramps and the junction lanes towards an exit are off the route; onto the route are neither
    assert {"entryramp0_0", "exitramp1_0"} <= route.off_route
    assert all(not lane.startswith("main") for lane in route.off_route if not lane.startswith(":"))
    assert not (set(route.lane_index) & route.off_route)


def test_a_route_between_two_edges_and_its_lanes(small_net: Path) -> None:
    route = load_route(small_net, "main0", "main2")
    assert route.edges == ("main0", "main1", "main2")
    assert route.n_lanes == (2, 3, 2)
    assert route.on_ramps == (("entryramp0", "main1"),)
    assert route.edge_starts[1] == pytest.approx(700.0, abs=5.0)
    assert load_route(small_net).edges == route.edges  # the longest path is the main line


def test_bad_networks_and_edges_give_one_line_errors(tmp_path: Path, small_net: Path) -> None:
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge id='a'>\n")
    with pytest.raises(NetworkError, match=r"bad\.net\.xml: not a SUMO network") as err:
        load_route(bad)
    assert "\n" not in str(err.value)
    with pytest.raises(NetworkError, match="cannot read the SUMO network"):
        load_route(tmp_path / "missing.net.xml")
    with pytest.raises(
        NetworkError, match=r"edge 'nope' does not exist in .*small\.net\.xml; its edges: entryramp0, main0"
    ):
        load_route(small_net, "nope", "main2")
    with pytest.raises(NetworkError, match="no route for a passenger car from edge 'main2' to edge 'main0'"):
        load_route(small_net, "main2", "main0")
    with pytest.raises(NetworkError, match="give both a start edge and an end edge"):
        load_route(small_net, "main0", None)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"lanes": 0}, "'lanes' must be a number in \\[1, 8\\]"),
        (
            {"ramps": [{"kind": "on", "at": 700.0, "lane_length": 250.0, "length": 300.0, "speed_kmh": 80.0}]},
            "'ramps\\[0\\].kind' must be one of entry, exit, lane. Got 'on' instead.",
        ),
        ({"alignment": [{"arc": {"radius": 10.0, "angle": 5.0}}]}, "'alignment\\[0\\].arc.radius' must be a number"),
        ({"alignment": []}, "'alignment' must be a non-empty list"),
        ({"speed": 3}, "unknown field 'speed'"),
    ],
)
def test_bad_descriptions_are_refused(change: dict, message: str) -> None:
    with pytest.raises(NetworkError, match=message):
        parse_description({**SMALL, **change}, "d.yaml")


def test_a_route_leaving_by_a_ramp_is_refused_in_one_line_and_one_entering_by_an_acceleration_lane_is_not() -> None:
    with pytest.raises(
        NetworkError, match="the route's lanes do not continue from edge 'main3' to edge 'exitramp1'"
    ) as err:
        load_route(default_network(), "main0", "exitramp1")
    assert "\n" not in str(err.value) and "end on the carriageway" in str(err.value)
    entering = load_route(default_network(), "entryramp0", "main8")
    assert entering.entry_from == ("entryramp0",) and entering.edges[0] == "main1"
    assert entering.road.entry_end == pytest.approx(300.0, abs=10.0)  # motorway.yaml: a 300 m lane


def test_a_ramp_that_merges_straight_into_the_through_lanes_is_refused_in_one_line(tmp_path) -> None:
    seed = 0  # its one on-ramp merges directly (no acceleration lane)
    assert [f.parallel for f in plan_motorway(seed).features if f.kind == "on"] == [False]
    net, _start, end = random_motorway(seed, tmp_path, netconvert_binary())
    with pytest.raises(NetworkError, match="not by one that merges straight into the through lanes") as err:
        load_route(net, "on_0", end)
    assert "\n" not in str(err.value)


def test_lanes_that_end_into_lane_0_are_told_from_exit_lanes() -> None:
    """``Route.merging``: the acceleration lanes after the on-ramps and a dropped lane end into
    lane 0 (their vehicles must move into it); the extra lanes before the off-ramps lead off the
    route and are not among them."""
    motorway = load_route(default_network())
    assert motorway.merging == {"main1_0", "main5_0"}  # after entryramp0 and entryramp2
    assert {e for e, _ramp in motorway.off_ramps} == {"main3", "main7"}  # main3_0, main7_0: exit lanes
    assert all(motorway.lane_index[lane] == -1 for lane in motorway.merging)
    drop = load_route(shipped_networks()["lane_drop"])
    # the lane dropped after 1.6 km and the acceleration lane of the on-ramp; not the exit lane of main4
    assert drop.merging == {"main0_0", "main2_0"} and drop.off_ramps == (("main4", "exitramp2"),)
    three = load_route(shipped_networks()["three_lane"])
    assert three.merging == {"main1_0", "main5_0"} and "main3_0" not in three.merging
