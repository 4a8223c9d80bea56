"""Accuracy per evaluation set, in the shape of the paper's accuracy table, plus confusion matrices."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from lcpersona.files import atomic_write_text, prepare_output_dir
from lcpersona.interpret.model.classifier import Interpretation
from lcpersona.interpret.model.decision import is_risky_error
from lcpersona.interpret.retrieval.dataset import Command

__all__ = ["STYLES", "EvalRow", "evaluate_set", "format_table", "macro_f1", "write_results"]

STYLES = ("aggressive", "normal", "conservative")


@dataclass(frozen=True, eq=False)
class EvalRow:
    """One (set, backend, mode) cell: accuracy [%], level accuracy [%] where the set gives a level,
    the confusion matrix (rows: true style, columns: predicted), fallbacks and mean latency [ms]."""

    set: str
    backend: str
    mode: str
    n: int
    accuracy: float
    level_accuracy: float
    confusion: pd.DataFrame
    fallbacks: int
    latency_ms: float
    levels: dict[str, float] = field(default_factory=dict)
    uncertain: int = 0
    #: non-aggressive commands answered aggressive (:func:`lcpersona.interpret.model.decision.is_risky_error`)
    risky_errors: int = 0
    #: how many of the set are non-aggressive (the denominator of the risky-error rate)
    non_aggressive: int = 0
    #: accuracy [%] and n per family, where the set's commands carry one
    families: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def risky_rate(self) -> float:
        """Risky errors as a share of the non-aggressive commands [%]."""
        return 100.0 * self.risky_errors / self.non_aggressive if self.non_aggressive else float("nan")


def evaluate_set(
    name: str,
    items: Sequence[Command],
    classify: Callable[[list[str]], list[Interpretation]],
    *,
    backend: str,
    mode: str,
) -> EvalRow:
    t0 = time.perf_counter()
    res = classify([c.text for c in items])
    wall = (time.perf_counter() - t0) * 1e3 / max(len(items), 1)
    truth = [c.style for c in items]
    pred = [r.style for r in res]
    counts = np.zeros((3, 3), dtype=int)
    for t, p in zip(truth, pred, strict=True):
        counts[STYLES.index(t), STYLES.index(p)] += 1
    conf = pd.DataFrame(counts, index=pd.Index(STYLES, name="true"), columns=pd.Index(STYLES, name="predicted"))
    with_level = [(c, r) for c, r in zip(items, res, strict=True) if c.level]
    lvl = 100.0 * float(np.mean([r.level == c.level for c, r in with_level])) if with_level else float("nan")
    truth_l = [c.level for c, _ in with_level]
    families: dict[str, dict[str, float]] = {}
    for fam in sorted({c.family for c in items if c.family}):
        hit = [t == p for c, t, p in zip(items, truth, pred, strict=True) if c.family == fam]
        families[fam] = {"n": len(hit), "accuracy": 100.0 * float(np.mean(hit))}
    levels = {
        "n": len(with_level),
        "accuracy": lvl,
        "macro_f1": macro_f1(truth_l, [r.level for _, r in with_level]),
        "always_L2_accuracy": 100.0 * float(np.mean([t == "L2" for t in truth_l])) if truth_l else float("nan"),
        "always_L2_macro_f1": macro_f1(truth_l, ["L2"] * len(truth_l)),
    }
    return EvalRow(
        set=name, backend=backend, mode=mode, n=len(items),
        accuracy=100.0 * float(np.mean([t == p for t, p in zip(truth, pred, strict=True)])),
        level_accuracy=lvl, confusion=conf, fallbacks=sum(1 for r in res if r.fallback_from), latency_ms=wall,
        levels=levels, uncertain=sum(1 for r in res if getattr(r, "uncertain", False)),
        risky_errors=sum(is_risky_error(t, p) for t, p in zip(truth, pred, strict=True)),
        non_aggressive=sum(t != "aggressive" for t in truth), families=families,
    )  # fmt: skip


def macro_f1(truth: Sequence[str], pred: Sequence[str], labels: Sequence[str] = ("L1", "L2", "L3")) -> float:
    """Macro-averaged F1 over ``labels`` (a label absent from both truth and prediction scores 0)."""
    if not truth:
        return float("nan")
    scores = []
    for lab in labels:
        tp = sum(t == lab and p == lab for t, p in zip(truth, pred, strict=True))
        fp = sum(t != lab and p == lab for t, p in zip(truth, pred, strict=True))
        fn = sum(t == lab and p != lab for t, p in zip(truth, pred, strict=True))
        scores.append(0.0 if tp == 0 else 2 * tp / (2 * tp + fp + fn))
    return float(np.mean(scores))


def format_table(rows: Sequence[EvalRow]) -> str:
    """The paper's layout for LLM backends (Set | Backend | Zero-shot | RAG | Gain), and the
    embedded backend's own rows apart (Set | Zero-shot | Retrieval | Supervised): its supervised
    classifier is not the paper's RAG experiment."""
    cells: dict[tuple[str, str], dict[str, float]] = {}
    risky: dict[tuple[str, str], str] = {}
    for r in rows:
        cells.setdefault((r.set, r.backend), {})[r.mode] = r.accuracy
        if r.mode in ("supervised", "rag") or (r.set, r.backend) not in risky:
            risky[(r.set, r.backend)] = f"{r.risky_errors}/{r.non_aggressive} ({r.risky_rate:.1f}%)"

    def pct(v: float | None) -> str:
        return f"{v:.1f}%" if v is not None else "-"

    lines: list[str] = []
    llm = {k: m for k, m in cells.items() if k[1] != "embedded"}
    if llm:
        lines.append(f"{'Set':<12} {'Backend':<44} {'Zero-shot':>9} {'RAG':>7} {'Gain':>6}  risky errors")
        for (s, b), m in llm.items():
            zs, rag = m.get("zero-shot"), m.get("rag")
            gain = f"{rag - zs:+.1f}" if zs is not None and rag is not None else ""
            lines.append(f"{s:<12} {b[:44]:<44} {pct(zs):>9} {pct(rag):>7} {gain:>6}  {risky[(s, b)]}")
    emb = {k: m for k, m in cells.items() if k[1] == "embedded"}
    if emb:
        if lines:
            lines.append("")
        lines.append(f"{'Set':<12} {'embedded: zero-shot':>19} {'retrieval vote':>15} {'supervised':>11}  risky errors")
        for (s, b), m in emb.items():
            lines.append(
                f"{s:<12} {pct(m.get('zero-shot')):>19} {pct(m.get('retrieval')):>15} {pct(m.get('supervised')):>11}"
                f"  {risky[(s, b)]}"
            )
    fams = [r for r in rows if r.families]
    if fams:
        lines.append("")
        for r in fams:
            per = ", ".join(f"{k} {v['accuracy']:.1f}% ({v['n']:.0f})" for k, v in r.families.items())
            lines.append(f"{r.set} {r.mode} by family: {per}")
    return "\n".join(lines)


