"""The calibration of the supervised classifier's confidences.

One temperature T for the probabilities (p_c proportional to p_c^(1/T)) that minimises the
out-of-fold negative log-likelihood of the grouped cross-validation
(:mod:`lcpersona.interpret.model.crossval`); reported with the expected calibration error (ECE, 10
equal-width confidence bins) before and after. The fine-tuned classifier's T comes from
``data/rag/calibration.json``, written by ``benchmarks/rag_cv.py --write-calibration`` from the
tuned grouped CV (5 fine-tunes, minutes) and keyed by the data and the code of the features, the
heads and the tuning; the classifier checks the key.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
from collections.abc import Sequence

import numpy as np

from lcpersona.interpret.retrieval.dataset import Command

__all__ = [
    "UNCALIBRATED",
    "calibrate",
    "calibration_key",
    "expected_calibration_error",
    "load_calibration",
    "shipped_calibration",
    "shipped_temperature",
    "temperature_scale",
]

log = logging.getLogger(__name__)

N_BINS = 10


def temperature_scale(probs: np.ndarray, t: float) -> np.ndarray:
    logp = np.log(np.clip(probs, 1e-12, 1.0)) / t
    logp -= logp.max(axis=1, keepdims=True)
    e = np.exp(logp)
    return np.asarray(e / e.sum(axis=1, keepdims=True))


def calibrate(probs: np.ndarray, labels: np.ndarray) -> float:
    """The temperature that minimises the negative log-likelihood of ``labels`` (column indices)."""
    from scipy.optimize import minimize_scalar

    def nll(log_t: float) -> float:
        p = temperature_scale(probs, float(np.exp(log_t)))
        return float(-np.mean(np.log(np.clip(p[np.arange(len(labels)), labels], 1e-12, 1.0))))

    res = minimize_scalar(nll, bounds=(np.log(0.05), np.log(20.0)), method="bounded")
    return float(np.exp(res.x))


def expected_calibration_error(
    probs: np.ndarray, labels: np.ndarray, bins: int = N_BINS
) -> tuple[float, list[dict[str, float]]]:
    """ECE (the confidence-weighted gap between confidence and accuracy over equal-width bins) and
    the per-bin table (for a reliability diagram)."""
    conf = probs.max(axis=1)
    correct = probs.argmax(axis=1) == labels
    edges = np.linspace(0.0, 1.0, bins + 1)
    table, ece = [], 0.0
    for lo, hi in itertools.pairwise(edges):
        sel = (conf > lo) & (conf <= hi) if lo > 0 else (conf >= lo) & (conf <= hi)
        if not sel.any():
            continue
        acc, mean_conf, share = float(correct[sel].mean()), float(conf[sel].mean()), float(sel.mean())
        ece += share * abs(acc - mean_conf)
        table.append(
            {"low": float(lo), "high": float(hi), "n": int(sel.sum()), "confidence": mean_conf, "accuracy": acc}
        )
    return float(ece), table


#: The source files the calibration's key hashes (room, file): the cues with their negation scopes and
#: stated speeds, the standing request they are read on, and the heads.
CALIBRATION_CODE = (
    ("model", "features.py"), ("rules", "negation.py"), ("rules", "constraints.py"), ("rules", "clauses.py"),
    ("model", "heads.py"),
)  # fmt: skip


def calibration_key(items: Sequence[Command]) -> dict[str, str]:
    """What the fine-tuned classifier's calibration depends on: the RAG commands and labels, the
    code of the cues (with their negation scopes and stated speeds), the heads and the tuning, and the
    heads' settings."""
    from importlib import resources

    from lcpersona.interpret.model.finetune import RECIPE, SETTINGS
    from lcpersona.interpret.model.heads import C_EMBED, C_TFIDF, CUE_WEIGHT, EMBED_WEIGHT
    from lcpersona.interpret.retrieval.dataset import dataset_hash

    code = hashlib.sha256()
    for room, module in CALIBRATION_CODE:
        code.update((resources.files("lcpersona") / "interpret" / room / module).read_bytes())
    code.update(repr((C_EMBED, C_TFIDF, CUE_WEIGHT, EMBED_WEIGHT, RECIPE, sorted(SETTINGS.items()))).encode())
    return {"data": dataset_hash(items), "code": code.hexdigest()[:16]}


def load_calibration() -> dict[str, object] | None:
    """The shipped calibration (``data/rag/calibration.json``), or None."""
    from importlib import resources

    try:
        text = (resources.files("lcpersona") / "data" / "rag" / "calibration.json").read_text(encoding="utf-8")
        cal = json.loads(text)
    except (OSError, ValueError):
        return None
    return cal if isinstance(cal, dict) else None


#: Without a matching calibration: no temperature, and the frozen domain check for every command.
UNCALIBRATED: dict[str, float] = {"temperature": 1.0, "domain_sure": 1.01}


def shipped_calibration(items: Sequence[Command]) -> dict[str, float]:
    """``temperature`` and ``domain_sure`` of the shipped calibration when its key matches
    ``items`` and the code; otherwise :data:`UNCALIBRATED`, with a warning."""
    cal = load_calibration()
    if cal is not None and cal.get("key") == calibration_key(items):
        return {"temperature": float(cal["temperature"]), "domain_sure": float(cal["domain_sure"])}  # type: ignore[arg-type]
    log.warning(
        "no calibration for this training set and code: confidences are uncalibrated "
        "(python benchmarks/rag_cv.py --write-calibration writes one)"
    )
    return dict(UNCALIBRATED)


def shipped_temperature(items: Sequence[Command]) -> float:
    """The fine-tuned classifier's temperature (:func:`shipped_calibration`)."""
    return shipped_calibration(items)["temperature"]
