"""CommonRoad scenarios: a scenario built with commonroad-io (``conftest.build_highway``) read back as
road, traffic and ego start; the occupancy collision check; the solution file commonroad-io reads
back; a road shorter than the planner's horizon; and the recorded A9 motorway scenario where the
shared folder beside the checkout has it."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from lcpersona.cli import app
from lcpersona.errors import InteropError
from lcpersona.interop.commonroad import SMOOTHING_TOLERANCE, CommonRoadTraffic, load_commonroad
from lcpersona.planning.path import path_horizon
from lcpersona.sim.road import CURVATURE_SMOOTHING, POLYLINE_DS
from lcpersona.sim.simulation import ROAD_END_SLACK, SimConfig
from lcpersona.sim.traffic import EgoPose
from tests.interop.conftest import (
    AHEAD,
    BEHIND,
    ENDS_EARLY,
    RIGHT,
    ROUNDING,
    BuiltHighway,
    BuiltObstacle,
    build_highway,
    find_shared_scenario,
)

runner = CliRunner()

A9 = find_shared_scenario()

#: how far the smoothed reference may be from the built centre lines: the spline's tolerance
TOL = SMOOTHING_TOLERANCE
#: a lane centre of lcpersona's (i * lane width from the reference) against the built one: the
#: reference's own offset plus the width's share of it (measured on the leftmost lane): 2 TOL
LANE_TOL = 2 * SMOOTHING_TOLERANCE
#: the speed along the reference of a car on its lane's heading: v cos(e), e at most the angle
#: TOL makes over one resampling step of the reference
SPEED_REL = 1.0 - math.cos(SMOOTHING_TOLERANCE / POLYLINE_DS)


def _l(ref: Any, points: np.ndarray) -> np.ndarray:
    """The lateral offsets of ``points`` from the reference line ``ref``."""
    return np.array([ref.to_sl(float(x), float(y))[1] for x, y in points])


def _drive(path: Path, out: Path) -> tuple[dict[str, Any], pd.DataFrame]:
    """``drive --commonroad PATH --json --out OUT``: its JSON and its trace."""
    res = runner.invoke(app, ["drive", "--commonroad", str(path), "--json", "--out", str(out)])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout), pd.read_csv(out / "trace.csv")


def test_the_lanelets_become_a_three_lane_road_along_the_egos_route(built_highway: BuiltHighway) -> None:
    from commonroad.common.file_reader import CommonRoadFileReader

    b = built_highway
    scene = load_commonroad(b.path)
    road, ego = scene.scenario.road, scene.scenario.ego
    assert scene.route == b.route(1) == (101, 201)  # the ego's (middle) lane to the end
    assert scene.reference == b.route(0) == (100, 200)  # the rightmost lane
    # the width: the leftmost centre's offset from the reference over n - 1 lane spacings
    assert road.n_lanes == 3 and road.lane_width == pytest.approx(3.5, abs=TOL / (b.n_lanes - 1))
    assert b.length - POLYLINE_DS <= road.length <= b.length  # resampled every POLYLINE_DS, rounded down
    assert ego.lane == 1 and scene.scenario.duration == pytest.approx(6.0) and scene.n_steps == 30
    assert scene.dt == pytest.approx(0.2)
    # the first segment's MAX_SPEED sign holds all along: one limit, the ego's cruise speed
    assert scene.scenario.speed_limit == pytest.approx(25.0) and ego.cruise == pytest.approx(25.0)
    assert road.limit_s == ()
    x0, y0, yaw0 = b.ego_pose
    assert ego.pose == (
        pytest.approx(x0, abs=ROUNDING), pytest.approx(y0, abs=ROUNDING), pytest.approx(yaw0, abs=ROUNDING),
    )  # fmt: skip
    assert ego.speed == pytest.approx(25.0) and ego.s == pytest.approx(b.ego_s, abs=TOL)
    # the reference runs along the reference lanelets' centre lines, every lane centre on its lanelets
    net = CommonRoadFileReader(str(b.path)).open()[0].lanelet_network
    for rid in scene.reference:
        assert np.abs(_l(road.reference, net.find_lanelet_by_id(rid).center_vertices)).max() < TOL
    for lane in range(b.n_lanes):
        for lid in b.route(lane):
            ls = _l(road.reference, net.find_lanelet_by_id(lid).center_vertices)
            assert np.allclose(ls, road.lane_center(lane), atol=LANE_TOL), (lid, ls.min(), ls.max())
            assert {road.lane_of(v) for v in ls} == {lane}
    assert len(scene.tracks) == 4 and {t.name for t in scene.tracks} == {"O11", "O12", "O13", "O14"}


def test_recorded_obstacles_replay_in_the_frenet_frame(built_highway: BuiltHighway) -> None:
    b = built_highway
    scene = load_commonroad(b.path)
    road, ego = scene.scenario.road, scene.scenario.ego
    traffic = CommonRoadTraffic(scene, SimConfig().vehicle_params)
    snaps = {s.name: s for s in traffic.snapshots()}
    assert set(snaps) == {"O11", "O12", "O13", "O14"}  # all within perception (35 m behind to 50 m ahead)
    for ob in b.obstacles:
        snap = snaps[ob.name]
        assert road.lane_of(snap.l) == ob.lane and snap.l == pytest.approx(road.lane_center(ob.lane), abs=LANE_TOL)
        assert snap.s == pytest.approx(ob.s, abs=TOL) and snap.v == pytest.approx(ob.speed, rel=SPEED_REL)
        assert snap.dl == 0.0 and (snap.length, snap.width) == (ob.length, ob.width)
    ahead = snaps[AHEAD.name]  # in the ego's lane, 50 m ahead, 3 m/s slower
    assert road.lane_of(ahead.l) == ego.lane and ahead.s - ego.s == pytest.approx(50.0, abs=2 * TOL)
    assert ahead.v == pytest.approx(22.0, rel=SPEED_REL)
    assert road.lane_of(snaps[RIGHT.name].l) == ego.lane - 1 and road.lane_of(snaps[BEHIND.name].l) == ego.lane
    track = next(t for t in scene.tracks if t.name == AHEAD.name)
    x5, y5, yaw5, v5 = track.at(1.0)  # type: ignore[misc]
    assert (x5, y5) == (pytest.approx(track.x[5]), pytest.approx(track.y[5]))  # time step 5, as recorded
    bx, by, byaw = b.obstacle_pose(AHEAD, 1.0)
    assert (x5, y5, yaw5) == (pytest.approx(bx, abs=ROUNDING), pytest.approx(by, abs=ROUNDING),
                              pytest.approx(byaw, abs=ROUNDING))  # fmt: skip
    assert v5 == pytest.approx(22.0)
    x, y, _, _ = track.at(1.1)  # type: ignore[misc]
    assert (x, y) == (pytest.approx((track.x[5] + track.x[6]) / 2), pytest.approx((track.y[5] + track.y[6]) / 2))
    assert track.at(6.0) is not None and track.at(6.2) is None  # CommonRoad semantics: none past the recording
    short = next(t for t in scene.tracks if t.name == ENDS_EARLY.name)
    assert short.t[-1] == pytest.approx(3.0) and len(short.t) == 16
    # the one that ends early is perceived up to its last time step and gone after it
    for t, present in ((3.0, True), (3.2, False)):
        s = b.ego_s + 25.0 * t
        x, y, yaw = b.point(s, b.offset(b.ego_lane))
        traffic.step(0.01, EgoPose(t, x, y, yaw, 25.0, 0.0, s, b.offset(b.ego_lane)))
        assert (ENDS_EARLY.name in {s.name for s in traffic.snapshots()}) is present
        assert {AHEAD.name, RIGHT.name, BEHIND.name} <= {s.name for s in traffic.snapshots()}


def test_an_ego_on_an_obstacles_occupancy_is_a_collision(built_highway: BuiltHighway) -> None:
    b = built_highway
    scene = load_commonroad(b.path)
    veh = SimConfig().vehicle_params
    traffic = CommonRoadTraffic(scene, veh)
    assert traffic.collisions == [] and traffic.checked_steps == 1  # time step 0: the ego's start
    tr = next(t for t in scene.tracks if t.name == AHEAD.name)
    gap = 0.05  # [m] between the two rectangles, or into each other

    def ego(k: int, back: float, left: float = 0.0) -> tuple[float, float, float]:
        """The ego's rear-axle pose with its body centre ``back`` behind and ``left`` beside the car's
        centre at time step ``k``, on the car's heading."""
        yaw = float(tr.yaw[k])
        cx = tr.x[k] - back * math.cos(yaw) - left * math.sin(yaw)
        cy = tr.y[k] - back * math.sin(yaw) + left * math.cos(yaw)
        return cx - veh.center_offset * math.cos(yaw), cy - veh.center_offset * math.sin(yaw), yaw

    behind = (veh.length + tr.length) / 2  # centre to centre, bumper to bumper
    k = 10
    # `gap` behind it, and beside it in the lane to the left: clear
    for back, left in ((behind + gap, 0.0), (0.0, b.lane_width)):
        x, y, yaw = ego(k, back, left)
        traffic.step(0.01, EgoPose(k * b.dt, x, y, yaw, 22.0, 0.0, 0.0, 0.0))
    assert traffic.collisions == [] and traffic.checked_steps == 3
    # `gap` into it, but between two time steps: not checked (no occupancy there)
    x, y, yaw = ego(k, behind - gap)
    traffic.step(0.01, EgoPose(k * b.dt + 0.1, x, y, yaw, 22.0, 0.0, 0.0, 0.0))
    assert traffic.collisions == [] and traffic.checked_steps == 3
    # `gap` into it at the next time step: a collision with it, at that time step
    x, y, yaw = ego(k + 1, behind - gap)
    traffic.step(0.01, EgoPose((k + 1) * b.dt, x, y, yaw, 22.0, 0.0, 0.0, 0.0))
    assert traffic.collisions == [(pytest.approx(2.2), AHEAD.name)] and traffic.checked_steps == 4


