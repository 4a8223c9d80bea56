"""Why lcpersona's lateral KPIs sit below the paper's: the same 9 presets re-driven with one cause
changed at a time, and each row compared with the paper's A2 table.

Variants (all on the default motorway, traffic seed 1 unless ``--seeds``):

- ``centre``: the lane-change window lcpersona used before (0.1 m off the lane centres);
- ``motion``: the window from the start of the lateral motion to its end (the paper's reading,
  ``evaluate``'s default now);
- ``dynamic``: ``motion`` with the dynamic single-track ego instead of the kinematic one;
- ``density5`` / ``density30``: ``motion`` at 5 and 30 vehicles per km and lane.

Per variant it prints, over the 9 rows, the mean deviation from the paper (ours / paper - 1) and
the number of rows within 30 % of it for T_lc, max|a_y| and E_ay (the whole drive's lateral
acceleration, the road curve's v^2 kappa included) and for the lane change's own max|a_y| and E_ay
(the curve's share taken out), and the Spearman rank correlations. It also prints, per paper row,
what a lane change of the paper's T_lc needs at least: the peak and the integral of the lateral
acceleration of a sinusoidal lateral-acceleration profile moving one lane in T_lc (2 pi d / T^2 and
2 pi^2 d^2 / T^3): the paper's long, gentle changes carry more lateral acceleration than the
manoeuvre itself needs.

    python benchmarks/magnitude.py [--variants centre,motion,dynamic,density5,density30] [--seeds 1] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lcpersona.evaluation.drive import DriveConfig
from lcpersona.evaluation.report import PAPER_KPIS, agreement, summary_table
from lcpersona.evaluation.table import evaluate_table
from lcpersona.params import PAPER_TABLE
from lcpersona.sim.simulation import VehicleModel
from lcpersona.sim.sumo_process import TrafficDemand

LANE_WIDTH = 3.75  # [m] the default motorway's (the paper's A2 lanes are 3.5-3.75 m)
VARIANTS: dict[str, DriveConfig] = {
    "centre": DriveConfig(window="centre"),
    "motion": DriveConfig(window="motion"),
    "dynamic": DriveConfig(window="motion", model=VehicleModel.DYNAMIC),
    "density5": DriveConfig(window="motion", demand=TrafficDemand(density=5.0)),
    "density30": DriveConfig(window="motion", demand=TrafficDemand(density=30.0)),
}
#: (our column, the paper's column index in PAPER_KPIS)
COLUMNS = {"T_lc": 0, "max_abs_ay": 1, "E_ay": 2, "max_abs_ay_lc": 1, "E_ay_lc": 2}


def kinematic_floor() -> list[dict[str, Any]]:
    """Per paper row: its T_lc, max|a_y|, E_ay beside a sinusoidal lane change of the same T_lc."""
    rows = []
    for (style, level), (t_lc, ay, e_ay) in PAPER_KPIS.items():
        peak = 2.0 * math.pi * LANE_WIDTH / t_lc**2
        energy = 2.0 * math.pi**2 * LANE_WIDTH**2 / t_lc**3
        rows.append({
            "style": style, "level": level, "T_lc": t_lc, "max_abs_ay": ay, "sine_peak": round(peak, 3),
            "ay_over_sine": round(ay / peak, 2), "E_ay": e_ay, "sine_E": round(energy, 2),
            "E_over_sine": round(e_ay / energy, 2),
        })  # fmt: skip
    return rows


def measure(name: str, cfg: DriveConfig, seeds: list[int], workers: int) -> dict[str, Any]:
    t0 = time.perf_counter()
    ev = evaluate_table(PAPER_TABLE, seeds=seeds, config=cfg, workers=workers)
    table = summary_table(ev)
    out: dict[str, Any] = {"variant": name, "lane_changes": len(ev.events)}
    for col, k in COLUMNS.items():
        dev = []
        for r in table.to_dict("records"):
            paper = PAPER_KPIS[(r["style"], r["level"])][k]
            dev.append(r[f"{col}_mean"] / paper - 1.0)
        out[col] = {
            "mean_deviation": round(sum(dev) / len(dev), 3),
            "rows_within_30pct": sum(1 for d in dev if abs(d) <= 0.3),
            "range": [round(min(dev), 3), round(max(dev), 3)],
            "means": [round(float(v), 3) for v in table[f"{col}_mean"]],
        }
    out["spearman"] = agreement(table)["spearman"]
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    result: dict[str, Any] = {"kinematic_floor": kinematic_floor(), "variants": []}
    if not args.json:
        for row in result["kinematic_floor"]:
            print(json.dumps(row), flush=True)
    for name in [v for v in args.variants.split(",") if v]:
        row = measure(name, VARIANTS[name], list(range(1, args.seeds + 1)), args.workers)
        result["variants"].append(row)
        if not args.json:
            print(json.dumps(row), flush=True)
    if args.json:
        print(json.dumps(result))


if __name__ == "__main__":
    main()
