"""Apollo's path reuse in lane follow: the last solved path is driven on while the car keeps its
lane on it and nothing enters its corridor; a change, a deviation or a vehicle alongside plans anew.
Closed loop, the lane changes come out as without it."""

from __future__ import annotations

import numpy as np
import pytest

from lcpersona.params import PAPER_TABLE
from lcpersona.sim.kpi import measure_kpis
from lcpersona.sim.planner import PATH_DS, REUSE_CYCLES, Planner, PlanStart
from lcpersona.sim.road import Road
from lcpersona.sim.simulation import SimConfig, simulate
from lcpersona.sim.traffic import VehicleSnapshot
from lcpersona.vehicle_params import DEFAULT_VEHICLE

PARAMS = PAPER_TABLE[("normal", "L2")]


def _planner() -> Planner:
    return Planner(Road(n_lanes=2), DEFAULT_VEHICLE, cruise_speed=30.0, speed_limit=36.1, reuse_path=True)


def _follow(planner: Planner, plan, s: float, others: list[VehicleSnapshot], lane: int = 0):  # type: ignore[no-untyped-def]
    l, dl, ddl = plan.at_station(s)
    return planner.plan(0.0, PlanStart(s=s, v=30.0, a=0.0, l=l, dl=dl, ddl=ddl), lane, PARAMS, others, 0.1)


def test_lane_follow_drives_on_the_solved_path_for_reuse_cycles() -> None:
    planner = _planner()
    # 0.4 m off the lane centre: the solved path converges back, so it is not a straight line
    plan = planner.plan(0.0, PlanStart(s=0.0, v=30.0, a=0.0, l=0.4, dl=0.0, ddl=0.0), 0, PARAMS, [], 0.1)
    first = plan
    for k in range(1, REUSE_CYCLES + 2):
        plan = _follow(planner, plan, 3.0 * k, [])
        if k <= REUSE_CYCLES:
            assert planner.reused == k
            # the same path, from the car's station on
            assert plan.path_s[0] == pytest.approx(3.0 * k)
            assert np.allclose(plan.path_l[:200], np.interp(plan.path_s[:200], first.path_s, first.path_l), atol=1e-12)
    assert planner.reused == REUSE_CYCLES  # the next one is solved again
    assert len(plan.path_s) == round(planner.path_length / PATH_DS) + 1


def test_a_vehicle_alongside_or_a_change_solves_the_path_again() -> None:
    planner = _planner()
    plan = planner.plan(0.0, PlanStart(s=0.0, v=30.0, a=0.0, l=0.0, dl=0.0, ddl=0.0), 0, PARAMS, [], 0.1)
    plan = _follow(planner, plan, 3.0, [])
    assert planner.reused == 1
    # a slower truck in the left lane, over its line, that the car reaches: its part of the corridor
    # is carved
    truck = VehicleSnapshot("truck", 30.0, 2.6, 20.0, 12.0, 2.55)
    plan = _follow(planner, plan, 6.0, [truck])
    assert planner.reused == 1
    carved = plan
    plan = _follow(planner, carved, 9.0, [])  # solved with the carve: reused again while it holds
    assert planner.reused == 2
    plan = _follow(planner, plan, 12.0, [], lane=1)  # a lane change: a new path in the target lane
    assert planner.reused == 2
    assert plan.path_l[-1] == pytest.approx(3.75, abs=0.05)


def test_a_deviation_from_the_path_solves_it_again() -> None:
    planner = _planner()
    plan = planner.plan(0.0, PlanStart(s=0.0, v=30.0, a=0.0, l=0.0, dl=0.0, ddl=0.0), 0, PARAMS, [], 0.1)
    l, dl, ddl = plan.at_station(3.0)
    planner.plan(0.0, PlanStart(s=3.0, v=30.0, a=0.0, l=l + 0.2, dl=dl, ddl=ddl), 0, PARAMS, [], 0.1)
    assert planner.reused == 0


@pytest.mark.parametrize("key", [("aggressive", "L1"), ("normal", "L2"), ("conservative", "L3")])
def test_closed_loop_lane_changes_are_the_same_with_reuse(key: tuple[str, str]) -> None:
    a = simulate(PAPER_TABLE[key], config=SimConfig())
    b = simulate(PAPER_TABLE[key], config=SimConfig(reuse_path=True))
    ra, rb = measure_kpis(a), measure_kpis(b)
    assert ra.valid and rb.valid
    assert b.paths_reused > 0.5 * b.plan_cycles - len(rb.events) * 70  # most lane-follow cycles
    assert len(ra.events) == len(rb.events)
    for ea, eb in zip(ra.events, rb.events, strict=True):
        # the lane changes themselves are always solved; what differs is where the last lane-follow
        # cycles left the car (within REUSE_DEVIATION of the path) when each started
        assert eb.T_lc == pytest.approx(ea.T_lc, abs=0.05)
        assert eb.max_abs_ay == pytest.approx(ea.max_abs_ay, rel=0.03)
        assert eb.E_ay == pytest.approx(ea.E_ay, rel=0.05)