def test_drive_commonroad_runs_to_the_end_without_collision_and_writes_a_solution(
    built_highway: BuiltHighway, tmp_path: Path
) -> None:
    from commonroad.common.file_reader import CommonRoadFileReader
    from commonroad.common.solution import CommonRoadSolutionReader, VehicleModel

    b = built_highway
    out = tmp_path / "cr"
    data, trace = _drive(b.path, out)
    cr = data["commonroad"]
    assert cr["benchmark_id"] == "ZAM_Highway-1" and cr["obstacles"] == 4 and cr["route_lanelets"] == [101, 201]
    assert cr["collisions"] == [] and cr["checked_steps"] == 31  # every time step 0..30
    assert cr["completed"] and cr["ended_by"] == "duration" and cr["driven_s"] == pytest.approx(6.0)
    assert cr["goal_reached"] and cr["plan_failures"] == 0
    # no lane change: the plan only moves from the built lane centre to lcpersona's (LANE_TOL apart)
    assert data["tracking"]["max_lateral_error"] < LANE_TOL
    sol = CommonRoadSolutionReader.open(str(out / "solution.xml"))
    assert sol.benchmark_id == "KS2:WX1:ZAM_Highway-1:2020a"
    pps = sol.planning_problem_solutions[0]
    assert pps.vehicle_model is VehicleModel.KS and pps.planning_problem_id == 1
    states = pps.trajectory.state_list
    assert [s.time_step for s in states] == list(range(31))
    for s in states[::5]:
        row = trace.iloc[int(np.argmin(np.abs(trace["t"].to_numpy() - b.dt * s.time_step)))]
        assert s.position == pytest.approx([row["x"], row["y"]], abs=1e-6)
        assert s.velocity == pytest.approx(row["v"]) and s.orientation == pytest.approx(row["heading"])
    assert states[0].position == pytest.approx(b.ego_pose[:2], abs=ROUNDING)  # the planning problem's start
    # commonroad-io's own goal check: the goal area (140-240 m) in time steps 15..30, not at the start
    goal = CommonRoadFileReader(str(b.path)).open()[1].planning_problem_dict[1].goal
    reached = [s.time_step for s in states if goal.is_reached(s)]
    assert reached and reached[0] > b.n_steps // 2 and reached[-1] == b.n_steps
    assert json.loads((out / "summary.json").read_text())["solution"] == str(out / "solution.xml")


