"""The safety envelope in closed loop, rule by rule, on situations the envelope was not built on (the
issue's reports, written as scenario files) and on seeded random situations. Each test also runs the
planner without the envelope (``SimConfig(safety=False)``: the decider and planner as before it) to
show the rule is what makes the difference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lcpersona.params import PAPER_TABLE
from lcpersona.safety.monitor import monitor_run
from lcpersona.sim.kpi import measure_kpis
from lcpersona.sim.scenario import load_scenario
from lcpersona.sim.simulation import SimConfig, SimResult, simulate

HERE = Path(__file__).parent / "situations"
PRESETS = [("aggressive", "L1"), ("normal", "L2"), ("conservative", "L1"), ("conservative", "L3")]


def run(name: str, key: tuple[str, str], *, safety: bool = True) -> SimResult:
    return simulate(
        PAPER_TABLE[key], load_scenario(HERE / f"{name}.yaml"), SimConfig(safety=safety, stop_when_done=False)
    )


@pytest.mark.parametrize("key", PRESETS, ids=lambda k: "_".join(k))
def test_admission_waits_for_a_fast_car_from_behind(key: tuple[str, str]) -> None:
    """A 160 km/h car 95 m behind in the target lane: UN R157's follower braking refuses the change,
    the car brakes for the slow car ahead, lets the fast one pass, then changes."""
    res = run("fast_from_behind", key)
    rep = monitor_run(res)
    assert not rep.collision and rep.safe, rep.first_violation
    assert res.plan_failures == 0
    assert res.trace["target_lane"].max() == 1  # it does change, after the fast car
    first = float(res.trace["t"][res.trace["target_lane"] == 1].iloc[0])
    assert first > 4.0  # the fast car closes the 95 m at 16.7 m/s: not before it has passed


def test_without_admission_the_fast_car_rear_ends_it() -> None:
    rep = monitor_run(run("fast_from_behind", ("normal", "L2"), safety=False))
    assert rep.collision and rep.collision_with == "fast"


@pytest.mark.parametrize("key", [("normal", "L2"), ("conservative", "L1"), ("conservative", "L3")], ids="_".join)
def test_monitoring_returns_when_a_car_moves_into_the_gap(key: tuple[str, str]) -> None:
    """A car from lane 2 moves into lane 1 beside the ego a second after the ego started for it: the
    admission stops holding, the ego returns to its lane (an abort) and passes later."""
    res = run("both_into_one_gap", key)
    rep = monitor_run(res)
    assert rep.safe and not rep.collision, rep.first_violation
    assert res.aborts >= 1
    off = monitor_run(run("both_into_one_gap", key, safety=False))
    assert off.collision and off.collision_with == "merger"


@pytest.mark.parametrize(("name", "key"), [("stopped_at_130", ("conservative", "L3")),
                                            ("creeping_behind_stopped", ("normal", "L2"))])  # fmt: skip
def test_the_path_stays_on_the_road(name: str, key: tuple[str, str]) -> None:
    """The path bounds are clipped to the road (the body's corners inside the outer lane edges)."""
    rep = monitor_run(run(name, key))
    assert not rep.offroad and rep.safe, rep.first_violation
    assert monitor_run(run(name, key, safety=False)).offroad


@pytest.mark.parametrize("key", [("aggressive", "L1"), ("conservative", "L3")], ids="_".join)
def test_braking_for_a_blocked_lane_is_early_and_jerk_limited(key: tuple[str, str]) -> None:
    """A stopped car 150 m ahead at 100 km/h, the left lane full: no admissible change, so the speed
    plan brakes from the start on a jerk-limited curve (no fallback, no acceleration step)."""
    res = run("stopped_150_left_occupied", key)
    rep = monitor_run(res)
    assert rep.safe and not rep.collision, rep.first_violation
    assert res.plan_failures == 0
    assert rep.max_jerk < 5.0  # Apollo's speed-QP jerk bound is 4 m/s^3 (plus the tracking)
    a_x = res.trace["a_x"].to_numpy()
    assert a_x[: round(2.0 / 0.01)].min() < -1.0  # braking within the first 2 s
    assert a_x.min() > -4.0  # comfortably: the need is about 3 m/s^2, not the -6 m/s^2 fallback
    old = run("stopped_150_left_occupied", key, safety=False)
    assert old.trace["a_x"].min() < -5.0  # without it: braking late, near the vehicle's full -6 m/s^2


@pytest.mark.parametrize("safety", [True, False])
def test_the_fallback_stop_is_jerk_limited(safety: bool) -> None:
    """The fallback profile (when no speed QP solves) builds its deceleration up at Apollo's jerk
    bound (4 m/s^3) and still stops before the blocked station; without the envelope it is a step."""
    from lcpersona.sim.planner import Planner, PlanStart
    from lcpersona.sim.road import Road
    from lcpersona.sim.speed_planning import FALLBACK_JERK
    from lcpersona.vehicle_params import DEFAULT_VEHICLE

    planner = Planner(Road(), DEFAULT_VEHICLE, cruise_speed=30.0, speed_limit=36.1, safety=safety)
    start = PlanStart(s=0.0, v=25.0, a=0.0, l=0.0, dl=0.0, ddl=0.0)
    s_upper = np.full(71, 80.0)
    s, v, a = planner._stop_profile(start, s_upper)
    jerk = np.abs(np.diff(a)) / 0.1
    # stops before the blocked station (1 mm: the plateau is found by bisection, the curve sampled at 0.1 s)
    assert s[-1] <= 80.0 + 1e-3 and v[-1] == pytest.approx(0.0, abs=1e-9)
    if safety:
        moving = v[1:] > 0.0  # (not the release of the brake at standstill)
        assert moving.sum() > 30 and jerk[moving].max() <= FALLBACK_JERK + 1e-6
        assert a[0] == pytest.approx(0.0)
    else:
        assert a[0] < -3.5  # a step: 25^2 / (2 x 80) = 3.9 m/s^2 from the first knot


def test_every_preset_is_safe_on_the_issues_situations() -> None:
    for name in ("fast_from_behind", "stopped_at_130", "creeping_behind_stopped"):
        for key in PRESETS:
            rep = monitor_run(run(name, key))
            assert rep.safe and not rep.collision, (name, key, rep.first_violation)


def test_the_shipped_suite_and_survival_set_stay_safe_with_the_paper_presets() -> None:
    from lcpersona.sim.scenario import shipped_scenarios

    for name in shipped_scenarios():
        sc = load_scenario(name)
        for key in PAPER_TABLE:
            rep = measure_kpis(simulate(PAPER_TABLE[key], sc))
            assert rep.safety is not None and rep.safety.safe, (name, key, rep.safety.first_violation)


def test_a_spinning_car_is_not_a_lane_change() -> None:
    """The monitor flags the loss of control and nothing after it is counted as a lane change."""
    res = simulate(PAPER_TABLE[("normal", "L2")])
    tr = res.trace.copy()
    i = int(np.searchsorted(tr["t"].to_numpy(), 2.0))
    spin = np.minimum(np.arange(len(tr) - i) * 0.002, 1.5)  # sideslip growing to 1.5 rad
    tr.loc[i:, "beta"] = spin
    spun = SimResult(**{**res.__dict__, "trace": tr})
    rep = measure_kpis(spun)
    assert rep.safety is not None and rep.safety.loss_of_control
    assert rep.safety.control_lost_at == pytest.approx(float(tr["t"].iloc[i]) + 0.51, abs=0.02)
    assert all(e.t_start < rep.safety.control_lost_at for e in rep.events)
    assert len(rep.events) < len(measure_kpis(res).events)
    assert not rep.valid and rep.invalid_reason.startswith("unstable sideslip")


def test_offroad_is_any_corner_past_the_edge() -> None:
    res = simulate(PAPER_TABLE[("normal", "L2")])
    tr = res.trace.copy()
    edge = res.scenario.road.edges[1]
    # the centre line 0.9 m inside the left edge, turned by 0.3 rad: its front-left corner is past it
    k = len(tr) // 2
    half_l, half_w = res.vehicle.length / 2, res.vehicle.width / 2
    tr.loc[k, "l"] = (
        edge
        - half_w
        - res.vehicle.center_offset * np.sin(0.3)
        + 0.05
        - (half_l * np.sin(0.3) + half_w * np.cos(0.3) - half_w)
    )
    tr.loc[k, "heading"] = 0.3
    rep = monitor_run(SimResult(**{**res.__dict__, "trace": tr}))
    assert rep.offroad and rep.offroad_at == pytest.approx(float(tr["t"].iloc[k]))
    assert not monitor_run(res).offroad


def test_offroad_at_an_acceleration_lane_s_end_looks_at_each_corner_s_station() -> None:
    import dataclasses

    from lcpersona.safety.geometry import box_corners

    res = simulate(PAPER_TABLE[("normal", "L2")])
    veh, k, psi = res.vehicle, len(res.trace) // 2, 0.35
    s_k = float(res.trace["s"].iloc[k])
    # lane -1 ends under the body's centre
    road = dataclasses.replace(res.scenario.road, entry_end=s_k + veh.center_offset * np.cos(psi))
    scenario = dataclasses.replace(res.scenario, road=road)
    # pulling out of lane -1 at its end: the centre 0.3 m inside lane 0's right edge, turned left by psi
    l_k = -road.lane_width / 2 + 0.3 - veh.center_offset * np.sin(psi)
    centre = (s_k + veh.center_offset * np.cos(psi), l_k + veh.center_offset * np.sin(psi))
    box = box_corners(*centre, psi, veh.length, veh.width)
    along, lateral = box[:, 0], box[:, 1]  # (station, offset) of each corner, front-left first
    # the front corners are past the lane's end and inside lane 0; the rear-right one is over lane -1
    assert np.all(along[:2] > road.entry_end) and np.all(lateral[:2] > -road.lane_width / 2)
    assert along[2] < road.entry_end and -1.5 * road.lane_width < lateral[2] < -road.lane_width / 2

    def verdict(ds: float) -> bool:
        tr = res.trace.copy()
        heading = psi + float(road.reference.headings(np.array([s_k + ds]))[0])
        tr.loc[k, ["s", "l", "heading"]] = [s_k + ds, l_k, heading]
        return monitor_run(SimResult(**{**res.__dict__, "trace": tr, "scenario": scenario})).offroad

    assert not verdict(0.0)  # every corner on the road at its own station (the front bumper's said off-road)
    assert verdict(6.0)  # 6 m on, the rear-right corner is past the lane's end too: off the road
