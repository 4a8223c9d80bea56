"""Sweep benchmark: samples per second with 1 and 2 worker processes on the same design, and the
parallel efficiency (speed-up / workers). Both runs in one process, one after the other.

    python benchmarks/sweep.py [--n 24] [--json]
"""

from __future__ import annotations

import argparse
import json
import tempfile

from lcpersona.dataset.design import space_filling
from lcpersona.dataset.sweep import run_design
from lcpersona.runner import Progress


def run(n: int) -> dict[str, float]:
    design = space_filling(n, seed=11)
    rates = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out, Progress(f"sweep ({workers} worker(s))", "sample") as progress:
            # one run per sample
            stats = run_design(design, out, workers=workers, scenarios=("three_vehicle",), progress=progress)
        rates[workers] = n / stats.wall_s
    speedup = rates[2] / rates[1]
    return {
        "samples_per_s_1": round(rates[1], 3),
        "samples_per_s_2": round(rates[2], 3),
        "speedup_2_vs_1": round(speedup, 3),
        "parallel_efficiency": round(speedup / 2, 3),
        "n": n,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--n", type=int, default=24)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = run(args.n)
    print(json.dumps(res) if args.json else "\n".join(f"{k:>22}: {v}" for k, v in res.items()))


if __name__ == "__main__":
    main()
