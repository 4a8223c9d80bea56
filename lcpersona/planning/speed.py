"""Apollo-style piecewise-jerk speed optimizer (the final stage of Apollo's speed planning).

The state at knot i (t_i = i dt) is (s_i, v_i, a_i). Bounds: s from the ST boundaries,
v in [0, v_limit], a in [a_min, a_max] of the style, jerk in [-4, 2] m/s^3 by default.
Cost: w_s (s - s_ref)^2 + w_v (v - v_ref)^2 + w_a a^2 + w_j ((a_{i+1} - a_i)/dt)^2 with
v_ref = min(v_cruise, v_limit) and an optional curvature penalty p_i v_i^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from lcpersona.errors import PlanningError
from lcpersona.params import StyleParams
from lcpersona.planning.osqp_solver import APOLLO_SPEED_SETTINGS, SPEED_SETTINGS, QPWorkspaces
from lcpersona.planning.qp import PiecewiseJerkSpec, QPStatus
from lcpersona.validation import check_finite

__all__ = ["MAX_KNOTS", "SpeedOptimizer", "SpeedPlan", "SpeedProblem", "plan_speed"]

#: The most knots a speed QP may have (Apollo's has 71).
MAX_KNOTS = 5_000


FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, kw_only=True, eq=False)
class SpeedProblem:
    """One speed-planning problem.

    Attributes:
        s0, v0, a0: initial station [m], speed [m/s], acceleration [m/s^2].
        v_cruise: desired cruise speed [m/s].
        v_limit: speed limit [m/s], scalar or per knot (N,).
        dt: knot spacing [s] (Apollo: 0.1).
        horizon: planning horizon [s] (Apollo: 7).
        s_lower, s_upper: station bounds per knot (N,) from the ST boundaries [m]; None = s0 / +inf.
        s_ref: reference station per knot (N,) [m]; None = s0 + v0 t (the coarse profile of a
            cruise at the current speed, which is what Apollo's DP step gives on an open road).
        jerk_bounds: longitudinal jerk bounds [m/s^3] (Apollo: -4, 2).
        v_penalty: optional curvature penalty weight on v_i^2 per knot (N,) [s^2/m^2].
        v_ref: optional per-knot speed reference (N,) [m/s]; None = min(v_cruise, v_limit). It is
            capped by v_limit either way.
        a_lower: optional per-knot floor of the acceleration (N,) [m/s^2], combined with the style's
            a_min as the larger of the two (e.g. the friction circle's room left by the lateral
            acceleration); it is never raised above 0.
    """

    s0: float
    v0: float
    a0: float = 0.0
    v_cruise: float
    v_limit: float | FloatArray = math.inf
    dt: float = 0.1
    horizon: float = 7.0
    s_lower: FloatArray | None = None
    s_upper: FloatArray | None = None
    s_ref: FloatArray | None = None
    jerk_bounds: tuple[float, float] = (-4.0, 2.0)
    v_penalty: FloatArray | None = None
    v_ref: FloatArray | None = None
    a_lower: FloatArray | None = None

    def __post_init__(self) -> None:
        check_finite("SpeedProblem", self, ("s0", "v0", "a0", "v_cruise", "dt", "horizon"), PlanningError)
        if self.v0 < 0 or self.v_cruise < 0:
            raise PlanningError(f"v0 and v_cruise must be >= 0 m/s; got v0={self.v0!r}, v_cruise={self.v_cruise!r}.")
        if self.dt <= 0 or self.horizon <= 0:
            raise PlanningError(f"dt and horizon must be > 0; got dt={self.dt}, horizon={self.horizon}.")
        if self.horizon / self.dt > MAX_KNOTS:
            raise PlanningError(
                f"horizon / dt = {self.horizon / self.dt:.0f} knots; at most {MAX_KNOTS} are allowed "
                "(shorten the horizon or enlarge dt)."
            )
        if not self.jerk_bounds[0] <= self.jerk_bounds[1]:
            raise PlanningError(f"jerk_bounds must be (low, high) with low <= high; got {self.jerk_bounds!r}.")

    @property
    def n(self) -> int:
        """Number of knots, horizon / dt + 1."""
        return round(self.horizon / self.dt) + 1

    @property
    def t(self) -> FloatArray:
        """Knot times [s], shape (N,)."""
        return np.arange(self.n, dtype=np.float64) * self.dt


@dataclass(frozen=True, kw_only=True, eq=False)
class SpeedPlan:
    """A solved (or failed) speed plan; arrays have shape (N,) and are NaN when not ``ok``."""

    status: QPStatus
    t: FloatArray
    s: FloatArray
    v: FloatArray
    a: FloatArray
    jerk: FloatArray
    cost: float
    iterations: int
    solve_time: float
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status.ok


class SpeedOptimizer(QPWorkspaces):
    """Keeps one OSQP workspace per horizon shape and re-solves with update + warm start.

    Args:
        exact_jerk: exact jerk cost (default) or Apollo's as-shipped cost.
        settings: OSQP settings (:data:`SPEED_SETTINGS` by default; Apollo's are :data:`APOLLO_SPEED_SETTINGS`).
        scale: block scale factors of (s, v, a) (unit by default; Apollo: 1, 10, 100).
        warm_start: reuse the workspace between calls (False = set up every call, as Apollo).
    """

    DEFAULT_SETTINGS = SPEED_SETTINGS
    APOLLO_SETTINGS = APOLLO_SPEED_SETTINGS

    def spec(self, problem: SpeedProblem, params: StyleParams) -> PiecewiseJerkSpec:
        """The generic problem for ``problem`` under ``params``."""
        n = problem.n
        t = problem.t
        v_limit = np.broadcast_to(np.asarray(problem.v_limit, dtype=float), (n,))
        v_ref = np.minimum(problem.v_cruise, v_limit)
        if problem.v_ref is not None:
            v_ref = np.minimum(np.asarray(problem.v_ref, dtype=float), v_limit)
        s_lower = np.full(n, problem.s0) if problem.s_lower is None else np.asarray(problem.s_lower, dtype=float)
        s_upper = np.full(n, np.inf) if problem.s_upper is None else np.asarray(problem.s_upper, dtype=float)
        s_ref = problem.s0 + problem.v0 * t if problem.s_ref is None else np.asarray(problem.s_ref, dtype=float)
        w_dx = np.full(n, params.w_v)
        dx_ref = v_ref
        if problem.v_penalty is not None:
            # w_v (v - r)^2 + p v^2 = (w_v + p) (v - w_v r / (w_v + p))^2 + const
            pen = np.asarray(problem.v_penalty, dtype=float)
            w_dx = params.w_v + pen
            dx_ref = np.where(w_dx > 0, params.w_v * v_ref / np.where(w_dx > 0, w_dx, 1.0), 0.0)
        a_lo: float | FloatArray = params.a_min
        if problem.a_lower is not None:
            a_lo = np.minimum(np.maximum(params.a_min, np.asarray(problem.a_lower, dtype=float)), 0.0)
        return PiecewiseJerkSpec.build(
            n,
            x_init=(problem.s0, problem.v0, problem.a0),
            x_bounds=(s_lower, s_upper),
            dx_bounds=(0.0, v_limit),
            ddx_bounds=(a_lo, params.a_max),
            jerk_bounds=problem.jerk_bounds,
            w_x=params.w_s,
            x_ref=s_ref,
            w_dx=w_dx,
            dx_ref=dx_ref,
            w_ddx=params.w_a,
            w_dddx=params.w_j,
        )

    def plan(self, problem: SpeedProblem, params: StyleParams, *, shift: int = 0) -> SpeedPlan:
        """Solve ``problem`` with the style ``params``; ``shift`` as in :meth:`PiecewiseJerkQP.solve`."""
        spec = self.spec(problem, params)
        sol = self._solve(spec, problem.dt, shift)
        return SpeedPlan(
            status=sol.status,
            t=problem.t,
            s=sol.x,
            v=sol.dx,
            a=sol.ddx,
            jerk=sol.jerk,
            cost=sol.cost,
            iterations=sol.iterations,
            solve_time=sol.solve_time,
            message=sol.message,
        )


def plan_speed(problem: SpeedProblem, params: StyleParams, *, exact_jerk: bool = True) -> SpeedPlan:
    """One-shot convenience: a fresh :class:`SpeedOptimizer` solving ``problem``."""
    return SpeedOptimizer(exact_jerk=exact_jerk).plan(problem, params)
