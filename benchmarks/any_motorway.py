"""The evaluation off its home ground: all 9 presets of a style table on every shipped network and on
seeded random motorways (``tests/evaluation/random_motorway.py``, written apart from lcpersona's
builder and not tuned on), at one or more densities. Per network and density it prints what the
issue asks of any motorway: drives completed, collisions, off-road, loss of control, the fewest lane
changes in a drive, the longest standstill, the worst follower braking (R157's limit is 3 m/s^2),
the realised density against the request, dropped vehicles, emergency brakings, and the decider's
lane changes per km beside SUMO's own car's on the same seeds.

With ``--entry`` every route starts on the network's first on-ramp that runs into an acceleration
lane instead (the ego merges from it; networks without one are skipped and listed), and each row
also gives the merges: how many drives merged, the latest merge start [s] and the hardest braking
of the follower in the target lane over the merges. A network on which a drive stalls gets a row with
the error (`error`) and the others go on.

    python benchmarks/any_motorway.py [--random 0,1,2,3,4] [--density 12] [--seeds 1] [--workers 2] [--entry] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lcpersona.errors import NetworkError, TrafficError
from lcpersona.evaluation.drive import DriveConfig
from lcpersona.evaluation.report import summary
from lcpersona.evaluation.table import evaluate_table
from lcpersona.params import PAPER_TABLE
from lcpersona.runner import Progress
from lcpersona.sim.sumo_net import load_route, netconvert_binary, shipped_networks
from lcpersona.sim.sumo_process import TrafficDemand
from tests.evaluation.random_motorway import random_motorway


def measure(name: str, cfg: DriveConfig, seeds: list[int], workers: int) -> dict[str, Any]:
    t0 = time.perf_counter()
    with Progress(f"{name} at {cfg.demand.density:g} veh/km/lane", "drive") as progress:
        ev = evaluate_table(PAPER_TABLE, seeds=seeds, config=cfg, workers=workers, reference=True, progress=progress)
    res = summary(ev)
    runs = ev.runs
    tr = res["traffic"]
    return {
        "network": name,
        "density": cfg.demand.density,
        "route_km": round(ev.route.length / 1000.0, 2),
        "lanes": ev.route.road.n_lanes,
        "drives": len(runs),
        "failed": len(ev.pending),
        "reached_end": int(runs["reached_end"].sum()),
        "collisions": int(runs["collisions"].sum()),
        "offroad": int(runs["offroad"].sum()),
        "loss_of_control": int(runs["loss_of_control"].sum()),
        "r79_violations": int(runs["r79_violations"].sum()),
        "fewest_changes": int(runs["n_lane_changes"].min()),
        "changes_given_up": int(runs["aborts"].sum()),
        "drives_under_3_changes": int((runs["n_lane_changes"] < 3).sum()),
        "longest_standstill_s": round(float(runs["longest_standstill"].max()), 1),
        "worst_follower_braking": round(max(r["max_follower_decel"] for r in res["rows"]), 2),
        "follower_decel_over_3": res["follower_decel_over_3"],
        "density_at_start": tr["density_at_start"],
        "density_mean": tr["density_mean"],
        "vehicles_dropped": tr["vehicles_dropped"],
        "teleports": tr["teleports"],
        "emergency_brakings": tr["emergency_brakings"],
        "changes_per_km": round(len(ev.events) / (float(runs["distance"].sum()) / 1000.0), 3),
        "sumo_changes_per_km": res["reference"]["changes_per_km"] if res["reference"] else None,
        "spearman": res["agreement"]["spearman"],
        "wall_s": round(time.perf_counter() - t0, 1),
        **(_merges(ev.events, len(runs)) if ev.route.road.entry_end is not None else {}),
    }


def _merges(events: Any, drives: int) -> dict[str, Any]:
    """The merges of an entering route's drives: the lane changes out of the acceleration lane."""
    merges = events[events["from_lane"] == -1]
    return {
        "merged": f"{len(merges.groupby(['style', 'level', 'seed']))}/{drives}",
        "latest_merge_s": round(float(merges["t_start"].max()), 2) if len(merges) else None,
        "merge_follower_braking": round(float(merges["follower_decel"].max()), 2) if len(merges) else None,
    }


def entry_edge(net: Path, end: str | None) -> str | None:
    """The on-ramp of ``net`` from which a route to ``end`` (None: the end of its longest path)
    enters by an acceleration lane and is longest (the first on-ramp); None when it has none."""
    import sumolib

    target = end or load_route(net).edges[-1]
    best: tuple[float, str] | None = None
    for edge in sumolib.net.readNet(str(net)).getEdges():
        if edge.getIncoming() or not edge.getOutgoing():
            continue  # not a road's first edge
        with contextlib.suppress(NetworkError):
            road = load_route(net, edge.getID(), target).road
            if road.entry_end is not None and (best is None or road.length > best[0]):
                best = (road.length, str(edge.getID()))
    return best[1] if best is not None else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", default="0,1,2,3,4", help="random motorway seeds ('' for none)")
    ap.add_argument("--density", default="12", help="comma-separated densities [veh/km/lane]")
    ap.add_argument("--seeds", type=int, default=1, help="traffic seeds per preset")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--shipped", default="motorway,three_lane,lane_drop")
    ap.add_argument("--entry", action="store_true", help="start every route on an on-ramp (see above)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    nets: list[tuple[str, Path, str | None, str | None]] = [
        (n, shipped_networks()[n], None, None) for n in args.shipped.split(",") if n
    ]
    tmp = Path(tempfile.mkdtemp(prefix="lcpersona-random-nets-"))
    for seed in [int(s) for s in args.random.split(",") if s]:
        net, start, end = random_motorway(seed, tmp / f"seed{seed}", netconvert_binary())
        nets.append((f"random{seed}", net, start, end))
    if args.entry:
        entering = [
            (name, net, entry_edge(net, end), end or load_route(net).edges[-1]) for name, net, _start, end in nets
        ]
        skipped = [name for name, _net, start, _end in entering if start is None]
        if skipped:
            print(f"no on-ramp with an acceleration lane, skipped: {', '.join(skipped)}", file=sys.stderr)
        nets = [row for row in entering if row[2] is not None]
    rows = []
    for density in [float(d) for d in args.density.split(",")]:
        for name, net, start, end in nets:
            cfg = DriveConfig(net=net, start_edge=start, end_edge=end, demand=TrafficDemand(density=density))
            try:
                row = measure(name, cfg, list(range(1, args.seeds + 1)), args.workers)
            except TrafficError as exc:  # a drive that stalled: the network's row says so, the others go on
                row = {"network": name, "density": density, "error": str(exc)}
            rows.append(row)
            if not args.json:
                print(json.dumps(row), flush=True)
    if args.json:
        print(json.dumps(rows))


if __name__ == "__main__":
    main()
