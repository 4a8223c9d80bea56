"""Physics with exact answers, road geometry, scenario files."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from lcpersona.errors import ScenarioError
from lcpersona.sim.kinematic import BicycleState, KinematicBicycle
from lcpersona.sim.road import Road, StraightLine
from lcpersona.sim.scenario import DEFAULT_SCENARIO, load_scenario
from lcpersona.vehicle_params import DEFAULT_VEHICLE

L = DEFAULT_VEHICLE.wheel_base


def drive(state: BicycleState, accel: float, delta: float, seconds: float, dt: float = 0.01) -> BicycleState:
    model = KinematicBicycle()
    for _ in range(round(seconds / dt)):
        state = model.step(state, accel, delta, dt)
    return state


def test_constant_speed_covers_v_times_t() -> None:
    end = drive(BicycleState(x=0.0, y=0.0, yaw=0.0, v=20.0), 0.0, 0.0, 2.0)
    assert end.x == pytest.approx(40.0, abs=1e-9) and end.y == pytest.approx(0.0, abs=1e-12)


def test_constant_acceleration_distance() -> None:
    end = drive(BicycleState(x=0.0, y=0.0, yaw=0.0, v=10.0), 2.0, 0.0, 3.0)
    assert end.v == pytest.approx(16.0, abs=1e-9)
    assert end.x == pytest.approx(10.0 * 3 + 0.5 * 2.0 * 9, abs=1e-9)


def test_constant_steering_drives_a_circle_of_radius_L_over_tan_delta() -> None:
    delta = 0.05
    radius = L / math.tan(delta)
    state = BicycleState(x=0.0, y=0.0, yaw=0.0, v=10.0, delta=delta)
    # half a lap: the car is 2R to the left of where it started, heading back
    end = drive(state, 0.0, delta, math.pi * radius / 10.0, dt=math.pi * radius / 10.0 / 4000)
    assert end.y == pytest.approx(2 * radius, rel=1e-9)
    assert end.x == pytest.approx(0.0, abs=1e-6)
    assert end.yaw == pytest.approx(math.pi, rel=1e-9)


def test_yaw_rate_and_lateral_acceleration_formulas() -> None:
    s = BicycleState(x=0.0, y=0.0, yaw=0.0, v=30.0, delta=0.01)
    r = 30.0 * math.tan(0.01) / L
    assert s.yaw_rate(L) == pytest.approx(r)
    assert s.lateral_acceleration(L) == pytest.approx(30.0 * r)


def test_steering_rate_and_angle_limits() -> None:
    model = KinematicBicycle()
    s = model.step(BicycleState(x=0, y=0, yaw=0, v=10.0), 0.0, 1.0, 0.01)
    assert s.delta == pytest.approx(DEFAULT_VEHICLE.max_steer_rate * 0.01)
    s = drive(BicycleState(x=0, y=0, yaw=0, v=10.0), 0.0, 2.0, 3.0)
    assert s.delta == pytest.approx(DEFAULT_VEHICLE.max_steer_angle)
    s = model.step(BicycleState(x=0, y=0, yaw=0, v=10.0), -50.0, 0.0, 0.1)
    assert s.a == pytest.approx(DEFAULT_VEHICLE.max_deceleration)


def test_reference_line_round_trip_and_lanes() -> None:
    ref = StraightLine(x0=5.0, y0=-2.0, theta=0.3)
    x, y = ref.to_xy(12.0, 3.0)
    assert ref.to_sl(x, y) == pytest.approx((12.0, 3.0))
    road = Road(n_lanes=3)
    assert road.lane_center(2) == pytest.approx(7.5)
    assert road.lane_of(1.9) == 1 and road.lane_of(1.8) == 0 and road.lane_of(-5.0) == 0
    assert road.edges == pytest.approx((-1.875, 9.375))


def test_default_scenario_is_the_papers() -> None:
    sc = DEFAULT_SCENARIO
    assert sc.ego.speed == pytest.approx(35.0)
    d = (126 - 80) / 3.6 * 5.5
    assert [t.lane for t in sc.traffic] == [0, 1, 0]
    assert [t.s for t in sc.traffic] == pytest.approx([d, 2 * d, 3 * d])
    assert all(t.speed == pytest.approx(80 / 3.6) for t in sc.traffic)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("ego: {speed_kmh: 126}\ntraffic: [{lane: 5, s: 10, speed_kmh: 80}]\n",
         "'traffic[0].lane' must be an integer in [0, 1]. Got 5 instead."),
        ("ego: {speed_kmh: -3}\n", "'ego.speed_kmh' must be a number in [0, 250]. Got -3 instead."),
        ("ego: {speed_kmh: 126, colour: red}\n",
         "unknown field 'ego.colour'; allowed: cruise_kmh, lane, s, speed_kmh."),
        ("road: {lanes: 2}\n", "missing field 'ego'."),
        ("ego: {speed_kmh: 126}\ntraffic: [{lane: 0, speed_kmh: 80}]\n",
         "'traffic[0]' needs exactly one of 's' [m] or 'spacing' [d]."),
    ],
)  # fmt: skip
def test_bad_scenario_names_the_field(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value) == f"{path}: {message}"


def test_scenario_formats(tmp_path: Path) -> None:
    (tmp_path / "s.toml").write_text("[ego]\nspeed_kmh = 100\n[[traffic]]\nlane = 0\ns = 50.0\nspeed_kmh = 60\n")
    sc = load_scenario(tmp_path / "s.toml")
    assert sc.ego.speed == pytest.approx(100 / 3.6) and sc.traffic[0].s == 50.0
    (tmp_path / "s.txt").write_text("")
    with pytest.raises(ScenarioError, match="unsupported scenario format '.txt'"):
        load_scenario(tmp_path / "s.txt")
    (tmp_path / "bad.yaml").write_text("ego: [unclosed")
    with pytest.raises(ScenarioError, match="not a valid YAML file"):
        load_scenario(tmp_path / "bad.yaml")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"control_dt": 0.0}, r"'control_dt' parameter of SimConfig must be a float in the range \[0.0001, 0.1\]"),
        ({"control_dt": float("nan")}, r"'control_dt' parameter of SimConfig"),
        ({"plan_period": 0.005}, r"plan_period \(0.005 s\) must be at least one control step \(0.01 s\)"),
    ],
)
def test_sim_config_guards(kwargs: dict[str, float], message: str) -> None:
    from lcpersona.errors import SimulationError
    from lcpersona.sim.simulation import SimConfig

    with pytest.raises(SimulationError, match=message):
        SimConfig(**kwargs)  # type: ignore[arg-type]


def test_scenario_yaml_reads_exponent_numbers_and_rejects_overlaps(tmp_path: Path) -> None:
    from lcpersona.sim.scenario import load_scenario

    ok = tmp_path / "ok.yaml"
    ok.write_text(
        "duration: 1e2\nego: {lane: 0, s: 0, speed_kmh: 1.2e2}\ntraffic: [{lane: 0, s: 5e1, speed_kmh: 80}]\n"
    )
    sc = load_scenario(ok)
    assert sc.duration == 100.0 and sc.ego.speed == pytest.approx(120 / 3.6) and sc.traffic[0].s == 50.0
    two = tmp_path / "two.yaml"
    two.write_text("ego: {lane: 0, s: 0, speed_kmh: 100}\ntraffic: [{lane: 1, s: 80, speed_kmh: 80}, "
                   "{lane: 1, s: 80, speed_kmh: 90}]\n")  # fmt: skip
    with pytest.raises(ScenarioError, match=r"vehicles 'V1' and 'V2' overlap at the start"):
        load_scenario(two)
    side = tmp_path / "side.yaml"  # beside each other in two lanes is fine
    side.write_text("ego: {lane: 0, s: 0, speed_kmh: 100}\ntraffic: [{lane: 1, s: 0, speed_kmh: 80}]\n")
    assert len(load_scenario(side).traffic) == 1
    flag = tmp_path / "flag.yaml"
    flag.write_text("ego: {lane: 0, s: 0, speed_kmh: 100}\nduration: true\n")
    with pytest.raises(ScenarioError, match=r"'duration' must be a number in \[1, 3600\]. Got True instead."):
        load_scenario(flag)