def test_a_drive_that_reaches_its_goal_without_collision_is_not_called_invalid(built_highway: BuiltHighway) -> None:
    # the ego follows the slower car ahead: no lane change, so no KPI sample; the drive itself succeeded
    res = runner.invoke(app, ["drive", "--commonroad", str(built_highway.path)])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert lines[0] == (
        "normal L2 on 'CommonRoad ZAM_Highway-1': goal reached without collision "
        "(not a lane-change KPI sample: no lane change)"
    )
    assert lines[1] == (
        "  CommonRoad ZAM_Highway-1: 4 obstacles, 0 collisions (31 time steps checked), completed, goal reached"
    )
    assert "INVALID" not in res.output


@pytest.mark.parametrize(
    ("build", "first_line"),
    [
        (  # the goal area lies beyond where 6 s at 25 m/s take the ego
            {"obstacles": (AHEAD, RIGHT, ENDS_EARLY, BEHIND), "goal_s": (330.0, 390.0), "map_id": 4},
            "normal L2 on 'CommonRoad ZAM_Highway-4': FAILED: goal not reached "
            "(not a lane-change KPI sample: no lane change)",
        ),
        (  # one lane, a recorded car from behind at 40 m/s that does not brake: it runs into the ego
            {"n_lanes": 1, "ego_lane": 0, "obstacles": (BuiltObstacle(51, lane=0, s=0.0, speed=40.0, until=6.0),),
             "map_id": 5},
            "normal L2 on 'CommonRoad ZAM_Highway-5': FAILED: collision with O51 at t = 2.60 s "
            "(CommonRoad occupancy check)",
        ),
    ],
)  # fmt: skip
def test_a_drive_that_misses_its_goal_or_collides_says_failed(
    build: dict[str, Any], first_line: str, tmp_path: Path
) -> None:
    path = build_highway(tmp_path / "scenario.xml", **build).path
    res = runner.invoke(app, ["drive", "--commonroad", str(path)])
    assert res.exit_code == 0, res.output
    assert res.output.splitlines()[0] == first_line


