"""Lane-change admission: UN R79's critical distance, UN R157's follower braking, RSS ahead, by the
numbers, and the same verdict for every style."""

from __future__ import annotations

import math

import pytest

from lcpersona.safety.rules import (
    APOLLO_MIN_GAP,
    APOLLO_ONLY,
    FOLLOWER_MODEL,
    RssParams,
    admit,
    follower_deceleration,
    model_braking,
    model_gap,
    r79_critical_distance,
    rss_distance,
)
from lcpersona.sim.car_following import acc_acceleration
from lcpersona.sim.traffic import VehicleSnapshot

KMH = 1 / 3.6
EGO_LEN = 4.933


def snap(name: str, s: float, l: float, v: float, dl: float = 0.0) -> VehicleSnapshot:
    return VehicleSnapshot(name, s, l, v, 4.8, 1.9, dl)


def test_r79_critical_distance() -> None:
    # S = dv t_B + dv^2 / (2 a) + v_ego t_G with a = 3, t_B = 0.4, t_G = 1 (UN R79 para. 5.6.4.7)
    dv = (130 - 100) * KMH
    expected = dv * 0.4 + dv * dv / 6.0 + 100 * KMH
    assert r79_critical_distance(130 * KMH, 100 * KMH) == pytest.approx(expected)
    assert r79_critical_distance(80 * KMH, 100 * KMH) == pytest.approx(100 * KMH)  # not approaching


def test_r157_follower_braking_and_its_delay() -> None:
    # the follower keeps its speed for A s, then needs dv^2 / (2 (gap - dv A - v_ego)) to keep 1 s
    dv, v = 10.0, 25.0
    assert follower_deceleration(80.0, v + dv, v, delay=0.4) == pytest.approx(dv * dv / (2 * (80.0 - 4.0 - 25.0)))
    assert follower_deceleration(80.0, v + dv, v, delay=1.4) > follower_deceleration(80.0, v + dv, v, delay=0.4)
    assert follower_deceleration(28.0, v + dv, v, delay=0.4) == math.inf  # no braking keeps the gap
    assert follower_deceleration(5.0, v - 1.0, v, delay=0.4) == 0.0


def test_rss_distance() -> None:
    p = RssParams(response_time=0.5, accel_max=1.0, brake_min=6.0, brake_max=6.0)
    # v rho + a rho^2 / 2 + (v + rho a)^2 / (2 b_min) - v_f^2 / (2 b_max)
    assert rss_distance(30.0, 20.0, p) == pytest.approx(15.0 + 0.125 + 30.5**2 / 12.0 - 400.0 / 12.0)
    assert rss_distance(10.0, 40.0, p) == 0.0


def test_the_model_gap_is_where_the_idm_driver_brakes_3_m_s2() -> None:
    for v_rear, v_ego in ((36.0, 36.0), (36.0, 30.0), (25.0, 20.0)):
        gap = model_gap(v_rear, v_ego)
        a = acc_acceleration(v_rear, v_rear, gap, v_ego, 0.0, FOLLOWER_MODEL)  # at its desired speed
        assert a == pytest.approx(-3.0, abs=1e-6)


def test_the_model_braking_bounds_what_the_idm_driver_brakes_behind_the_ego() -> None:
    for v_rear, v_ego in ((36.0, 36.0), (36.0, 30.0), (25.0, 20.0)):
        # the inverse of model_gap: at the model gap for b the bound is b
        for b in (1.0, 3.0, 6.0):
            assert model_braking(model_gap(v_rear, v_ego, b), v_rear, v_ego) == pytest.approx(b, rel=1e-12)
        # the driver's braking up to its desired speed is less by the free-road term
        for gap, factor in ((20.0, 1.0), (50.0, 1.1), (80.0, 1.25)):
            a = acc_acceleration(v_rear, factor * v_rear, gap, v_ego, 0.0, FOLLOWER_MODEL)
            assert -a <= model_braking(gap, v_rear, v_ego) + 1e-9
        # closer or closing faster asks for more
        assert model_braking(30.0, v_rear, v_ego) > model_braking(40.0, v_rear, v_ego)
    assert model_braking(40.0, 30.0, 25.0) > model_braking(40.0, 30.0, 30.0)
    assert model_braking(math.inf, 30.0, 25.0) == 0.0


