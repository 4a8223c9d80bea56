"""Cross-validation of the supervised classifier on the RAG set itself: grouped 5-fold (near-
paraphrases, cosine >= 0.8, never split; the headline figure) with per-class recall, the
calibration temperature and the expected calibration error before and after, for the shipped
classifier (MiniLM fine-tuned per fold, on the fold's training part only) and, side by side, the
same heads over the frozen MiniLM.

    python benchmarks/rag_cv.py [--json] [--out DIR] [--write-calibration]

``--out DIR`` writes the reliability diagram ``reliability.png``; ``--write-calibration`` writes
the tuned run's temperature and figures to ``lcpersona/data/rag/calibration.json``, which the
classifier reads (its key: the RAG data and the code of the cues, heads and tuning). The five
fine-tunes take a few minutes on two cores the first time; they are cached afterwards.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from lcpersona.files import atomic_write_text
from lcpersona.interpret.model.calibration import calibration_key
from lcpersona.interpret.model.crossval import grouped_cv
from lcpersona.interpret.retrieval.dataset import load_rag_dataset
from lcpersona.interpret.retrieval.embedder import default_embedder

CALIBRATION = Path(__file__).resolve().parents[1] / "lcpersona" / "data" / "rag" / "calibration.json"


def run(folds: int = 5, seed: int = 0, out: str | None = None) -> dict[str, Any]:
    items = load_rag_dataset()
    embedder = default_embedder()
    vectors = embedder.encode([c.text for c in items])
    t0 = time.perf_counter()
    frozen = grouped_cv(items, vectors, folds=folds, random_state=seed)
    t1 = time.perf_counter()
    tuned = grouped_cv(items, vectors, folds=folds, random_state=seed, tune=True,
                       progress=lambda msg: print(msg, file=sys.stderr, flush=True))  # fmt: skip
    t2 = time.perf_counter()
    res: dict[str, Any] = {"tuned": tuned.summary(), "frozen": frozen.summary()}
    res["tuned"]["seconds"] = round(t2 - t1, 1)
    res["frozen"]["seconds"] = round(t1 - t0, 1)
    res["gain_points"] = round(res["tuned"]["grouped_cv_accuracy"] - res["frozen"]["grouped_cv_accuracy"], 1)
    res["embedder"] = embedder.id
    res["key"] = calibration_key(items)
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        res["reliability_diagram"] = str(tuned.plot(Path(out) / "reliability.png"))
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", help="write the reliability diagram (reliability.png) here")
    ap.add_argument("--write-calibration", action="store_true", help=f"write {CALIBRATION.name} for the classifier")
    args = ap.parse_args()
    res = run(out=args.out)
    if args.write_calibration:
        # domain_sure: a command at least as close to the RAG set, in the tuned space, as half the held-out
        # RAG commands are to their training folds needs no check by the frozen model (docs/interpretation.md)
        cal = {"key": res["key"], "temperature": res["tuned"]["temperature"],
               "domain_sure": res["tuned"]["nearest_median"], "grouped_cv": res["tuned"],
               "frozen_grouped_cv": res["frozen"]}  # fmt: skip
        atomic_write_text(CALIBRATION, json.dumps(cal, indent=1) + "\n")
    if args.json:
        print(json.dumps(res))
        return
    for name in ("tuned", "frozen"):
        s = res[name]
        print(f"{name:>7}: grouped CV {s['grouped_cv_accuracy']} %, recall {s['recall']}, T {s['temperature']}, "
              f"ECE {s['ece_before']} -> {s['ece_after']} ({s['seconds']} s)")  # fmt: skip
    print(f"   gain: {res['gain_points']} points")


if __name__ == "__main__":
    main()