def test_the_shipped_example_is_the_scenario_the_tests_build(built_highway: BuiltHighway) -> None:
    # examples/ZAM_Highway-1.xml (the README's CommonRoad drive) is build_highway's file for the
    # built_highway fixture, as commonroad-io writes it; only the date it was written and the order
    # of the tags (a set) may differ
    shipped = (Path(__file__).resolve().parents[2] / "examples" / "ZAM_Highway-1.xml").read_text(encoding="utf-8")
    built = built_highway.path.read_text(encoding="utf-8")
    date, tags = re.compile(r' date="\d{4}-\d{2}-\d{2}"'), re.compile(r"<scenarioTags>(.*?)</scenarioTags>", re.DOTALL)

    def tag_set(text: str) -> set[str]:
        found = tags.findall(text)
        assert len(found) == 1 and len(date.findall(text)) == 1
        return {t.strip() for t in found[0].split()}

    assert tag_set(shipped) == tag_set(built) == {"<highway/>", "<multi_lane/>"}
    assert tags.sub("", date.sub("", shipped)) == tags.sub("", date.sub("", built))


def test_commonroad_errors_are_one_line(built_highway: BuiltHighway, tmp_path: Path) -> None:
    with pytest.raises(InteropError, match=r"no such CommonRoad file"):
        load_commonroad(tmp_path / "none.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<commonRoad><lanelet id='1'>")
    with pytest.raises(InteropError, match=r"bad.xml: not a readable CommonRoad scenario \(") as info:
        load_commonroad(bad)
    assert "\n" not in str(info.value)
    text = built_highway.path.read_text()
    nopp = tmp_path / "no_problem.xml"
    nopp.write_text(re.sub(r"<planningProblem .*</planningProblem>", "", text, flags=re.S))
    assert "<planningProblem" in text and "<planningProblem" not in nopp.read_text()
    with pytest.raises(InteropError, match="the scenario has no planning problem"):
        load_commonroad(nopp)
    res = runner.invoke(app, ["drive", "--commonroad", str(built_highway.path), "--scenario", "three_vehicle"])
    assert res.exit_code == 2
    assert (
        res.stderr.strip()
        == "Error: --scenario and --commonroad exclude each other: both give the road and the traffic."
    )
    res = runner.invoke(app, ["drive", "--commonroad", str(tmp_path / "none.xml")])
    assert res.exit_code == 2 and res.stderr.strip() == f"Error: {tmp_path / 'none.xml'}: no such CommonRoad file."


