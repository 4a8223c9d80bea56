"""The interpreter's accuracy on the evaluation sets (zero-shot vs RAG, like the paper's accuracy
table), and the feedback recogniser's on its own sets."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from typing import Any

from lcpersona.app.classify import EMBEDDED_MODES, LLM_MODES, InterpreterSpec, check_mode, interpreter
from lcpersona.app.outcome import Outcome, folder

__all__ = ["AccuracyRequest", "accuracy", "feedback_accuracy"]


@dataclass(frozen=True)
class AccuracyRequest:
    """``modes`` (comma-separated; auto: every mode of the backend) on ``sets`` (comma-separated),
    the first ``limit`` commands of each; eval.csv and confusion matrices into ``out``."""

    modes: str = "auto"
    sets: str = "explicit,mixed,implicit"
    limit: int | None = None
    out: str = "eval-out"
    interpreter: InterpreterSpec = field(default_factory=lambda: InterpreterSpec(timeout=60.0))


def feedback_accuracy(out: str) -> Outcome:
    """The feedback-turn recogniser on its eval and blind sets (feedback_eval.json in ``out``)."""
    from lcpersona.files import atomic_write_text, prepare_output_dir
    from lcpersona.interpret.feedback import FeedbackRecognizer, evaluate_feedback

    d = prepare_output_dir(out, what="evaluation output folder")
    rec = FeedbackRecognizer()
    scores = [evaluate_feedback(rec, name) for name in ("eval", "blind")]
    atomic_write_text(d / "feedback_eval.json", json.dumps(scores, indent=2))
    lines = [f"{'Set':<8} {'n':>3} {'kind':>7} {'req/fb':>7} {'step':>7}  recall per kind"]
    for sc in scores:
        recall = ", ".join(f"{k} {v:.0f}" for k, v in sc["recall"].items())
        lines.append(f"{sc['set']:<8} {sc['n']:>3} {sc['kind_accuracy']:>6.1f}% {sc['request_vs_feedback']:>6.1f}% "
                     f"{sc['step_accuracy']:>6.1f}%  {recall}")  # fmt: skip
    return Outcome({"scores": scores}, lines)


def _row(r: Any) -> dict[str, Any]:
    return {"set": r.set, "backend": r.backend, "mode": r.mode, "n": r.n, "accuracy": round(r.accuracy, 2),
            "level_accuracy": round(r.level_accuracy, 2), "level_macro_f1": round(r.levels["macro_f1"], 3),
            "always_L2_accuracy": round(r.levels["always_L2_accuracy"], 2),
            "always_L2_macro_f1": round(r.levels["always_L2_macro_f1"], 3),
            "uncertain": r.uncertain, "risky_errors": r.risky_errors, "risky_rate": round(r.risky_rate, 2),
            "families": {k: {"n": int(v["n"]), "accuracy": round(v["accuracy"], 2)}
                         for k, v in r.families.items()}}  # fmt: skip


def accuracy(req: AccuracyRequest) -> Outcome:
    """Accuracy, level accuracy and risky errors per mode and set (``data["rows"]``)."""
    from lcpersona.errors import RagError
    from lcpersona.files import prepare_output_dir
    from lcpersona.interpret.accuracy import evaluate_set, format_table, write_results
    from lcpersona.interpret.retrieval.dataset import ALL_SETS, load_eval_set

    spec = req.interpreter
    modes = req.modes
    if modes.strip() == "auto":
        modes = "zero-shot,retrieval,supervised" if spec.backend == "embedded" else "zero-shot,rag"
    mode_list = [m.strip() for m in modes.split(",") if m.strip()]
    set_list = [s.strip() for s in req.sets.split(",") if s.strip()]
    if not mode_list:
        allowed = EMBEDDED_MODES if spec.backend == "embedded" else LLM_MODES
        raise RagError(f"--modes {req.modes!r} names no mode; allowed: {', '.join(allowed)}.")
    mode_list = [check_mode(spec.backend, m) for m in mode_list]
    if not set_list:
        raise RagError(f"--sets {req.sets!r} names no set; allowed: {', '.join(ALL_SETS)}.")
    prepare_output_dir(req.out, what="evaluation output folder")
    rows = []
    for mode in mode_list:
        with interpreter(replace(spec, mode=mode, k=3, fallback=False)) as clf:
            for s in set_list:
                items = load_eval_set(s)[: req.limit]
                rows.append(evaluate_set(s, items, clf.classify_batch, backend=spec.name, mode=mode))
    path = write_results(rows, req.out)
    text = [format_table(rows), f"written: {path} and confusion matrices in {folder(req.out)}"]
    return Outcome({"rows": [_row(r) for r in rows]}, text)
