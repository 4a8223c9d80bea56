"""The generic piecewise-jerk QP in Apollo's layout: the problem, its matrices and its results.

Variables (3N, N knots, step D; D is ds for a path, dt for a speed profile)::

    z = [x_0 .. x_{N-1},  x'_0 .. x'_{N-1},  x''_0 .. x''_{N-1}]

solved in Apollo's scaled form y = (x, 10 x', 100 x'') and unscaled afterwards.

Rows (6N, Apollo's order)::

    3N   box bounds on x, x', x''
    N-1  jerk       jerk_lo * D <= x''_{i+1} - x''_i <= jerk_hi * D
    N-1  velocity   x'_{i+1} - x'_i - D/2 (x''_i + x''_{i+1}) = 0
    N-1  position   x_{i+1} - x_i - D x'_i - D^2/3 x''_i - D^2/6 x''_{i+1} = 0
    3    initial    (x_0, x'_0, x''_0) = x_init

Cost (plain sums over the knots; only the jerk term carries 1/D^2)::

    sum_i w_x_i (x_i - x_ref_i)^2 + w_dx_i (x'_i - dx_ref_i)^2 + w_ddx_i x''_i^2
      + w_dddx / D^2 sum_{i<N-1} (x''_{i+1} - x''_i)^2

``exact_jerk=False`` reproduces the cost Apollo ships: it writes the jerk coupling term
(and 2x too large) into the lower triangle of P, which OSQP ignores, so the jerk weight acts as
an extra acceleration weight: w_dddx/D^2 (x''_i^2 + x''_{i+1}^2) with no cross term.

The constraint matrix depends only on (N, D) (:class:`PiecewiseJerkLayout`); the solver
(:mod:`lcpersona.planning.osqp_solver`) sets up one OSQP workspace per shape and every later solve
only updates q, l, u and the values of P, then warm-starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
import numpy.typing as npt
import scipy.sparse as sp

from lcpersona.errors import PlanningError

__all__ = [
    "APOLLO_SCALE",
    "UNIT_SCALE",
    "PiecewiseJerkLayout",
    "PiecewiseJerkSolution",
    "PiecewiseJerkSpec",
    "QPStatus",
]

FloatArray = npt.NDArray[np.float64]

#: Apollo's block scale factors for (x, x', x'').
APOLLO_SCALE: tuple[float, float, float] = (1.0, 10.0, 100.0)
#: Unit block scaling (what the lcpersona optimizers use; Apollo's is APOLLO_SCALE).
UNIT_SCALE: tuple[float, float, float] = (1.0, 1.0, 1.0)
# OSQP treats |bound| >= 1e30 as infinite; Apollo uses 1e10 for "unbounded".
_INF = 1e30


class QPStatus(Enum):
    """Outcome of one QP solve (ours, not OSQP's integers)."""

    SOLVED = "solved"
    SOLVED_INACCURATE = "solved_inaccurate"
    PRIMAL_INFEASIBLE = "primal_infeasible"
    DUAL_INFEASIBLE = "dual_infeasible"
    MAX_ITER_REACHED = "max_iter_reached"
    TIME_LIMIT_REACHED = "time_limit_reached"
    INVALID_BOUNDS = "invalid_bounds"
    INTERRUPTED = "interrupted"
    UNSOLVED = "unsolved"

    @property
    def ok(self) -> bool:
        """True when the solution can be used (Apollo accepts solved and solved-inaccurate)."""
        return self in (QPStatus.SOLVED, QPStatus.SOLVED_INACCURATE)


def _vec(value: float | npt.ArrayLike, n: int, name: str) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise PlanningError(f"{name} must be a scalar or an array of shape ({n},); got shape {arr.shape}.")
    return arr.astype(float, copy=False)


@dataclass(frozen=True, kw_only=True, eq=False)
class PiecewiseJerkSpec:
    """One piecewise-jerk problem instance on a fixed shape (N knots).

    Array arguments take a scalar (same at every knot) or an array of shape (N,);
    ``jerk_lower``/``jerk_upper`` a scalar or shape (N-1,). Units are those of x per
    unit of the step variable (e.g. m, m/s, m/s^2, m/s^3 for a speed profile).
    """

    n: int
    x_init: tuple[float, float, float]
    x_lower: FloatArray
    x_upper: FloatArray
    dx_lower: FloatArray
    dx_upper: FloatArray
    ddx_lower: FloatArray
    ddx_upper: FloatArray
    jerk_lower: FloatArray
    jerk_upper: FloatArray
    w_x: FloatArray
    x_ref: FloatArray
    w_dx: FloatArray
    dx_ref: FloatArray
    w_ddx: FloatArray
    w_dddx: float

    @classmethod
    def build(
        cls,
        n: int,
        *,
        x_init: tuple[float, float, float],
        x_bounds: tuple[float | npt.ArrayLike, float | npt.ArrayLike] = (-math.inf, math.inf),
        dx_bounds: tuple[float | npt.ArrayLike, float | npt.ArrayLike] = (-math.inf, math.inf),
        ddx_bounds: tuple[float | npt.ArrayLike, float | npt.ArrayLike] = (-math.inf, math.inf),
        jerk_bounds: tuple[float | npt.ArrayLike, float | npt.ArrayLike] = (-math.inf, math.inf),
        w_x: float | npt.ArrayLike = 0.0,
        x_ref: float | npt.ArrayLike = 0.0,
        w_dx: float | npt.ArrayLike = 0.0,
        dx_ref: float | npt.ArrayLike = 0.0,
        w_ddx: float | npt.ArrayLike = 0.0,
        w_dddx: float = 0.0,
    ) -> PiecewiseJerkSpec:
        if n < 2:
            raise PlanningError(f"A piecewise-jerk problem needs at least 2 knots; got {n}.")
        if len(x_init) != 3:
            raise PlanningError(f"x_init must be (x, x', x''); got {x_init!r}.")
        spec = cls(
            n=n,
            x_init=(float(x_init[0]), float(x_init[1]), float(x_init[2])),
            x_lower=_vec(x_bounds[0], n, "x lower bound"),
            x_upper=_vec(x_bounds[1], n, "x upper bound"),
            dx_lower=_vec(dx_bounds[0], n, "x' lower bound"),
            dx_upper=_vec(dx_bounds[1], n, "x' upper bound"),
            ddx_lower=_vec(ddx_bounds[0], n, "x'' lower bound"),
            ddx_upper=_vec(ddx_bounds[1], n, "x'' upper bound"),
            jerk_lower=_vec(jerk_bounds[0], n - 1, "jerk lower bound"),
            jerk_upper=_vec(jerk_bounds[1], n - 1, "jerk upper bound"),
            w_x=_vec(w_x, n, "w_x"),
            x_ref=_vec(x_ref, n, "x_ref"),
            w_dx=_vec(w_dx, n, "w_dx"),
            dx_ref=_vec(dx_ref, n, "dx_ref"),
            w_ddx=_vec(w_ddx, n, "w_ddx"),
            w_dddx=float(w_dddx),
        )
        for name in ("w_x", "w_dx", "w_ddx"):
            arr = getattr(spec, name)
            if not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise PlanningError(f"{name} must be finite and >= 0 at every knot.")
        if not (math.isfinite(spec.w_dddx) and spec.w_dddx >= 0):
            raise PlanningError(f"w_dddx must be finite and >= 0; got {spec.w_dddx!r}.")
        return spec


@dataclass(frozen=True, kw_only=True, eq=False)
class PiecewiseJerkSolution:
    """The result of one solve. Arrays are read-only, shape (N,) (jerk: (N-1,)).

    Attributes:
        status: our status; arrays are NaN unless ``status.ok``.
        x, dx, ddx: the unscaled solution.
        jerk: (x''_{i+1} - x''_i) / D.
        cost: the objective value of the QP that was solved (incl. constant terms).
        iterations: ADMM iterations.
        solve_time: OSQP's solve time [s] (setup excluded).
        setup_time: OSQP setup time of this call [s] (0 when the workspace was reused).
        message: why the QP was rejected or failed; empty when solved.
    """

    status: QPStatus
    x: FloatArray
    dx: FloatArray
    ddx: FloatArray
    jerk: FloatArray
    cost: float
    iterations: int
    solve_time: float
    setup_time: float
    message: str = ""


class PiecewiseJerkLayout:
    """The matrices of a piecewise-jerk QP of fixed shape (what every solve of that shape shares).

    Args:
        n: number of knots N (>= 2).
        step: knot spacing D (ds [m] for a path, dt [s] for a speed profile), > 0.
        exact_jerk: True (default) for the exact jerk cost; False for Apollo's as-shipped cost.
        scale: the block scale factors (Apollo: 1, 10, 100).
    """

    def __init__(
        self,
        n: int,
        step: float,
        *,
        exact_jerk: bool = True,
        scale: tuple[float, float, float] = APOLLO_SCALE,
    ) -> None:
        if n < 2:
            raise PlanningError(f"A piecewise-jerk problem needs at least 2 knots; got {n}.")
        if not (math.isfinite(step) and step > 0):
            raise PlanningError(f"The knot step must be > 0; got {step!r}.")
        self.n = n
        self.step = float(step)
        self.exact_jerk = exact_jerk
        self.scale = np.repeat(np.asarray(scale, dtype=float), n)  # per variable
        self._A = self._build_A()
        self._P_indices, self._P_indptr = self._P_pattern()

    # ----------------------------------------------------------------- structure
    def _P_pattern(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        n = self.n
        indices: list[int] = []
        indptr = [0]
        for j in range(3 * n):
            if self.exact_jerk and j > 2 * n:
                indices.append(j - 1)  # coupling x''_{i} x''_{i+1}, upper triangle
            indices.append(j)
            indptr.append(len(indices))
        return np.asarray(indices, dtype=np.int64), np.asarray(indptr, dtype=np.int64)

    def _build_A(self) -> sp.csc_matrix:
        n, d = self.n, self.step
        rows: list[int] = []
        cols: list[int] = []
        vals: list[float] = []

        def put(r: int, c: int, v: float) -> None:
            rows.append(r)
            cols.append(c)
            vals.append(v)

        for i in range(3 * n):
            put(i, i, 1.0)
        r = 3 * n
        for i in range(n - 1):  # jerk
            put(r, 2 * n + i, -1.0)
            put(r, 2 * n + i + 1, 1.0)
            r += 1
        for i in range(n - 1):  # velocity consistency
            put(r, n + i, -1.0)
            put(r, n + i + 1, 1.0)
            put(r, 2 * n + i, -d / 2)
            put(r, 2 * n + i + 1, -d / 2)
            r += 1
        for i in range(n - 1):  # position consistency
            put(r, i, -1.0)
            put(r, i + 1, 1.0)
            put(r, n + i, -d)
            put(r, 2 * n + i, -d * d / 3)
            put(r, 2 * n + i + 1, -d * d / 6)
            r += 1
        for k in range(3):  # initial state
            put(r, k * n, 1.0)
            r += 1
        # Scaled variables y = S x: A x = (A S^-1) y. The box rows keep coefficient 1 (their bounds
        # are scaled instead), as Apollo writes them.
        col_scale = 1.0 / self.scale[np.asarray(cols)]
        box = np.arange(len(vals)) < 3 * n
        scaled = np.where(box, np.asarray(vals), np.asarray(vals) * col_scale)
        return sp.csc_matrix((scaled, (rows, cols)), shape=(r, 3 * n))

    @property
    def n_constraints(self) -> int:
        return int(self._A.shape[0])

    def matrices(
        self, spec: PiecewiseJerkSpec
    ) -> tuple[sp.csc_matrix, FloatArray, sp.csc_matrix, FloatArray, FloatArray, float]:
        """The scaled QP ``min 1/2 y'Py + q'y + c  s.t.  l <= Ay <= u`` for ``spec``.

        Returns (P upper-triangular CSC, q, A, l, u, c). Exposed for tests and cross-checks.
        """
        Px, q, c = self._cost(spec)
        P = sp.csc_matrix((Px, self._P_indices, self._P_indptr), shape=(3 * self.n, 3 * self.n))
        lo, hi = self._bounds(spec)
        return P, q, self._A.copy(), lo, hi, c

    def _cost(self, spec: PiecewiseJerkSpec) -> tuple[FloatArray, FloatArray, float]:
        n, d2 = self.n, self.step * self.step
        wj = spec.w_dddx / d2
        jerk_diag = np.full(n, 2.0 * wj)
        jerk_diag[0] = wj
        jerk_diag[-1] = wj
        # OSQP minimises 1/2 z'Pz: every diagonal entry is 2x the weight.
        diag = np.concatenate([2.0 * spec.w_x, 2.0 * spec.w_dx, 2.0 * (spec.w_ddx + jerk_diag)])
        q = np.concatenate([-2.0 * spec.w_x * spec.x_ref, -2.0 * spec.w_dx * spec.dx_ref, np.zeros(n)])
        const = float(np.sum(spec.w_x * spec.x_ref**2) + np.sum(spec.w_dx * spec.dx_ref**2))
        s = self.scale
        diag = diag / (s * s)
        q = q / s
        if not self.exact_jerk:
            return diag, q, const
        # Interleave the coupling values (-2 w/D^2, per 1/2 z'Pz) before each diagonal of x''_{1..}.
        off = np.full(n - 1, -2.0 * wj) / (s[2 * n] * s[2 * n])
        Px = np.empty(3 * n + n - 1)
        Px[: 2 * n + 1] = diag[: 2 * n + 1]
        tail = np.empty(2 * (n - 1))
        tail[0::2] = off
        tail[1::2] = diag[2 * n + 1 :]
        Px[2 * n + 1 :] = tail
        return Px, q, const

    def _bounds(self, spec: PiecewiseJerkSpec) -> tuple[FloatArray, FloatArray]:
        s = self.scale
        d = self.step
        n = self.n
        lo = np.concatenate(
            [
                np.concatenate([spec.x_lower, spec.dx_lower, spec.ddx_lower]) * s,
                spec.jerk_lower * d,
                np.zeros(2 * (n - 1)),
                np.asarray(spec.x_init),
            ]
        )
        hi = np.concatenate(
            [
                np.concatenate([spec.x_upper, spec.dx_upper, spec.ddx_upper]) * s,
                spec.jerk_upper * d,
                np.zeros(2 * (n - 1)),
                np.asarray(spec.x_init),
            ]
        )
        return np.clip(lo, -_INF, _INF), np.clip(hi, -_INF, _INF)

    def _check_bounds(self, spec: PiecewiseJerkSpec) -> str:
        pairs = (
            ("x", spec.x_lower, spec.x_upper),
            ("x'", spec.dx_lower, spec.dx_upper),
            ("x''", spec.ddx_lower, spec.ddx_upper),
            ("jerk", spec.jerk_lower, spec.jerk_upper),
        )
        for name, lo, hi in pairs:
            if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
                return f"{name} bounds contain NaN."
            bad = np.flatnonzero(lo > hi)
            if bad.size:
                i = int(bad[0])
                return (
                    f"{name} bounds at knot {i}: lower {lo[i]:.6g} > upper {hi[i]:.6g} "
                    f"({bad.size} row(s) with lower > upper)."
                )
        if not all(math.isfinite(v) for v in spec.x_init):
            return f"x_init must be finite; got {spec.x_init!r}."
        return ""

    # --------------------------------------------------------------------- solve

    def objective(self, spec: PiecewiseJerkSpec, x: FloatArray, dx: FloatArray, ddx: FloatArray) -> float:
        """The objective of ``spec`` (this QP's cost variant) at an unscaled point."""
        Px, q, const = self._cost(spec)
        P = sp.csc_matrix((Px, self._P_indices, self._P_indptr), shape=(3 * self.n, 3 * self.n))
        y = np.concatenate([x, dx, ddx]) * self.scale
        Pfull = P + sp.triu(P, k=1).T
        return float(0.5 * y @ (Pfull @ y) + q @ y + const)
