"""A run that ends while the ego closes on a slower car is held by traffic, not failing to track
its speed (lcpersona.sim.kpi.free_speed_at_end)."""

from __future__ import annotations

import dataclasses

import pytest

from lcpersona.selection import select_params
from lcpersona.sim.kpi import HELD_HEADWAY, free_speed_at_end, measure_kpis
from lcpersona.sim.scenario import KMH, load_scenario
from lcpersona.sim.simulation import SimResult, simulate


@pytest.fixture(scope="module")
def slow_weave() -> SimResult:
    """Normal L2 on the paper's weave at a stated 99 km/h ("keep it under 100"): it passes two of
    the 80 km/h cars, and the 40 s end comes while it closes on the third."""
    sc = load_scenario("three_vehicle").with_reference_speed(99.0)
    return simulate(select_params("normal", level="L2", table="derived").params, sc)


def test_a_run_ending_behind_a_slower_car_is_held_not_failing(slow_weave: SimResult) -> None:
    v_end = float(slow_weave.trace["v"].iloc[-1])
    cruise = slow_weave.scenario.ego.cruise
    assert cruise == pytest.approx(99.0 * KMH)
    assert v_end < 0.9 * cruise  # the end-speed rule against the cruise speed alone flags this run
    v3 = next(t.speed for t in slow_weave.scenario.traffic if t.name == "V3")
    assert free_speed_at_end(slow_weave) == pytest.approx(v3, abs=1e-9)  # scripted: constant speed
    rep = measure_kpis(slow_weave)
    assert rep.valid, rep.invalid_reason
    assert rep.summary["n_lane_changes"] >= 2 and rep.tracking["max_speed_error"] < 1.0


def test_the_same_end_with_no_car_ahead_is_a_speed_tracking_failure(slow_weave: SimResult) -> None:
    t_last, seen = slow_weave.snapshots[-1]
    s_ego = float(slow_weave.trace["s"].iloc[-1])
    far = tuple(dataclasses.replace(o, s=o.s + 10 * HELD_HEADWAY * 40.0) if o.s > s_ego else o for o in seen)
    free_road = dataclasses.replace(slow_weave, snapshots=(*slow_weave.snapshots[:-1], (t_last, far)))
    assert free_speed_at_end(free_road) == slow_weave.scenario.ego.cruise
    rep = measure_kpis(free_road)
    assert not rep.valid
    v_end = float(slow_weave.trace["v"].iloc[-1])
    err = rep.tracking["max_speed_error"]
    assert rep.invalid_reason == f"speed-tracking failure (max |v_ref - v| = {err:.2f} m/s, final v = {v_end:.1f} m/s)"
