"""System-level evaluation benchmark, measured side by side in one run:

1. one drive of the default motorway route (8.4 km, density 12, kinematic ego) on one core, for
   three presets (aggressive L1, normal L2, conservative L3): wall seconds and the ratios to the
   15 s budget (``drive_vs_target`` <= 1 meets it) and to the 8 s goal of the any-motorway issue
   (``drive_vs_goal``); each drive also without Apollo's path reuse, side by side
   (``reuse_speedup``: without / with, the same drive);
2. ``evaluate --seeds 3`` for all 9 presets on 2 worker processes: wall seconds, the ratio to the
   10 min target (``evaluate27_vs_target``), and the speed-up over the same drives' summed
   one-process wall times (``parallel_speedup``, 2 = ideal on 2 cores).

    python benchmarks/evaluate.py [--skip-full] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from lcpersona.evaluation.drive import DriveConfig, drive
from lcpersona.evaluation.table import evaluate_table
from lcpersona.params import PAPER_TABLE, Level, Style
from lcpersona.runner import Progress

DRIVE_TARGET_S = 15.0
DRIVE_GOAL_S = 8.0
FULL_TARGET_S = 600.0


def run(skip_full: bool) -> dict[str, object]:
    out: dict[str, object] = {}
    walls, without = {}, {}
    keys = (("aggressive", "L1"), ("normal", "L2"), ("conservative", "L3"))
    with Progress("one drive per preset, without and with path reuse", "drive", 2 * len(keys)) as progress:
        progress(0, 2 * len(keys))
        n = 0
        for key in keys:
            name = f"{key[0]}_{key[1]}"
            for reuse, into in ((False, without), (True, walls)):
                t0 = time.perf_counter()
                res = drive(PAPER_TABLE[key], 1, DriveConfig(reuse_path=reuse))
                into[name] = round(time.perf_counter() - t0, 2)
                assert res.run["reached_end"]
                n += 1
                progress(n, 2 * len(keys))
    worst = max(walls.values())
    out["drive_s"] = walls
    out["drive_s_without_reuse"] = without
    out["reuse_speedup"] = {k: round(without[k] / walls[k], 2) for k in walls}
    out["drive_s_max"] = worst
    out["drive_vs_target"] = round(worst / DRIVE_TARGET_S, 3)
    out["drive_vs_goal"] = round(worst / DRIVE_GOAL_S, 3)
    if not skip_full:
        t0 = time.perf_counter()
        with Progress("evaluate --seeds 3", "drive") as progress:
            ev = evaluate_table(
                PAPER_TABLE, styles=tuple(Style), levels=tuple(Level), seeds=(1, 2, 3), workers=2, progress=progress
            )
        wall = time.perf_counter() - t0
        out["evaluate27_s"] = round(wall, 1)
        out["evaluate27_vs_target"] = round(wall / FULL_TARGET_S, 3)
        summed = float(ev.runs["wall_time"].sum())
        out["parallel_speedup"] = round(summed / wall, 2)
        out["drive_s_median_in_pool"] = round(statistics.median(ev.runs["wall_time"]), 2)
        out["collisions"] = int(ev.runs["collisions"].sum())
        out["lane_changes"] = len(ev.events)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--skip-full", action="store_true", help="only the one-core drives")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = run(args.skip_full)
    print(json.dumps(res) if args.json else "\n".join(f"{k:>24}: {v}" for k, v in res.items()))


if __name__ == "__main__":
    main()
