"""Planning benchmark: median wall time per solve of the speed QP (71 knots) and the path QP
(35 m/s: 8 s x 35 m/s at 0.5 m = 561 knots), cold (a fresh OSQP workspace every cycle, as Apollo)
vs warm (update + warm start from the last solution advanced by one cycle, as the simulator
re-plans; ``*_plain``: from the last solution as it is), Apollo as shipped (its settings and
1/10/100 scaling, set up every cycle), and the speed QP written in cvxpy the way a Python user
would (re-built every cycle) and the way a careful one would (``cvxpy_dpp``: built once with
Parameters, DPP, OSQP warm start). Apollo-as-shipped path solves that end inaccurate or at its
0.09 s time limit are counted. All variants run interleaved in one process, so the ratios compare like
with like on a noisy machine.

    python benchmarks/planning.py [--cycles 60] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from functools import partial
from typing import TypeVar

import numpy as np

from lcpersona.params import PAPER_TABLE, Level, Style
from lcpersona.planning import PathOptimizer, PathProblem, SpeedOptimizer, SpeedProblem, lane_change_corridor
from lcpersona.planning.path import path_horizon
from lcpersona.vehicle_params import DEFAULT_VEHICLE

PARAMS = PAPER_TABLE[(Style.NORMAL, Level.L2)]
V = 35.0
DT_CYCLE = 0.1  # [s] planning period
SHIFT = round(V * DT_CYCLE / 0.5)  # knots the path horizon advances per cycle


def speed_problem(state: tuple[float, float, float], k: int) -> SpeedProblem:
    """Cycle k of closing on a slower car (22.2 m/s) that starts 80 m ahead; follow 8 m behind it."""
    t = np.arange(71) * 0.1
    s_upper = 80.0 + 22.2 * (t + k * DT_CYCLE) - 8.0
    # the coarse (DP) profile Apollo samples s_ref from respects the ST boundary
    s_ref = np.minimum(state[0] + state[1] * t, s_upper)
    return SpeedProblem(s0=state[0], v0=state[1], a0=state[2], v_cruise=V, v_limit=36.1, s_upper=s_upper, s_ref=s_ref)


def path_problem(state: tuple[float, float, float]) -> PathProblem:
    """A lane change from l = 3.75 m to the target-lane centre, re-planned from the last plan."""
    lo, hi = lane_change_corridor(
        -1.875, 1.875, car_width=DEFAULT_VEHICLE.width, l_adc=state[0], delta_adc=PARAMS.delta_adc
    )
    return PathProblem(
        l0=state[0], dl0=state[1], ddl0=state[2], speed=V, length=path_horizon(V), l_lower=lo, l_upper=hi
    )


def cvxpy_speed(problem: SpeedProblem) -> float:
    import cvxpy as cp

    n, dt = problem.n, problem.dt
    s, v, a = cp.Variable(n), cp.Variable(n), cp.Variable(n)
    assert problem.s_upper is not None and problem.s_ref is not None
    s_ref = problem.s_ref
    cost = (
        PARAMS.w_s * cp.sum_squares(s - s_ref)
        + PARAMS.w_v * cp.sum_squares(v - min(problem.v_cruise, 36.1))
        + PARAMS.w_a * cp.sum_squares(a)
        + PARAMS.w_j * cp.sum_squares(cp.diff(a)) / dt**2
    )
    cons = [
        s[0] == problem.s0, v[0] == problem.v0, a[0] == problem.a0,
        v[1:] == v[:-1] + dt / 2 * (a[:-1] + a[1:]),
        s[1:] == s[:-1] + dt * v[:-1] + dt**2 / 3 * a[:-1] + dt**2 / 6 * a[1:],
        s >= problem.s0, s <= problem.s_upper, v >= 0, v <= 36.1,
        a >= PARAMS.a_min, a <= PARAMS.a_max,
        cp.diff(a) >= -4.0 * dt, cp.diff(a) <= 2.0 * dt,
    ]  # fmt: skip
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.OSQP)  # what cvxpy picks for a QP; named so the choice is stable
    return float(prob.value)


class CvxpyDppSpeed:
    """The strongest baseline a Python user would write: the same speed QP built once in cvxpy with
    Parameters (DPP: cvxpy canonicalises once and only re-fills the numbers), solved by OSQP with
    cvxpy's warm start."""

    def __init__(self, n: int, dt: float) -> None:
        import cvxpy as cp

        self.s, self.v, self.a = cp.Variable(n), cp.Variable(n), cp.Variable(n)
        self.init = cp.Parameter(3)
        self.s_upper, self.s_ref = cp.Parameter(n), cp.Parameter(n)
        s, v, a = self.s, self.v, self.a
        cost = (
            PARAMS.w_s * cp.sum_squares(s - self.s_ref)
            + PARAMS.w_v * cp.sum_squares(v - min(V, 36.1))
            + PARAMS.w_a * cp.sum_squares(a)
            + PARAMS.w_j * cp.sum_squares(cp.diff(a)) / dt**2
        )
        cons = [
            s[0] == self.init[0], v[0] == self.init[1], a[0] == self.init[2],
            v[1:] == v[:-1] + dt / 2 * (a[:-1] + a[1:]),
            s[1:] == s[:-1] + dt * v[:-1] + dt**2 / 3 * a[:-1] + dt**2 / 6 * a[1:],
            s >= self.init[0], s <= self.s_upper, v >= 0, v <= 36.1,
            a >= PARAMS.a_min, a <= PARAMS.a_max,
            cp.diff(a) >= -4.0 * dt, cp.diff(a) <= 2.0 * dt,
        ]  # fmt: skip
        self.prob = cp.Problem(cp.Minimize(cost), cons)
        assert self.prob.is_dpp()

    def solve(self, problem: SpeedProblem) -> float:
        import cvxpy as cp

        assert problem.s_upper is not None and problem.s_ref is not None
        self.init.value = np.array([problem.s0, problem.v0, problem.a0])
        self.s_upper.value = np.asarray(problem.s_upper)
        self.s_ref.value = np.asarray(problem.s_ref)
        self.prob.solve(solver=cp.OSQP, warm_start=True)
        return float(self.prob.value)


