"""The generic piecewise-jerk QP: structure, accuracy against independent solvers, warm start."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp

from lcpersona.errors import PlanningError
from lcpersona.planning.osqp_solver import OsqpSettings, PiecewiseJerkQP
from lcpersona.planning.qp import PiecewiseJerkSpec, QPStatus

TIGHT = OsqpSettings(eps_abs=1e-7, eps_rel=1e-7, max_iter=50000)


def _lateral_spec(n: int, *, lo: float = -2.0, hi: float = 4.5) -> PiecewiseJerkSpec:
    w_x = np.full(n, 1.0)
    w_x[-1] += 1000.0
    return PiecewiseJerkSpec.build(
        n,
        x_init=(3.75, 0.0, 0.0),
        x_bounds=(lo, hi),
        dx_bounds=(-0.3, 0.3),
        ddx_bounds=(-0.2, 0.2),
        jerk_bounds=(-0.05, 0.05),
        w_x=w_x,
        w_dx=50.0,
        w_ddx=100.0,
        w_dddx=3000.0,
    )


def _dense_objective(spec: PiecewiseJerkSpec, step: float, z: np.ndarray, *, exact: bool = True) -> float:
    n = spec.n
    x, dx, ddx = z[:n], z[n : 2 * n], z[2 * n :]
    cost = np.sum(spec.w_x * (x - spec.x_ref) ** 2) + np.sum(spec.w_dx * (dx - spec.dx_ref) ** 2)
    cost += np.sum(spec.w_ddx * ddx**2)
    if exact:
        cost += spec.w_dddx * np.sum(np.diff(ddx) ** 2) / step**2
    else:
        cost += spec.w_dddx / step**2 * (np.sum(ddx[:-1] ** 2) + np.sum(ddx[1:] ** 2))
    return float(cost)


def test_shape_rows_and_sparsity() -> None:
    qp = PiecewiseJerkQP(71, 0.1)
    P, _q, A, _lo, _hi, _ = qp.matrices(_lateral_spec(71))
    assert A.shape == (6 * 71, 3 * 71)
    assert P.shape == (213, 213)
    # upper-triangular, with the jerk coupling on the first super-diagonal of the x'' block
    assert sp.tril(P, k=-1).nnz == 0
    assert sp.triu(P, k=1).nnz == 70
    assert PiecewiseJerkQP(71, 0.1, exact_jerk=False).matrices(_lateral_spec(71))[0].nnz == 213


def test_dynamics_and_bounds_hold_on_the_solution() -> None:
    n, d = 121, 0.5
    sol = PiecewiseJerkQP(n, d, settings=TIGHT).solve(_lateral_spec(n))
    assert sol.status is QPStatus.SOLVED
    x, dx, ddx = sol.x, sol.dx, sol.ddx
    # equality rows, tolerance 1e-6 in the unscaled units
    assert np.max(np.abs(dx[1:] - dx[:-1] - d / 2 * (ddx[:-1] + ddx[1:]))) < 1e-6
    assert np.max(np.abs(x[1:] - x[:-1] - d * dx[:-1] - d * d / 3 * ddx[:-1] - d * d / 6 * ddx[1:])) < 1e-6
    assert (x[0], dx[0], ddx[0]) == pytest.approx((3.75, 0.0, 0.0), abs=1e-7)
    # bounds, tolerance 1e-6
    assert np.all(x >= -2.0 - 1e-6) and np.all(x <= 4.5 + 1e-6)
    assert np.all(np.abs(dx) <= 0.3 + 1e-6) and np.all(np.abs(ddx) <= 0.2 + 1e-6)
    assert np.all(np.abs(sol.jerk) <= 0.05 + 1e-6)
    # the jerk bound is active somewhere: the comparison below is not trivially unconstrained
    assert np.max(np.abs(sol.jerk)) > 0.05 - 1e-4


def test_equality_only_problem_matches_a_dense_kkt_solve() -> None:
    n, d = 40, 0.1
    spec = PiecewiseJerkSpec.build(
        n, x_init=(0.0, 30.0, 0.5), w_x=1.0, x_ref=np.arange(n) * d * 33.0, w_dx=20.0, dx_ref=33.0,
        w_ddx=0.5, w_dddx=1.0,
    )  # fmt: skip
    qp = PiecewiseJerkQP(n, d, settings=TIGHT)
    sol = qp.solve(spec)
    P, q, A, lo, hi, _ = qp.matrices(spec)
    Pf = (P + sp.triu(P, k=1).T).toarray()
    eq = np.flatnonzero(np.isclose(lo, hi))
    Ae = A.toarray()[eq]
    be = lo[eq]
    kkt = np.block([[Pf, Ae.T], [Ae, np.zeros((len(eq), len(eq)))]])
    y = np.linalg.solve(kkt, np.concatenate([-q, be]))[: 3 * n]
    z = y / qp.scale
    assert np.max(np.abs(sol.x - z[:n])) < 1e-5
    assert np.max(np.abs(sol.dx - z[n : 2 * n])) < 1e-6
    assert np.max(np.abs(sol.ddx - z[2 * n :])) < 1e-5
    assert sol.cost == pytest.approx(_dense_objective(spec, d, z), rel=1e-7)


@pytest.mark.parametrize("exact", [True, False])
def test_inequality_problem_matches_clarabel(exact: bool) -> None:
    cp = pytest.importorskip("cvxpy")
    n, d = 81, 0.5
    spec = _lateral_spec(n)
    sol = PiecewiseJerkQP(n, d, exact_jerk=exact, settings=TIGHT).solve(spec)
    assert sol.status is QPStatus.SOLVED

    x, dx, ddx = cp.Variable(n), cp.Variable(n), cp.Variable(n)
    cost = cp.sum(cp.multiply(spec.w_x, x**2)) + cp.sum(cp.multiply(spec.w_dx, dx**2))
    cost += cp.sum(cp.multiply(spec.w_ddx, ddx**2))
    if exact:
        cost += spec.w_dddx / d**2 * cp.sum_squares(cp.diff(ddx))
    else:
        cost += spec.w_dddx / d**2 * (cp.sum_squares(ddx[:-1]) + cp.sum_squares(ddx[1:]))
    cons = [
        x >= -2.0, x <= 4.5, cp.abs(dx) <= 0.3, cp.abs(ddx) <= 0.2, cp.abs(cp.diff(ddx)) <= 0.05 * d,
        dx[1:] - dx[:-1] == d / 2 * (ddx[:-1] + ddx[1:]),
        x[1:] - x[:-1] == d * dx[:-1] + d * d / 3 * ddx[:-1] + d * d / 6 * ddx[1:],
        x[0] == 3.75, dx[0] == 0.0, ddx[0] == 0.0,
    ]  # fmt: skip
    prob = cp.Problem(cp.Minimize(cost), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    assert prob.status == "optimal"
    assert np.max(np.abs(sol.x - x.value)) < 1e-4
    assert np.max(np.abs(sol.ddx - ddx.value)) < 1e-6
    assert sol.cost == pytest.approx(prob.value, rel=1e-6)


def test_as_shipped_cost_makes_jerk_an_acceleration_weight() -> None:
    n, d = 81, 0.5
    spec = _lateral_spec(n)
    exact = PiecewiseJerkQP(n, d, settings=TIGHT).solve(spec)
    shipped_qp = PiecewiseJerkQP(n, d, exact_jerk=False, settings=TIGHT)
    shipped = shipped_qp.solve(spec)
    z = np.concatenate([shipped.x, shipped.dx, shipped.ddx])
    assert shipped.cost == pytest.approx(_dense_objective(spec, d, z, exact=False), rel=1e-6)
    assert shipped_qp.objective(spec, shipped.x, shipped.dx, shipped.ddx) == pytest.approx(shipped.cost, rel=1e-9)
    # without the coupling, the optimiser suppresses l'' itself and converges more slowly
    assert np.max(np.abs(shipped.ddx)) < np.max(np.abs(exact.ddx))
    assert np.max(np.abs(exact.x - shipped.x)) > 1e-2


def test_warm_started_resolve_equals_cold_solve() -> None:
    n, d = 561, 0.5
    qp = PiecewiseJerkQP(n, d)
    first = qp.solve(_lateral_spec(n))
    assert first.status.ok
    shifted = _lateral_spec(n, lo=-1.9, hi=4.4)
    warm = qp.solve(shifted)
    cold = PiecewiseJerkQP(n, d).solve(shifted, warm_start=False)
    assert qp.setups == 1  # the second solve reused the workspace
    assert warm.status.ok and cold.status.ok
    assert np.max(np.abs(warm.x - cold.x)) < 1e-3
    assert warm.cost == pytest.approx(cold.cost, rel=1e-4)
    assert warm.iterations <= cold.iterations


def test_lower_above_upper_is_rejected_before_osqp() -> None:
    n = 20
    lo = np.zeros(n)
    hi = np.ones(n)
    hi[7] = -0.5
    spec = PiecewiseJerkSpec.build(n, x_init=(0.0, 0.0, 0.0), x_bounds=(lo, hi), w_x=1.0)
    qp = PiecewiseJerkQP(n, 0.1)
    sol = qp.solve(spec)
    assert sol.status is QPStatus.INVALID_BOUNDS
    assert sol.message == "x bounds at knot 7: lower 0 > upper -0.5 (1 row(s) with lower > upper)."
    assert qp.setups == 0 and math.isnan(sol.cost) and np.all(np.isnan(sol.x))


def test_infeasible_problem_is_a_status_not_an_exception() -> None:
    n = 30
    # start at x = 3.75 but the corridor ends at 1.0 from knot 5 on, with |x'| <= 0.1 over 0.5 m knots
    hi = np.full(n, 4.0)
    hi[5:] = 1.0
    spec = PiecewiseJerkSpec.build(n, x_init=(3.75, 0.0, 0.0), x_bounds=(-4.0, hi), dx_bounds=(-0.1, 0.1), w_x=1.0)
    sol = PiecewiseJerkQP(n, 0.5).solve(spec)
    assert sol.status is QPStatus.PRIMAL_INFEASIBLE
    assert not sol.status.ok
    assert sol.message.startswith("OSQP: primal infeasible")


def test_wrong_shapes_and_weights_raise_planning_error() -> None:
    with pytest.raises(
        PlanningError, match=r"x lower bound must be a scalar or an array of shape \(10,\); got shape \(9,\)."
    ):
        PiecewiseJerkSpec.build(10, x_init=(0, 0, 0), x_bounds=(np.zeros(9), 1.0))
    with pytest.raises(PlanningError, match="w_x must be finite and >= 0 at every knot."):
        PiecewiseJerkSpec.build(10, x_init=(0, 0, 0), w_x=-1.0)
    with pytest.raises(PlanningError, match="at least 2 knots"):
        PiecewiseJerkQP(1, 0.1)
    with pytest.raises(PlanningError, match="This QP has 10 knots; the problem has 11."):
        PiecewiseJerkQP(10, 0.1).solve(PiecewiseJerkSpec.build(11, x_init=(0, 0, 0)))
