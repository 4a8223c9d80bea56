"""Simulator benchmark: wall time of one default-scenario run, simulated seconds per wall second,
and the share of the run spent inside OSQP, for every preset of the paper's table (one process,
one core, presets interleaved over the repeats), with the kinematic model; and the dynamic
single-track model's run time against the kinematic one's, measured side by side on the same
presets (``dynamic_vs_kinematic``).

    python benchmarks/sim.py [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics

from lcpersona.params import PAPER_TABLE
from lcpersona.sim.simulation import SimConfig, VehicleModel, simulate


def run(repeats: int) -> dict[str, float | dict[str, float]]:
    simulate(PAPER_TABLE[("normal", "L2")])  # imports and first set-ups, untimed
    dynamic = SimConfig(model=VehicleModel.DYNAMIC)
    simulate(PAPER_TABLE[("normal", "L2")], config=dynamic)
    walls: dict[str, list[float]] = {}
    dyn_walls: dict[str, list[float]] = {}
    shares: dict[str, list[float]] = {}
    sim_s: dict[str, float] = {}
    for _ in range(repeats):
        for (style, level), params in PAPER_TABLE.items():
            key = f"{style.value}_{level.value}"
            res = simulate(params)
            walls.setdefault(key, []).append(res.wall_time)
            shares.setdefault(key, []).append(res.qp_time / res.wall_time)
            sim_s[key] = float(res.trace["t"].iloc[-1])
            dyn_walls.setdefault(key, []).append(simulate(params, config=dynamic).wall_time)
    per = {k: round(statistics.median(v), 4) for k, v in walls.items()}
    all_walls = [w for v in walls.values() for w in v]
    med = statistics.median(all_walls)
    return {
        "run_s_median": round(med, 4),
        "run_s_max": round(max(per.values()), 4),
        "sim_s_per_wall_s": round(statistics.median([sim_s[k] / per[k] for k in per]), 2),
        "qp_share": round(statistics.median([s for v in shares.values() for s in v]), 3),
        "dynamic_run_s_median": round(statistics.median([w for v in dyn_walls.values() for w in v]), 4),
        "dynamic_vs_kinematic": round(statistics.median([statistics.median(dyn_walls[k]) / per[k] for k in per]), 3),
        "per_preset_s": per,
        "repeats": repeats,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    args = ap.parse_args()
    res = run(args.repeats)
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k:>18}: {v}")


if __name__ == "__main__":
    main()