def write_results(rows: Sequence[EvalRow], out: str | Path) -> Path:
    """eval.csv (one row per cell) and confusion_<set>_<mode>_<n>.csv per cell."""
    d = prepare_output_dir(out, what="evaluation output folder")
    table = pd.DataFrame(
        [
            {
                "set": r.set,
                "backend": r.backend,
                "mode": r.mode,
                "n": r.n,
                "accuracy": round(r.accuracy, 2),
                "level_accuracy": round(r.level_accuracy, 2),
                "level_macro_f1": round(r.levels.get("macro_f1", float("nan")), 3),
                "always_L2_accuracy": round(r.levels.get("always_L2_accuracy", float("nan")), 2),
                "always_L2_macro_f1": round(r.levels.get("always_L2_macro_f1", float("nan")), 3),
                "uncertain": r.uncertain,
                "risky_errors": r.risky_errors,
                "risky_rate": round(r.risky_rate, 2),
                "families": "; ".join(f"{k} {v['accuracy']:.1f}% of {v['n']:.0f}" for k, v in r.families.items()),
                "fallbacks": r.fallbacks,
                "latency_ms": round(r.latency_ms, 2),
            }
            for r in rows
        ]
    )
    for i, r in enumerate(rows):
        atomic_write_text(d / f"confusion_{r.set}_{r.mode}_{i}.csv", r.confusion.to_csv())
    atomic_write_text(d / "eval.csv", table.to_csv(index=False))
    return d / "eval.csv"