def test_the_smoothed_reference_follows_the_lanelets_and_the_drive_is_smooth(
    built_highway: BuiltHighway, tmp_path: Path
) -> None:
    """The built lanelets are polylines with a corner every 10 m; the smoothed reference keeps to
    their centre line, and the ego, keeping its lane on the 2000 m arc, feels the arc's lateral
    acceleration v^2 / r and nothing else."""
    from commonroad.common.file_reader import CommonRoadFileReader

    b = built_highway
    assert b.radius is not None
    scene = load_commonroad(b.path)
    ref = scene.scenario.road.reference
    net = CommonRoadFileReader(str(b.path)).open()[0].lanelet_network
    dev = np.concatenate([np.abs(_l(ref, net.find_lanelet_by_id(rid).center_vertices)) for rid in scene.reference])
    assert dev.max() < TOL, dev.max()
    data, trace = _drive(b.path, tmp_path / "r")
    assert data["lane_changes"] == [] and set(trace["target_lane"]) == {b.ego_lane}  # it follows the slower car
    # the lane's centre is an arc of radius R - d; a bump of TOL over CURVATURE_SMOOTHING (the
    # length the reference's curvature is averaged over) bends it by at most 8 TOL / L^2
    r = b.radius - b.offset(b.ego_lane)
    steady = trace["t"] >= 0.01  # at t = 0 the kinematic model's wheels are still straight
    v = trace["v"][steady]
    tol = float(v.max()) ** 2 * 8 * TOL / CURVATURE_SMOOTHING**2
    assert np.abs(trace["a_y"][steady] - v**2 / r).max() < tol
    assert trace["a_y"].max() == pytest.approx(25.0**2 / r, abs=tol)  # the arc's own, at the start's 25 m/s


@pytest.mark.skipif(A9 is None, reason="no ../shared/scenarios/DEU_A9-3_1_T-1.xml beside the checkout")
def test_the_recorded_a9_scenario_drives_without_collision(tmp_path: Path) -> None:
    assert A9 is not None
    scene = load_commonroad(A9)
    assert scene.route == (442, 452, 462, 474, 486, 4241)  # the ego's (leftmost) lane to the end
    assert scene.scenario.road.n_lanes == 4 and scene.scenario.ego.lane == 3 and len(scene.tracks) == 9
    data, _ = _drive(A9, tmp_path / "a9")
    cr = data["commonroad"]
    assert cr["benchmark_id"] == "DEU_A9-3_1_T-1" and cr["obstacles"] == 9
    assert cr["collisions"] == [] and cr["checked_steps"] == 31  # every time step 0..30
    assert cr["completed"] and cr["goal_reached"] and cr["plan_failures"] == 0


