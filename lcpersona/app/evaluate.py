"""System-level evaluation: complete drives of the presets through SUMO traffic on a motorway (the
paper's KPI table), and the random-situation ``stress`` test judged by the safety monitor."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lcpersona.app.outcome import Interrupted, Outcome, folder, names

__all__ = ["EvaluateRequest", "StressRequest", "evaluate", "stress"]


@dataclass(frozen=True)
class EvaluateRequest:
    """Drives of ``table``'s presets (``styles`` x ``levels``, None: all) on ``seeds`` traffic seeds
    from ``seed``, at ``density`` [vehicles/km/lane] on ``net`` (a .net.xml or a shipped name;
    default motorway) from ``start_edge`` to ``end_edge``; ``out`` keeps every drive (a re-run
    resumes) and writes the table and figures."""

    table: str = "paper"
    styles: str | None = None
    levels: str | None = None
    seeds: int = 1
    seed: int = 1
    density: float = 12.0
    net: str | None = None
    start_edge: str | None = None
    end_edge: str | None = None
    vehicle: str = "kinematic"
    workers: int | None = None
    scheduler: str | None = None
    out: str | None = None
    window: str = "motion"
    keep_right_ttc: float | None = None
    reference: bool = False


def _text(result: dict[str, Any], table_md: str, density: float, model: str, out: str | None) -> list[str]:
    sp = result["agreement"]["spearman"]
    tr = result["traffic"]
    lines = [
        f"{result['runs']} drive(s) on {Path(result['route']['net']).name} "
        f"({result['route']['length_m'] / 1000:.2f} km, density {density:g} veh/km/lane, {model}): "
        f"{result['lane_changes']} lane changes, {result['collisions']} collision(s).",
        table_md.rstrip(),
        "Spearman vs the paper's table: " + ", ".join(f"{k} {v}" for k, v in sp.items()),
        f"Traffic: {tr['density_at_start']} veh/km/lane at the start, {tr['density_mean']} on average "
        f"(requested {tr['density_requested']}); {tr['vehicles_dropped']} vehicle(s) dropped, "
        f"{tr['teleports']} teleport(s), {tr['emergency_brakings']} emergency braking(s) (SUMO's log).",
    ]
    if result["reference"]:
        lines.append(f"SUMO's own car on the same seeds: {result['reference']['changes_per_km']} lane changes per km.")
    if out:
        lines.append(f"Outputs in {folder(out)}")
    return lines


def evaluate(req: EvaluateRequest) -> Outcome:
    """The paper's KPI table from complete drives (exit code 1 when drives kept failing)."""
    from lcpersona.evaluation.drive import DriveConfig
    from lcpersona.evaluation.report import summary, summary_table, table_markdown, write_outputs
    from lcpersona.evaluation.table import evaluate_table
    from lcpersona.files import prepare_output_dir
    from lcpersona.params import Level, Style, StyleTable
    from lcpersona.runner import Progress
    from lcpersona.sim.simulation import VehicleModel
    from lcpersona.sim.sumo_net import resolve_network
    from lcpersona.sim.sumo_process import TrafficDemand

    st = StyleTable.load(req.table)
    picked_styles = names(req.styles, Style.parse, tuple(Style))
    picked_levels = names(req.levels, Level.parse, tuple(Level))
    cfg = DriveConfig(
        net=resolve_network(req.net) if req.net else None, start_edge=req.start_edge, end_edge=req.end_edge,
        demand=TrafficDemand(density=req.density), model=VehicleModel.parse(req.vehicle),
        log_dir=Path(req.out) / "sumo-logs" if req.out else None, window=req.window, keep_right_ttc=req.keep_right_ttc,
    )  # fmt: skip
    if req.out:
        prepare_output_dir(req.out, what="evaluation output folder")
    progress = Progress("evaluate", "drive", len(picked_styles) * len(picked_levels) * req.seeds)
    try:
        ev = evaluate_table(
            st, styles=picked_styles, levels=picked_levels, seeds=range(req.seed, req.seed + req.seeds), config=cfg,
            workers=req.workers or os.cpu_count() or 1, executor="dask" if req.scheduler else "local",
            scheduler=req.scheduler, progress=progress, cache_dir=Path(req.out) / "drives" if req.out else None,
            reference=req.reference,
        )  # fmt: skip
    except KeyboardInterrupt:
        kept = (
            f"finished drives are kept in {folder(req.out)}drives; re-run the same command to finish"
            if req.out
            else "nothing was kept (no --out); a drive is deterministic, so re-running gives the same result"
        )
        raise Interrupted(f"{kept}.") from None
    finally:
        progress.close()
    result = write_outputs(ev, req.out) if req.out else summary(ev)
    text = _text(result, table_markdown(summary_table(ev)), req.density, cfg.model.value, req.out)
    if ev.pending:
        warning = f"Warning: {len(ev.pending)} drive(s) kept failing and are missing from the table."
        return Outcome(result, text, [warning], exit_code=1)
    return Outcome(result, text)


@dataclass(frozen=True)
class StressRequest:
    """``n`` random situations from ``seed`` under ``table``'s presets (``styles`` x ``levels``;
    default all styles at L2); ``out`` keeps every run (a re-run resumes) and the failures' YAML."""

    n: int = 100
    seed: int = 1
    table: str = "paper"
    styles: str | None = None
    levels: str | None = None
    workers: int | None = None
    scheduler: str | None = None
    out: str | None = None


def stress(req: StressRequest) -> Outcome:
    """Random highway situations judged by the safety monitor (exit code 1 when runs kept failing)."""
    from lcpersona.files import prepare_output_dir
    from lcpersona.params import Level, Style, StyleTable
    from lcpersona.runner import Progress
    from lcpersona.safety.stress import VIOLATIONS
    from lcpersona.safety.stress import stress as run_stress

    st = StyleTable.load(req.table)
    presets = [
        (s, lv)
        for s in names(req.styles, Style.parse, tuple(Style))
        for lv in names(req.levels, Level.parse, (Level.L2,))
    ]
    if req.out:
        prepare_output_dir(req.out, what="stress output folder")
    progress = Progress("stress", "run", req.n * len(presets))
    try:
        res = run_stress(
            req.n, req.seed, st, presets=presets, workers=req.workers or os.cpu_count() or 1,
            executor="dask" if req.scheduler else "local", scheduler=req.scheduler, out=req.out, progress=progress,
        )  # fmt: skip
    except KeyboardInterrupt:
        kept = (
            f"finished runs are kept in {folder(req.out)}runs; re-run the same command to finish"
            if req.out
            else "no --out"
        )
        raise Interrupted(f"{kept}.") from None
    finally:
        progress.close()
    result = res.as_dict()
    counts = ", ".join(f"{v} {result['violations'][v]}" for v in VIOLATIONS)
    text = [f"{result['scenarios']} situations x {len(presets)} presets = {result['runs']} runs: {counts}."]
    text += [
        f"  {f['situation']} {f['style']} {f['level']}: {f['first_violation'] or 'follower braking'}"
        for f in result["failures"][:20]
    ]
    if res.pending:
        return Outcome(result, text, [f"Warning: {len(res.pending)} run(s) kept failing and are missing."], exit_code=1)
    return Outcome(result, text)
