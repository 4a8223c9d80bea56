"""Apollo-style piecewise-jerk speed and path QPs on OSQP."""

from lcpersona.planning.osqp_solver import APOLLO_PATH_SETTINGS, APOLLO_SPEED_SETTINGS, OsqpSettings, PiecewiseJerkQP
from lcpersona.planning.path import (
    LateralWeightScaling,
    PathOptimizer,
    PathPlan,
    PathProblem,
    lane_change_corridor,
    path_horizon,
    plan_path,
)
from lcpersona.planning.qp import PiecewiseJerkSolution, PiecewiseJerkSpec, QPStatus
from lcpersona.planning.speed import SpeedOptimizer, SpeedPlan, SpeedProblem, plan_speed

__all__ = [
    "APOLLO_PATH_SETTINGS",
    "APOLLO_SPEED_SETTINGS",
    "LateralWeightScaling",
    "OsqpSettings",
    "PathOptimizer",
    "PathPlan",
    "PathProblem",
    "PiecewiseJerkQP",
    "PiecewiseJerkSolution",
    "PiecewiseJerkSpec",
    "QPStatus",
    "SpeedOptimizer",
    "SpeedPlan",
    "SpeedProblem",
    "lane_change_corridor",
    "path_horizon",
    "plan_path",
    "plan_speed",
]