def test_the_fast_car_from_behind_is_refused_where_apollo_admits_it() -> None:
    """100 km/h, a 160 km/h car 95 m behind in the target lane: Apollo's 3 s x closing-speed test
    passes (49 m needed), UN R157 with a driver model does not (the car would brake at ~6 m/s^2)."""
    ego_s, v = 0.0, 100 * KMH
    fast = snap("fast", -95.0, 3.75, 160 * KMH)
    assert admit(ego_s, v, EGO_LEN, [fast], 1.875, 5.625, rules=APOLLO_ONLY).ok
    verdict = admit(ego_s, v, EGO_LEN, [fast], 1.875, 5.625)
    assert not verdict.ok and verdict.rule == "r157" and verdict.vehicle == "fast"
    gap = 95.0 - (4.8 + EGO_LEN) / 2
    assert verdict.margin == pytest.approx(gap - model_gap(160 * KMH, v))


def test_a_new_detection_asks_for_more_room() -> None:
    """R157's A = 1.4 s for a vehicle tracked less than 1 s: the same gap passes with 0.4 s."""
    v = 25.0
    gap = 0.4 * 8.0 + 64.0 / 6.0 + v + 2.0  # R79's distance + 2 m for dv = 8
    rear = snap("r", -(gap + (4.8 + EGO_LEN) / 2), 3.75, v + 8.0)
    tracked = admit(0.0, v, EGO_LEN, [rear], 1.875, 5.625, tracked={"r": 5.0}, elapsed=1.0)
    new = admit(0.0, v, EGO_LEN, [rear], 1.875, 5.625, tracked={"r": 0.2}, elapsed=0.0)
    assert tracked.ok
    assert not new.ok and new.rule in ("r157", "r79")


def test_rss_ahead_and_a_vehicle_moving_into_the_lane_count() -> None:
    v = 35.0
    lead = snap("lead", 40.0, 3.75, 25.0)  # 35 m gap: Apollo's 30 m passes, RSS (~90 m) does not
    assert admit(0.0, v, EGO_LEN, [lead], 1.875, 5.625, rules=APOLLO_ONLY).ok
    assert admit(0.0, v, EGO_LEN, [lead], 1.875, 5.625).rule == "rss"
    merging = snap("m", 8.0, 7.5, v, dl=-1.0)  # in lane 2, moving into lane 1 beside the ego
    assert admit(0.0, v, EGO_LEN, [merging], 1.875, 5.625, rules=APOLLO_ONLY).ok  # Apollo sees lane 2
    assert not admit(0.0, v, EGO_LEN, [merging], 1.875, 5.625).ok


def test_a_standing_car_behind_is_skipped_by_apollo_s_test_as_in_apollo() -> None:
    """Apollo's clear-to-change test skips static obstacles (speed <= 0.5 m/s): a driver who has
    stopped 6 m behind a car standing at its lane's end to let it in no longer holds it up; R157's
    driver model still asks for its standstill gap, and the same car creeping at 1 m/s is refused."""
    half = (4.8 + EGO_LEN) / 2
    stopped = snap("r", -(6.0 + half), 3.75, 0.0)
    assert admit(0.0, 0.0, EGO_LEN, [stopped], 1.875, 5.625).ok
    creeping = snap("r", -(6.0 + half), 3.75, 1.0)
    verdict = admit(0.0, 0.0, EGO_LEN, [creeping], 1.875, 5.625)
    assert not verdict.ok and verdict.rule == "apollo" and verdict.margin == pytest.approx(6.0 - APOLLO_MIN_GAP)
    close = snap("r", -(1.0 + half), 3.75, 0.0)  # 1 m: inside the driver model's 2.5 m standstill gap
    verdict = admit(0.0, 0.0, EGO_LEN, [close], 1.875, 5.625)
    assert not verdict.ok and verdict.rule == "r157"
    ahead = snap("f", 6.0 + half, 3.75, 0.0)  # a standing car ahead still needs Apollo's 10 m
    assert admit(0.0, 0.0, EGO_LEN, [ahead], 1.875, 5.625).rule == "apollo"