T = TypeVar("T")


def timed(fn: Callable[[], T]) -> tuple[float, T]:
    """(wall time [ms], result)."""
    t0 = time.perf_counter()
    out = fn()
    return (time.perf_counter() - t0) * 1e3, out


def run(cycles: int) -> dict[str, float]:
    """Re-plan ``cycles`` times along a receding horizon, each cycle starting on the last plan
    (Apollo's stitching), timing every variant on the same problem."""
    warm_speed, warm_path = SpeedOptimizer(), PathOptimizer()
    cold_speed, cold_path = SpeedOptimizer(warm_start=False), PathOptimizer(warm_start=False)
    apollo_speed, apollo_path = SpeedOptimizer.apollo(exact_jerk=True), PathOptimizer.apollo(exact_jerk=True)
    plain_speed = SpeedOptimizer()  # warm start from the last solution as it is (no shift)
    names = (
        "speed_warm",
        "speed_plain",
        "speed_cold",
        "path_warm",
        "path_cold",
        "speed_apollo",
        "path_apollo",
        "cvxpy",
        "cvxpy_dpp",
    )
    times: dict[str, list[float]] = {k: [] for k in names}
    cvxpy_speed(speed_problem((0.0, V, 0.0), 0))  # import and first build, untimed
    dpp = CvxpyDppSpeed(71, 0.1)
    dpp.solve(speed_problem((0.0, V, 0.0), 0))  # canonicalisation, untimed
    apollo_not_solved = {"solved_inaccurate": 0, "time_limit_reached": 0, "other": 0}
    s_state = (0.0, V, 0.0)
    l_state = (3.75, 0.0, 0.0)
    for k in range(cycles):
        sp_, pp = speed_problem(s_state, k), path_problem(l_state)
        t_sw, sw = timed(partial(warm_speed.plan, sp_, PARAMS, shift=1))
        t_sc, _ = timed(partial(cold_speed.plan, sp_, PARAMS))
        t_pw, pw = timed(partial(warm_path.plan, pp, PARAMS, shift=SHIFT))
        t_pc, _ = timed(partial(cold_path.plan, pp, PARAMS))
        if not (sw.ok and pw.ok):
            raise SystemExit(f"cycle {k}: speed {sw.status.value}, path {pw.status.value}")
        times["speed_plain"].append(timed(partial(plain_speed.plan, sp_, PARAMS))[0])
        times["speed_apollo"].append(timed(partial(apollo_speed.plan, sp_, PARAMS))[0])
        t_pa, pa = timed(partial(apollo_path.plan, pp, PARAMS))
        times["path_apollo"].append(t_pa)
        if pa.status.value != "solved":
            key = pa.status.value if pa.status.value in apollo_not_solved else "other"
            apollo_not_solved[key] += 1
        times["cvxpy_dpp"].append(timed(partial(dpp.solve, sp_))[0])
        times["speed_warm"].append(t_sw)
        times["speed_cold"].append(t_sc)
        times["path_warm"].append(t_pw)
        times["path_cold"].append(t_pc)
        if k % 3 == 0:
            times["cvxpy"].append(timed(partial(cvxpy_speed, sp_))[0])
        s_state = (float(sw.s[1]), float(sw.v[1]), float(sw.a[1]))
        l_state = (float(pw.l[SHIFT]), float(pw.dl[SHIFT]), float(pw.ddl[SHIFT]))
    med = {k: statistics.median(v) for k, v in times.items()}
    cycle_warm = [a + b for a, b in zip(times["speed_warm"], times["path_warm"], strict=True)]
    cycle_cold = [a + b for a, b in zip(times["speed_cold"], times["path_cold"], strict=True)]
    return {
        "speed_ms_warm": round(med["speed_warm"], 4),
        "speed_ms_cold": round(med["speed_cold"], 4),
        "path_ms_warm": round(med["path_warm"], 4),
        "path_ms_cold": round(med["path_cold"], 4),
        "cycle_ms_median": round(statistics.median(cycle_warm), 4),
        "cycle_ms_cold": round(statistics.median(cycle_cold), 4),
        "warm_vs_cold": round(statistics.median(cycle_cold) / statistics.median(cycle_warm), 3),
        "speed_ms_apollo": round(med["speed_apollo"], 4),
        "path_ms_apollo": round(med["path_apollo"], 4),
        "apollo_vs_ours": round((med["speed_apollo"] + med["path_apollo"]) / statistics.median(cycle_warm), 3),
        "cvxpy_ms": round(med["cvxpy"], 4),
        "cvxpy_vs_ours": round(med["cvxpy"] / med["speed_warm"], 2),
        "speed_ms_warm_plain": round(med["speed_plain"], 4),
        "cvxpy_vs_ours_plain": round(med["cvxpy"] / med["speed_plain"], 2),
        "cvxpy_dpp_ms": round(med["cvxpy_dpp"], 4),
        "cvxpy_dpp_vs_ours": round(med["cvxpy_dpp"] / med["speed_warm"], 2),
        "cvxpy_dpp_vs_ours_plain": round(med["cvxpy_dpp"] / med["speed_plain"], 2),
        "apollo_path_inaccurate": apollo_not_solved["solved_inaccurate"],
        "apollo_path_time_limit": apollo_not_solved["time_limit_reached"],
        "apollo_path_other_failures": apollo_not_solved["other"],
        "cycles": cycles,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=60)
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    args = ap.parse_args()
    res = run(args.cycles)
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:>16}: {v}")


if __name__ == "__main__":
    main()
