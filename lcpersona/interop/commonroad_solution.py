"""A CommonRoad drive's outcome: the ego's trajectory as a CommonRoad solution, whether it reached
the planning problem's goal, and the verdict on the drive (the scene: :mod:`lcpersona.interop.commonroad`).

- **Solution.** The ego's trajectory, sampled at the scenario's time steps, as a CommonRoad
  solution file (kinematic single-track model, ``KSState``: rear-axle position, steering angle,
  speed, yaw; vehicle type BMW 320i, cost function WX1) that commonroad-io's solution reader
  reads back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lcpersona.interop.commonroad import CommonRoadScene

if TYPE_CHECKING:
    from lcpersona.sim.kpi import RunReport

__all__ = ["drive_verdict", "goal_reached", "solution_states", "write_solution"]


def solution_states(scene: CommonRoadScene, trace: Any) -> list[Any]:
    """The ego's drive as KS states (rear-axle position, steering angle, speed, yaw), one per
    CommonRoad time step."""
    from commonroad.scenario.state import KSState

    t = trace["t"].to_numpy()
    states = []
    for k in range(math.floor(t[-1] / scene.dt + 1e-9) + 1):
        i = int(np.argmin(np.abs(t - k * scene.dt)))
        row = trace.iloc[i]
        states.append(
            KSState(
                time_step=k,
                position=np.array([float(row["x"]), float(row["y"])]),
                steering_angle=float(row["delta"]),
                velocity=float(row["v"]),
                orientation=float(row["heading"]),
            )
        )
    return states


def goal_reached(scene: CommonRoadScene, trace: Any) -> bool:
    """Whether a state of the drive satisfies the planning problem's goal (commonroad-io's check)."""
    return any(bool(scene.goal.is_reached(st)) for st in solution_states(scene, trace))


def drive_verdict(report: RunReport, collisions: Sequence[tuple[float, str]], reached: bool) -> tuple[bool, str]:
    """Whether a CommonRoad drive did its planning problem's task, and the words for it.

    The task is the scenario's: reach the goal with no collision (``collisions``: CommonRoad's
    occupancy check, ``(t, obstacle)``; and the safety monitor's), on the road and in control.
    ``report.valid`` answers another question: whether the run is a KPI sample of a lane change (the
    sweep's), which a recorded scenario need not give (the A9's ego follows the car ahead). Where
    that is the only thing missing it is said as what it is, not as a failed drive::

        goal reached without collision (not a lane-change KPI sample: no lane change)
        FAILED: collision with O11 at t = 2.20 s (CommonRoad occupancy check)
    """
    safe = report.safety is None or report.safety.safe
    if collisions:
        t, name = collisions[0]
        problem = f"collision with {name} at t = {t:.2f} s (CommonRoad occupancy check)"
    elif not safe:
        problem = report.invalid_reason  # the monitor's findings are the report's first reasons
    elif not reached:
        problem = "goal not reached"
    else:
        problem = ""
    text = f"FAILED: {problem}" if problem else "goal reached without collision"
    if safe and not collisions and report.invalid_reason:
        text += f" (not a lane-change KPI sample: {report.invalid_reason})"
    return not problem, text


def write_solution(scene: CommonRoadScene, trace: Any, path: str | Path) -> Path:
    """The ego's drive as a CommonRoad solution file (KS states at the scenario's time steps)."""
    from commonroad.common.solution import (
        CommonRoadSolutionWriter,
        CostFunction,
        PlanningProblemSolution,
        Solution,
        VehicleModel,
        VehicleType,
    )
    from commonroad.scenario.trajectory import Trajectory

    from lcpersona.files import atomic_path

    pps = PlanningProblemSolution(
        planning_problem_id=scene.planning_problem_id,
        vehicle_type=VehicleType.BMW_320i,
        vehicle_model=VehicleModel.KS,
        cost_function=CostFunction.WX1,
        trajectory=Trajectory(0, solution_states(scene, trace)),
    )
    out = Path(path)
    with atomic_path(out) as tmp:
        writer = CommonRoadSolutionWriter(Solution(scene.scenario_id, [pps]))
        writer.write_to_file(output_path=str(tmp.parent), filename=tmp.name, overwrite=True)
    return out
