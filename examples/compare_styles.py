"""Plan the same lane change with every preset of the paper's table and rank them.

python examples/compare_styles.py
"""

from __future__ import annotations

import numpy as np

from lcpersona import PAPER_TABLE
from lcpersona.planning import PathOptimizer, PathProblem, lane_change_corridor, path_horizon
from lcpersona.vehicle_params import DEFAULT_VEHICLE


def main() -> None:
    speed = 35.0  # [m/s]
    optimizer = PathOptimizer()  # one workspace, re-used for all nine presets
    for (style, level), params in PAPER_TABLE.items():
        lo, hi = lane_change_corridor(
            -1.875, 1.875, car_width=DEFAULT_VEHICLE.width, l_adc=3.75, delta_adc=params.delta_adc
        )
        plan = optimizer.plan(
            PathProblem(l0=3.75, speed=speed, length=path_horizon(speed), l_lower=lo, l_upper=hi), params
        )
        reached = float(plan.s[np.flatnonzero(np.abs(plan.l) < 0.1)[0]])
        print(f"{style.value},{level.value},{reached / speed:.3f},{np.max(np.abs(plan.ddl)) * speed**2:.3f}")


if __name__ == "__main__":
    main()
