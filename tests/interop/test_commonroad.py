"""CommonRoad scenarios: the recorded A9 motorway scenario as road, traffic and ego start; the
occupancy collision check; the solution file commonroad-io reads back."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from lcpersona.cli import app
from lcpersona.errors import InteropError
from lcpersona.interop.commonroad import CommonRoadTraffic, load_commonroad
from lcpersona.sim.simulation import SimConfig
from lcpersona.sim.traffic import EgoPose
from tests.interop.conftest import find_shared_scenario

runner = CliRunner()

_FOUND = find_shared_scenario()
A9 = _FOUND if _FOUND is not None else Path("shared/scenarios/DEU_A9-3_1_T-1.xml")
pytestmark = pytest.mark.skipif(_FOUND is None, reason="no ../shared/scenarios/DEU_A9-3_1_T-1.xml beside the checkout")


def test_the_lanelets_become_a_four_lane_road_along_the_egos_route() -> None:
    from commonroad.common.file_reader import CommonRoadFileReader

    scene = load_commonroad(A9)
    road, ego = scene.scenario.road, scene.scenario.ego
    assert scene.route == (442, 452, 462, 474, 486, 4241)  # the ego's (leftmost) lane to the end
    assert scene.reference == (436, 446, 456, 468, 480, 4226)  # the 4th lane from the left
    assert road.n_lanes == 4 and road.lane_width == pytest.approx(10.77 / 3, abs=0.03)  # centre spacing
    assert ego.lane == 3 and scene.scenario.duration == pytest.approx(6.0)
    assert scene.scenario.speed_limit == pytest.approx(27.78) and ego.cruise == pytest.approx(27.78)
    sc, pps = CommonRoadFileReader(str(A9)).open()
    init = pps.planning_problem_dict[1].initial_state
    assert ego.pose == (pytest.approx(init.position[0]), pytest.approx(init.position[1]), init.orientation)
    assert ego.speed == pytest.approx(init.velocity)
    # the reference line runs along the reference lanelets' centre lines, every lane centre on its lanelet
    net = sc.lanelet_network
    for rid in scene.reference:
        cv = net.find_lanelet_by_id(rid).center_vertices
        ls = [road.reference.to_sl(float(x), float(y))[1] for x, y in cv[1:-1]]
        assert max(abs(v) for v in ls) < 0.12  # the smoothed reference (corners of the recording cut)
    for lid in scene.route[:-1]:
        cv = net.find_lanelet_by_id(lid).center_vertices
        ls = [road.reference.to_sl(float(x), float(y))[1] for x, y in cv[1:-1]]
        assert np.allclose(ls, road.lane_center(3), atol=0.15)  # the ego's lane is lane 3
    assert len(scene.tracks) == 9 and {t.name for t in scene.tracks} >= {"O3539", "O3605"}


def test_recorded_obstacles_replay_in_the_frenet_frame() -> None:
    scene = load_commonroad(A9)
    traffic = CommonRoadTraffic(scene, SimConfig().vehicle_params)
    snaps = {s.name: s for s in traffic.snapshots()}
    assert len(snaps) == 9
    ahead = snaps["O3539"]  # ahead of the ego in its lane
    assert scene.scenario.road.lane_of(ahead.l) == 3 and 40 < ahead.s - scene.scenario.ego.s < 60
    assert ahead.v == pytest.approx(27.17, abs=0.2)  # the centre of its recorded speed interval
    track = next(t for t in scene.tracks if t.name == "O3539")
    x5, y5, _, _ = track.at(1.0)  # type: ignore[misc]
    assert (x5, y5) == (pytest.approx(track.x[5]), pytest.approx(track.y[5]))
    assert track.at(6.2) is None  # CommonRoad semantics: no occupancy past the recording
    short = next(t for t in scene.tracks if t.name == "O3583")
    assert short.t[-1] == pytest.approx(3.6)


def test_an_ego_on_an_obstacles_occupancy_is_a_collision() -> None:
    scene = load_commonroad(A9)
    veh = SimConfig().vehicle_params
    traffic = CommonRoadTraffic(scene, veh)
    assert traffic.collisions == [] and traffic.checked_steps == 1
    tr = next(t for t in scene.tracks if t.name == "O3539")
    k = 10
    yaw = float(tr.yaw[k])
    rear = (tr.x[k] - veh.wheel_base / 2 * math.cos(yaw), tr.y[k] - veh.wheel_base / 2 * math.sin(yaw))
    # 6 m behind it: clear; on it: a collision with it, at its time step
    clear = EgoPose(
        k * 0.2, rear[0] - 6.0 * math.cos(yaw) - 2.5, rear[1] - 6.0 * math.sin(yaw), yaw, 27.0, 0.0, 0.0, 0.0
    )
    traffic.step(0.01, clear)
    assert traffic.collisions == []
    hit = EgoPose(k * 0.2, rear[0], rear[1], yaw, 27.0, 0.0, 0.0, 0.0)
    traffic.step(0.01, hit)
    assert traffic.collisions == [(pytest.approx(2.0), "O3539")]


def test_drive_commonroad_runs_to_the_end_without_collision_and_writes_a_solution(tmp_path: Path) -> None:
    from commonroad.common.solution import CommonRoadSolutionReader, VehicleModel

    out = tmp_path / "cr"
    res = runner.invoke(app, ["drive", "--commonroad", str(A9), "--json", "--out", str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    cr = data["commonroad"]
    assert cr["benchmark_id"] == "DEU_A9-3_1_T-1" and cr["obstacles"] == 9
    assert cr["collisions"] == [] and cr["checked_steps"] == 31  # every time step 0..30
    assert cr["completed"] and cr["goal_reached"] and cr["plan_failures"] == 0
    assert data["tracking"]["max_lateral_error"] < 0.1
    sol = CommonRoadSolutionReader.open(str(out / "solution.xml"))
    assert sol.benchmark_id == "KS2:WX1:DEU_A9-3_1_T-1:2018b"
    pps = sol.planning_problem_solutions[0]
    assert pps.vehicle_model is VehicleModel.KS and pps.planning_problem_id == 1
    states = pps.trajectory.state_list
    assert [s.time_step for s in states] == list(range(31))
    import pandas as pd

    trace = pd.read_csv(out / "trace.csv")
    for s in states[::5]:
        row = trace.iloc[int(np.argmin(np.abs(trace["t"].to_numpy() - 0.2 * s.time_step)))]
        assert s.position == pytest.approx([row["x"], row["y"]], abs=1e-6)
        assert s.velocity == pytest.approx(row["v"]) and s.orientation == pytest.approx(row["heading"])
    assert states[0].position == pytest.approx([331.22634, -5863.5773])  # the planning problem's start
    assert json.loads((out / "summary.json").read_text())["solution"] == str(out / "solution.xml")


def test_commonroad_errors_are_one_line(tmp_path: Path) -> None:
    with pytest.raises(InteropError, match=r"no such CommonRoad file"):
        load_commonroad(tmp_path / "none.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<commonRoad><lanelet id='1'>")
    with pytest.raises(InteropError, match=r"bad.xml: not a readable CommonRoad scenario \(") as info:
        load_commonroad(bad)
    assert "\n" not in str(info.value)
    text = A9.read_text()
    nopp = tmp_path / "no_problem.xml"
    nopp.write_text(re.sub(r"<planningProblem .*</planningProblem>", "", text, flags=re.S))
    with pytest.raises(InteropError, match="the scenario has no planning problem"):
        load_commonroad(nopp)
    res = runner.invoke(app, ["drive", "--commonroad", str(A9), "--scenario", "three_vehicle"])
    assert res.exit_code == 2
    assert (
        res.stderr.strip()
        == "Error: --scenario and --commonroad exclude each other: both give the road and the traffic."
    )
    res = runner.invoke(app, ["drive", "--commonroad", str(tmp_path / "none.xml")])
    assert res.exit_code == 2 and res.stderr.strip() == f"Error: {tmp_path / 'none.xml'}: no such CommonRoad file."


def test_the_smoothed_reference_follows_the_recording_and_the_drive_is_smooth(tmp_path: Path) -> None:
    """The recorded lanelets have corners of up to 2 degrees; driven as they were, each was a
    steering step (a 3 m/s^2 jolt). The smoothed reference keeps to the centre line."""
    import pandas as pd
    from commonroad.common.file_reader import CommonRoadFileReader

    scene = load_commonroad(A9)
    ref = scene.scenario.road.reference
    sc, _ = CommonRoadFileReader(str(A9)).open()
    dev = [abs(ref.to_sl(float(x), float(y))[1]) for rid in scene.reference
           for x, y in sc.lanelet_network.find_lanelet_by_id(rid).center_vertices[1:-1]]  # fmt: skip
    assert max(dev) < 0.12, max(dev)
    res = runner.invoke(app, ["drive", "--commonroad", str(A9), "--json", "--out", str(tmp_path / "r")])
    assert res.exit_code == 0, res.output
    trace = pd.read_csv(tmp_path / "r" / "trace.csv")
    assert trace["a_y"].abs().max() < 1.5  # no lane change completes in the 6 s: no jolts either
