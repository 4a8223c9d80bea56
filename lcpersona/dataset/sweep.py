"""Running a design: one closed-loop run per sample, on local worker processes or on Dask
(:class:`lcpersona.runner.TaskRunner`: SIGINT-proof workers, retries, no silent hang).

Every finished sample is written to the :class:`SampleStore` by the parent process as soon as it
arrives (one writer: no duplicates); a re-run with ``resume=True`` skips what is stored. A sample
whose solver was interrupted is retried, never stored as a result.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lcpersona.dataset.design import Design, design_hash
from lcpersona.dataset.store import SampleStore
from lcpersona.errors import SimulationError
from lcpersona.files import prepare_output_dir
from lcpersona.params import PARAM_NAMES, StyleParams
from lcpersona.runner import TaskRunner
from lcpersona.sim.kpi import KPI_NAMES, measure_kpis
from lcpersona.sim.simulation import SimConfig, VehicleModel, simulate
from lcpersona.sim.suite import SUITE

__all__ = ["SweepStats", "run_design", "run_sample", "sample_seed"]


def sample_seed(seed: int, index: int) -> int:
    """The seed of sample ``index`` in a sweep seeded ``seed`` (for stochastic scenarios)."""
    return (seed * 1_000_003 + index * 7_919) % (2**31 - 1)


Payload = tuple[int, dict[str, float], int, str, tuple[str, ...]]


def run_sample(payload: Payload) -> dict[str, Any]:
    """Run one sample (id, parameters, seed, vehicle model, scenarios) on every scenario and return
    its stored row: the clustering features are the means over the scenarios of each run's mean
    KPIs; ``per_scenario`` keeps every scenario's own (JSON). A sample is valid when it is valid on
    every scenario. Top-level so worker processes and Dask can import it."""
    from lcpersona import __version__
    from lcpersona.sim.scenario import load_scenario

    idx, values, seed, model, scenarios = payload
    t0 = time.perf_counter()
    params = StyleParams(**values)
    config = SimConfig(model=VehicleModel.parse(model))
    row: dict[str, Any] = {"id": idx, **values, "seed": seed, "version": __version__}
    per: dict[str, dict[str, Any]] = {}
    reasons: list[str] = []
    n_changes = 0
    for name in scenarios:
        try:
            report = measure_kpis(simulate(params, load_scenario(name), config))
        except SimulationError as exc:  # the run could not start: an invalid sample
            reasons.append(f"{name}: planning failure ({exc})")
            per[name] = {"valid": False}
            continue
        n_changes += len(report.events)
        if not report.valid:
            reasons.append(f"{name}: {report.invalid_reason}" if len(scenarios) > 1 else report.invalid_reason)
        per[name] = {"valid": report.valid, "n_lane_changes": len(report.events)}
        for k in KPI_NAMES:
            v = report.summary[f"{k}_mean"]
            per[name][k] = None if (isinstance(v, float) and math.isnan(v)) else v
    row["valid"] = int(not reasons)
    row["reason"] = reasons[0] if reasons else ""
    row["n_lane_changes"] = n_changes
    for k in KPI_NAMES:
        vals = [p[k] for p in per.values() if p.get(k) is not None]
        row[k] = float(sum(vals) / len(vals)) if len(vals) == len(scenarios) else None
    row["per_scenario"] = json.dumps(per) if len(scenarios) > 1 else None
    row["wall_s"] = time.perf_counter() - t0
    return row


@dataclass(frozen=True)
class SweepStats:
    """What a run did: ``pending`` samples kept failing transiently and are not stored (a
    ``--resume`` runs them again)."""

    total: int
    computed: int
    skipped: int
    wall_s: float
    pending: int = 0
    retried: int = 0


def _payloads(design: Design, todo: list[int], model: str, scenarios: tuple[str, ...]) -> list[Payload]:
    return [
        (i, {n: design.samples[i][n] for n in PARAM_NAMES}, sample_seed(design.seed, i), model, scenarios) for i in todo
    ]


def run_design(
    design: Design,
    out: str | Path,
    *,
    workers: int | None = None,
    executor: str = "local",
    scheduler: str | None = None,
    resume: bool = False,
    progress: Callable[[int, int], None] | None = None,
    stall_timeout: float = 600.0,
    vehicle: str = "kinematic",
    scenarios: tuple[str, ...] | None = None,
) -> SweepStats:
    """Run every sample of ``design`` not yet in ``out/samples.sqlite``.

    Args:
        workers: worker processes (default: all cores).
        executor: ``"local"`` (process pool) or ``"dask"`` (``scheduler`` address, or a local
            Dask cluster of ``workers`` processes when none is given).
        resume: finish a sweep that the store already holds part of.
        progress: called with (done, total) after every stored sample.
        stall_timeout: give up when no sample finishes for this long [s].
        vehicle: the vehicle model every sample runs with (``kinematic`` or ``dynamic``); part of
            what the store holds, so a resume with another model is refused.
        scenarios: the scenarios every sample runs on (default: the suite,
            :data:`lcpersona.sim.suite.SUITE`; ``("three_vehicle",)`` is the paper's scenario alone).
    """
    from lcpersona import __version__

    n_workers = workers or os.cpu_count() or 1
    model = VehicleModel.parse(vehicle).value
    names = tuple(scenarios) if scenarios is not None else SUITE
    runner: TaskRunner[Payload, dict[str, Any]] = TaskRunner(
        run_sample, workers=n_workers, executor=executor, scheduler=scheduler, stall_timeout=stall_timeout
    )
    t0 = time.perf_counter()
    prepare_output_dir(out, what="sweep output folder")
    store_path = Path(out) / "samples.sqlite"
    fresh = not store_path.exists()
    store = SampleStore(store_path)
    finished = False
    try:
        store.claim(
            {"design_hash": design_hash(design, vehicle=model, scenarios=names), "vehicle": model,
             "scenarios": list(names), "kind": design.kind,
             "seed": design.seed, "n": len(design), "description": design.description, "version": __version__},
            resume=resume,
        )  # fmt: skip
        done = store.done_ids()
        todo = [i for i in range(len(design)) if i not in done]
        payloads = _payloads(design, todo, model, names)
        n_done = len(design) - len(todo)
        if progress:
            progress(n_done, len(design))
        for _, row in runner.run(payloads):
            store.add(row)
            n_done += 1
            if progress:
                progress(n_done, len(design))
        finished = True
    finally:
        # a sweep that failed before storing anything (an unreachable scheduler) leaves no store
        # behind; one that holds samples, or that another sweep owns, is never touched
        discard = not finished and fresh and store.claimed and store.count() == 0
        store.close()
        if discard:
            store.remove_files()
    pending = len(runner.outcome.pending)
    return SweepStats(
        total=len(design), computed=len(todo) - pending, skipped=len(design) - len(todo),
        wall_s=time.perf_counter() - t0, pending=pending, retried=runner.outcome.retried,
    )  # fmt: skip
