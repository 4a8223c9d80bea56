"""``lcpersona stress``: seeded random highway situations, each driven under several presets and judged
by the safety monitor.

**The situations** (:func:`random_situation`). Situation ``i`` of seed ``S`` is drawn from its own
generator (``numpy.random.default_rng([S, i])``), so it does not depend on how many are drawn and
replays exactly. Each is a scenario file (:mod:`lcpersona.sim.scenario`):

- a straight motorway of 2-4 lanes (3.5 or 3.75 m), a limit of 100, 120 or 130 km/h;
- the ego in a random lane at 60 km/h up to the limit, or (15 %) a slow start at 0-30 km/h;
- 0-12 other vehicles, each one of: a stopped car (scripted, 0 km/h) ahead; a truck at 60-90 km/h; a
  car at 80 km/h up to the limit + 20 km/h; a fast car from behind at the limit up to 160 km/h; a
  cut-in from an adjacent lane into the ego's once it is safe for it (after 0-8 s);
- every moving vehicle is reactive (``driver: reactive``: the ACC car-following model behind whatever
  is ahead of it, the ego included), so the traffic brakes for the ego as drivers do;
- a situation starts safe: every vehicle (the ego included) can avoid the one ahead of it in its lane
  by braking (the ego at 5 m/s^2 after 0.5 s, keeping the planner's standstill gap; the traffic at
  6 m/s^2); a draw that is not is drawn again.

**The runs.** Every situation is driven under each preset (by default one per style, the paper's L2
row) for :data:`DURATION` seconds on the shared task runner, and every run is judged by
:func:`lcpersona.safety.monitor.monitor_run`. A run with a violation writes the scenario file that
replays it (``failures/<situation>_<style>_<level>.yaml``, with the command in its first line).

**Resuming.** With an output folder every finished run is kept there (``runs/<key>.json``, the key
a hash of the situation, the preset and lcpersona's version); a run already there is not driven again.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lcpersona import __version__
from lcpersona.errors import SimulationError
from lcpersona.files import atomic_write_text
from lcpersona.params import Level, Style, StyleParams, StyleTable
from lcpersona.runner import TaskRunner

__all__ = ["DEFAULT_PRESETS", "DURATION", "VIOLATIONS", "StressResult", "random_situation", "run_situation", "stress"]

#: Simulated time of every run [s].
DURATION = 25.0
#: The violation counts reported (the first four must be 0).
VIOLATIONS = ("collision", "offroad", "loss_of_control", "r79_cut_in", "follower_decel_over_3")
KMH = 1 / 3.6
#: The presets driven by default: the L2 row of each style.
DEFAULT_PRESETS: tuple[tuple[Style, Level], ...] = (
    (Style.AGGRESSIVE, Level.L2),
    (Style.NORMAL, Level.L2),
    (Style.CONSERVATIVE, Level.L2),
)
EGO_START = 250.0  # [m] the ego's start station (room behind it for vehicles approaching)
ROAD_LENGTH = 3000.0  # [m]
EGO_BRAKING = 5.0  # [m/s^2] the start-safety check's ego braking (below its 6 m/s^2)
EGO_RESPONSE = 0.5  # [s]
EGO_STANDSTILL_GAP = 10.0  # [m] the planner's gap to a standing vehicle
TRAFFIC_BRAKING = 6.0  # [m/s^2]
KINDS = ("stopped", "truck", "car", "fast", "cut_in")
KIND_WEIGHTS = (0.1, 0.2, 0.45, 0.15, 0.1)

Payload = tuple[str, dict[str, Any], str, str, dict[str, float]]


def _start_safe(rear_v: float, front_v: float, gap: float, *, ego_rear: bool) -> bool:
    """Whether a vehicle at ``rear_v`` can avoid one at ``front_v`` ``gap`` metres ahead (bumper to
    bumper) that keeps its speed."""
    dv = rear_v - front_v
    if ego_rear:
        need = rear_v * EGO_RESPONSE + (dv * dv / (2 * EGO_BRAKING) if dv > 0 else 0.0)
        return gap >= need + (EGO_STANDSTILL_GAP if front_v < 0.5 else 5.0)
    return gap >= (dv * dv / (2 * TRAFFIC_BRAKING) if dv > 0 else 0.0) + 5.0


def random_situation(seed: int, index: int) -> dict[str, Any]:
    """Situation ``index`` of ``seed`` as a scenario mapping (see the module docstring)."""
    rng = np.random.default_rng([seed, index])
    lanes = int(rng.integers(2, 5))
    width = float(rng.choice([3.5, 3.75]))
    limit = float(rng.choice([100.0, 120.0, 130.0]))
    ego_lane = int(rng.integers(0, lanes))
    slow = rng.random() < 0.15
    ego_kmh = float(rng.uniform(0.0, 30.0)) if slow else float(rng.uniform(60.0, limit))
    ego_len, ego_wid = 4.933, 2.11
    placed: list[dict[str, Any]] = [{"lane": ego_lane, "s": EGO_START, "v": ego_kmh * KMH, "length": ego_len,
                                     "width": ego_wid, "ego": True}]  # fmt: skip
    traffic: list[dict[str, Any]] = []
    for k in range(int(rng.integers(0, 13))):
        kind = str(rng.choice(KINDS, p=KIND_WEIGHTS))
        for _ in range(40):
            veh = _draw(rng, kind, lanes, ego_lane, limit)
            if veh is not None and _fits(veh, placed):
                placed.append(veh)
                spec: dict[str, Any] = {"name": f"V{k + 1}_{kind}", "lane": veh["lane"],
                                        "s": round(veh["s"], 2), "speed_kmh": round(veh["v"] / KMH, 2),
                                        "length": round(veh["length"], 2), "width": veh["width"]}  # fmt: skip
                spec["driver"] = "scripted" if kind == "stopped" else "reactive"
                if kind == "cut_in":
                    spec["change_lane"] = ego_lane
                    spec["change_at"] = round(float(rng.uniform(0.0, 8.0)), 2)
                    spec["change_duration"] = round(float(rng.uniform(2.5, 5.0)), 2)
                traffic.append(spec)
                break
    return {
        "name": f"stress {seed}/{index}",
        "road": {"lanes": lanes, "lane_width": width, "length": ROAD_LENGTH},
        "speed_limit_kmh": limit,
        "duration": DURATION,
        "ego": {"lane": ego_lane, "s": EGO_START, "speed_kmh": round(ego_kmh, 2), "cruise_kmh": limit},
        "traffic": traffic,
    }


def _draw(rng: np.random.Generator, kind: str, lanes: int, ego_lane: int, limit: float) -> dict[str, Any] | None:
    lane = int(rng.integers(0, lanes))
    length, width = 4.8, 1.9
    if kind == "stopped":
        v, s = 0.0, EGO_START + float(rng.uniform(40.0, 450.0))
    elif kind == "truck":
        lane = 0 if rng.random() < 0.7 else lane
        v, s = float(rng.uniform(60.0, 90.0)), EGO_START + float(rng.uniform(-150.0, 300.0))
        length, width = float(rng.uniform(12.0, 16.5)), 2.5
    elif kind == "car":
        v, s = float(rng.uniform(80.0, limit + 20.0)), EGO_START + float(rng.uniform(-150.0, 300.0))
    elif kind == "fast":
        v, s = float(rng.uniform(limit, 160.0)), EGO_START - float(rng.uniform(30.0, 240.0))
    else:  # cut_in: from a lane next to the ego's, ahead of it
        side = [ln for ln in (ego_lane - 1, ego_lane + 1) if 0 <= ln < lanes]
        lane = int(rng.choice(side))
        v, s = float(rng.uniform(60.0, 110.0)), EGO_START + float(rng.uniform(10.0, 90.0))
    return {"lane": lane, "s": s, "v": v * KMH, "length": length, "width": width, "ego": False}


def _fits(veh: dict[str, Any], placed: list[dict[str, Any]]) -> bool:
    """No overlap with anyone, and a safe start with the vehicles ahead of and behind it in its lane."""
    for o in placed:
        if o["lane"] != veh["lane"]:
            continue
        gap = abs(o["s"] - veh["s"]) - (o["length"] + veh["length"]) / 2
        if gap < 2.0:
            return False
        rear, front = (o, veh) if o["s"] < veh["s"] else (veh, o)
        if not _start_safe(rear["v"], front["v"], gap, ego_rear=bool(rear["ego"])):
            return False
    return True


def run_situation(payload: Payload) -> dict[str, Any]:
    """Drive one situation under one preset in a worker: (id, mapping, style, level, params) -> record."""
    from lcpersona.safety.monitor import monitor_run
    from lcpersona.sim.scenario import Scenario
    from lcpersona.sim.simulation import SimConfig, simulate

    sid, mapping, style, level, values = payload
    sc = Scenario.from_mapping(mapping, source=f"stress situation {sid}")
    res = simulate(StyleParams(**values), sc, SimConfig())  # what `drive --scenario` replays
    rep = monitor_run(res)
    return {
        "situation": sid,
        "style": style,
        "level": level,
        "collision": int(rep.collision),
        "offroad": int(rep.offroad),
        "loss_of_control": int(rep.loss_of_control),
        "r79_cut_in": rep.r79_violations,
        "follower_decel_over_3": rep.follower_decel_over_3,
        "first_violation": rep.first_violation,
        "min_ttc_s": None if not math.isfinite(rep.min_ttc_s) else round(rep.min_ttc_s, 3),
        "max_follower_decel": round(rep.max_follower_decel, 3),
        "max_jerk": round(rep.max_jerk, 2),
        "plan_failures": res.plan_failures,
        "overrides": res.overrides,
        "aborts": res.aborts,
        "wall_time": round(res.wall_time, 3),
    }


@dataclass(frozen=True, eq=False)
class StressResult:
    """Every run's record, the violation counts, and the failures (record + replay file)."""

    runs: list[dict[str, Any]]
    scenarios: int
    violations: dict[str, int]
    failures: list[dict[str, Any]] = field(default_factory=list)
    pending: dict[int, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        walls = [r["wall_time"] for r in self.runs]
        return {
            "scenarios": self.scenarios,
            "runs": len(self.runs),
            "violations": self.violations,
            "failures": self.failures,
            "pending": len(self.pending),
            "max_follower_decel": max((r["max_follower_decel"] for r in self.runs), default=0.0),
            "plan_failure_runs": sum(1 for r in self.runs if r["plan_failures"]),
            "wall_time_mean_s": round(float(np.mean(walls)), 3) if walls else None,
        }


def _key(mapping: dict[str, Any], values: dict[str, float]) -> str:
    spec = {"scenario": mapping, "params": values, "version": __version__}
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()[:16]


def stress(
    n: int,
    seed: int,
    table: StyleTable,
    *,
    presets: Sequence[tuple[Style, Level]] = DEFAULT_PRESETS,
    workers: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    out: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> StressResult:
    """Draw ``n`` situations of ``seed`` and drive each under every preset of ``table``."""
    if n < 1:
        raise SimulationError(f"The number of situations must be an int in the range [1, inf). Got {n} instead.")
    if not presets:
        raise SimulationError("Nothing to drive: give at least one style and one level.")
    situations = [(f"{seed}-{i}", random_situation(seed, i)) for i in range(n)]
    payloads: list[Payload] = [
        (sid, m, s.value, lv.value, table[s, lv].to_dict()) for sid, m in situations for s, lv in presets
    ]
    folder = Path(out) if out is not None else None
    files: list[Path | None] = [None] * len(payloads)
    if folder is not None:
        (folder / "runs").mkdir(parents=True, exist_ok=True)
        files = [folder / "runs" / f"{p[0]}_{p[2]}_{p[3]}_{_key(p[1], p[4])}.json" for p in payloads]
    records: list[dict[str, Any] | None] = [None] * len(payloads)
    todo: list[int] = []
    for i, f in enumerate(files):
        kept = _read(f) if f is not None else None
        if kept is not None:
            records[i] = kept
        else:
            todo.append(i)
    finished = len(payloads) - len(todo)
    if progress:
        progress(finished, len(payloads))
    runner: TaskRunner[Payload, dict[str, Any]] = TaskRunner(
        run_situation, workers=max(min(workers, len(todo)), 1), executor=executor, scheduler=scheduler
    )
    for k, (j, rec) in enumerate(runner.run([payloads[i] for i in todo]), start=finished + 1):
        i = todo[j]
        records[i] = rec
        f = files[i]
        if f is not None:
            atomic_write_text(f, json.dumps(rec))
        if progress:
            progress(k, len(payloads))
    runs = [r for r in records if r is not None]
    violations = {v: sum(1 for r in runs if r[v]) for v in VIOLATIONS}
    by_id = dict(situations)
    failures = []
    for r in runs:
        if not any(r[v] for v in VIOLATIONS):
            continue
        entry = dict(r)
        if folder is not None:
            path = folder / "failures" / f"{r['situation']}_{r['style']}_{r['level']}.yaml"
            path.parent.mkdir(parents=True, exist_ok=True)
            header = (
                f"# replay: lcpersona drive --scenario {path} --style {r['style']} --level {r['level']} "
                f"--json   ({r['first_violation']})\n"
            )
            atomic_write_text(path, header + yaml.safe_dump(by_id[r["situation"]], sort_keys=False))
            entry["replay"] = str(path)
        failures.append(entry)
    pending = {todo[j]: err for j, err in runner.outcome.pending.items()}
    return StressResult(runs, n, violations, failures, pending)


def _read(path: Path) -> dict[str, Any] | None:
    try:
        out = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return out if isinstance(out, dict) and "situation" in out else None
