"""Plan one lane change with a preset of the paper's table and print what the QPs decided.

python examples/plan_lane_change.py [aggressive|normal|conservative] [L1|L2|L3]
"""

from __future__ import annotations

import sys

import numpy as np

from lcpersona import PAPER_TABLE, Level, Style
from lcpersona.planning import PathOptimizer, PathProblem, lane_change_corridor, path_horizon
from lcpersona.vehicle_params import DEFAULT_VEHICLE


def main() -> None:
    style = Style.parse(sys.argv[1] if len(sys.argv) > 1 else "normal")
    level = Level.parse(sys.argv[2] if len(sys.argv) > 2 else "L2")
    params = PAPER_TABLE[(style, level)]
    speed = 35.0  # [m/s], 126 km/h
    lo, hi = lane_change_corridor(
        -1.875, 1.875, car_width=DEFAULT_VEHICLE.width, l_adc=3.75, delta_adc=params.delta_adc
    )
    plan = PathOptimizer().plan(
        PathProblem(l0=3.75, speed=speed, length=path_horizon(speed), l_lower=lo, l_upper=hi), params
    )
    reached = float(plan.s[np.flatnonzero(np.abs(plan.l) < 0.1)[0]])
    print(f"style={style.value} level={level.value} status={plan.status.value}")
    print(f"reach_m={reached:.1f} reach_s={reached / speed:.2f} max_ay={np.max(np.abs(plan.ddl)) * speed**2:.3f}")


if __name__ == "__main__":
    main()