def test_a_road_shorter_than_the_planners_horizon_is_driven_to_its_end(
    short_highway: BuiltHighway, tmp_path: Path
) -> None:
    b = short_highway
    scene = load_commonroad(b.path)
    road, ego = scene.scenario.road, scene.scenario.ego
    veh = SimConfig().vehicle_params
    left = road.length - ego.s  # [m] of road ahead of the ego's rear axle
    assert b.length - POLYLINE_DS <= road.length <= b.length and left == pytest.approx(139.0, abs=POLYLINE_DS)
    assert path_horizon(ego.cruise) == pytest.approx(200.0)
    assert path_horizon(ego.cruise) > left  # the whole road is inside the horizon
    data, trace = _drive(b.path, tmp_path / "short")
    cr = data["commonroad"]
    assert cr["ended_by"] in ("road end", "duration"), cr
    assert cr["driven_s"] > 1.0 and cr["completed"] and cr["collisions"] == [] and cr["plan_failures"] == 0
    assert cr["road_length_m"] == pytest.approx(road.length, abs=0.05) and cr["duration_s"] == pytest.approx(8.0)
    t = trace["t"].to_numpy()
    assert t[-1] == pytest.approx(cr["driven_s"], abs=1e-3)
    on_steps = np.abs(t / b.dt - np.round(t / b.dt)) < 1e-6
    assert cr["checked_steps"] == int(on_steps.sum()) == math.floor(t[-1] / b.dt + 1e-9) + 1
    s = trace["s"].to_numpy()
    assert np.all(np.diff(s) > 0)  # forward all the way
    front = s[-1] + veh.front_offset
    if cr["ended_by"] == "road end":
        # stopped at the first planning cycle with the front bumper ROAD_END_SLACK before the end
        period = SimConfig().plan_period
        assert road.length - ROAD_END_SLACK <= front <= road.length - ROAD_END_SLACK + trace["v"].max() * period
        assert cr["driven_s"] < cr["duration_s"]
    else:
        assert cr["driven_s"] == pytest.approx(cr["duration_s"])
    assert s[-1] - s[0] >= left - veh.front_offset - ROAD_END_SLACK  # all the road there was, less the car


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("velocity", "nan", r"initial state has velocity nan m/s; allowed: 0 to 69.4 m/s \(250 km/h\)"),
        ("velocity", "-20", r"initial state has velocity -20.0 m/s; allowed: 0 to 69.4 m/s"),
        ("velocity", "1e6", r"initial state has velocity 1000000.0 m/s; allowed: 0 to 69.4 m/s"),
        ("dt", "0", r"timeStepSize must be a number in \(0, 1\] s. Got 0.0 instead."),
        ("dt", "-0.1", r"timeStepSize must be a number in \(0, 1\] s. Got -0.1 instead."),
        ("dt", "nan", r"timeStepSize must be a number in \(0, 1\] s. Got nan instead."),
    ],
)
def test_an_impossible_initial_state_or_time_step_is_refused(
    built_highway: BuiltHighway, tmp_path: Path, field: str, value: str, message: str
) -> None:
    """Each used to give a traceback, or (a negative speed) "goal reached" with a_x of 2000 m/s^2."""
    text = built_highway.path.read_text()
    if field == "dt":
        bad = re.sub(r'timeStepSize="[^"]*"', f'timeStepSize="{value}"', text, count=1)
    else:
        head, problem = text.split("<planningProblem", 1)
        problem = re.sub(r"(<velocity>\s*<exact>)[^<]*(</exact>)", rf"\g<1>{value}\g<2>", problem, count=1)
        bad = head + "<planningProblem" + problem
    assert bad != text
    path = tmp_path / "bad.xml"
    path.write_text(bad)
    with pytest.raises(InteropError, match=message):
        load_commonroad(path)
    res = runner.invoke(app, ["drive", "--commonroad", str(path), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and res.stderr.count("\n") == 1 and "Traceback" not in res.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("pattern", "replacement", "message"),
    [
        (
            r"(<additionalValue>)[^<]*(</additionalValue>)",
            r"\g<1>1000000\g<2>",
            r"traffic sign \d+ \(MAX_SPEED\) gives 1000000 m/s; allowed: 1 to 69.4",
        ),
        (r"(<dynamicObstacle.*?<length>)[^<]*(</length>)", r"\g<1>1000000\g<2>", r"is 1e\+06 m x 1.8 m; allowed: 0.1"),
        (r"(<dynamicObstacle.*?<width>)[^<]*(</width>)", r"\g<1>inf\g<2>", r"m x inf m; allowed: 0.1 to 60 m"),
        (
            r"(<lanelet id=\"\d+\">\s*<leftBound>\s*<point>\s*<x>)[^<]*(</x>)",
            r"\g<1>inf\g<2>",
            r"(not a readable CommonRoad scenario|the scenario's geometry cannot be used|is on no lanelet)",
        ),
    ],
)
def test_impossible_signs_obstacles_and_lanelets_are_refused(
    built_highway: BuiltHighway, tmp_path: Path, pattern: str, replacement: str, message: str
) -> None:
    text = built_highway.path.read_text()
    bad = re.sub(pattern, replacement, text, count=1, flags=re.S)
    assert bad != text
    path = tmp_path / "bad.xml"
    path.write_text(bad)
    with pytest.raises(InteropError, match=message) as info:
        load_commonroad(path)
    assert "\n" not in str(info.value)
