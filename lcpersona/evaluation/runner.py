"""Many drives: every (preset, seed) of a style table, on the shared task runner
(:class:`lcpersona.runners.TaskRunner`: local processes or Dask). libsumo runs one simulation per
process at a time, so every worker process drives one drive after another; ``workers=1`` drives
in this process."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from lcpersona.errors import SimulationError
from lcpersona.evaluation.drive import DriveConfig, drive
from lcpersona.params import Level, Style, StyleParams, StyleTable
from lcpersona.runners import TaskRunner
from lcpersona.sim.sumo_net import Route

__all__ = ["Evaluation", "evaluate_table", "run_drive"]

Payload = tuple[str, str, dict[str, float], int, DriveConfig]


def run_drive(payload: Payload) -> dict[str, Any]:
    """One drive in a worker: (style, level, params, seed, config) -> events, run, path."""
    style, level, values, seed, cfg = payload
    res = drive(StyleParams(**values), seed, cfg)
    keys = {"style": style, "level": level, "seed": seed}
    return {
        "events": [{**keys, **e} for e in res.events],
        "run": {**keys, **res.run},
        "path": res.path.astype(np.float32),
    }


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Every drive's events and run summary (pandas), the ego paths by (style, level, seed), the
    route, and the drives that kept failing (payload index -> error)."""

    events: pd.DataFrame
    runs: pd.DataFrame
    paths: dict[tuple[str, str, int], np.ndarray]
    route: Route
    config: DriveConfig
    pending: dict[int, str] = field(default_factory=dict)


EVENT_COLUMNS = ("style", "level", "seed", "event", "t_start", "t_end", "from_lane", "to_lane", "T_lc", "max_abs_ax",
                 "E_ax", "max_abs_ay", "E_ay", "max_abs_dsw", "E_dsw", "max_abs_r", "E_r", "max_abs_ay_lc", "E_ay_lc",
                 "s_start", "x", "y",
                 "min_ttc", "min_thw", "follower_decel")  # fmt: skip


def evaluate_table(
    table: StyleTable,
    *,
    styles: Sequence[Style] = tuple(Style),
    levels: Sequence[Level] = tuple(Level),
    seeds: Sequence[int] = (1,),
    config: DriveConfig | None = None,
    workers: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    stall_timeout: float = 1800.0,
    progress: Callable[[int, int], None] | None = None,
) -> Evaluation:
    """Drive every (style, level) of ``table`` once per seed."""
    cfg = config or DriveConfig()
    route = cfg.route()  # checks the network and the edges once, here, before any worker starts
    payloads: list[Payload] = [
        (s.value, lv.value, table[s, lv].to_dict(), int(seed), cfg) for s in styles for lv in levels for seed in seeds
    ]
    if not payloads:
        raise SimulationError("Nothing to evaluate: give at least one style, one level and one seed.")
    runner: TaskRunner[Payload, dict[str, Any]] = TaskRunner(
        run_drive, workers=min(workers, len(payloads)), executor=executor, scheduler=scheduler,
        stall_timeout=stall_timeout,
    )  # fmt: skip
    events: list[dict[str, Any]] = []
    runs: list[dict[str, Any]] = []
    paths: dict[tuple[str, str, int], np.ndarray] = {}
    if progress:
        progress(0, len(payloads))
    for n, (_, out) in enumerate(runner.run(payloads), start=1):
        events += out["events"]
        runs.append(out["run"])
        r = out["run"]
        paths[(r["style"], r["level"], r["seed"])] = out["path"]
        if progress:
            progress(n, len(payloads))
    ev = _sorted(pd.DataFrame(events, columns=list(EVENT_COLUMNS)), ["style", "level", "seed", "event"])
    rn = _sorted(pd.DataFrame(runs), ["style", "level", "seed"])
    return Evaluation(ev, rn, paths, route, cfg, dict(runner.outcome.pending))


_STYLE_RANK = {s.value: i for i, s in enumerate(Style)}
_LEVEL_RANK = {lv.value: i for i, lv in enumerate(Level)}


def _sorted(frame: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    """Rows in table order: styles aggressive -> conservative, levels L1 -> L3, then seeds, events."""
    if frame.empty:
        return frame

    def key(col: pd.Series) -> pd.Series:
        if col.name == "style":
            return col.map(_STYLE_RANK)
        if col.name == "level":
            return col.map(_LEVEL_RANK)
        return col

    return frame.sort_values(by=by, key=key).reset_index(drop=True)
