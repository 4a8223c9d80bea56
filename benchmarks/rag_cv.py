"""Cross-validation of the supervised classifier on the RAG set itself: grouped 5-fold (near-
paraphrases, cosine >= 0.8, never split; the headline figure) with per-class recall, the
calibration temperature and the expected calibration error before and after, and the earlier
stratified 5-fold figure beside it.

    python benchmarks/rag_cv.py [--json] [--out DIR]    # DIR/reliability.png: the reliability diagram
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.rag.classifier import EmbeddedClassifier
from lcpersona.rag.crossval import grouped_cv
from lcpersona.rag.dataset import load_rag_dataset
from lcpersona.rag.embedder import default_embedder


def run(folds: int = 5, seed: int = 0, out: str | None = None) -> dict[str, Any]:
    from sklearn.model_selection import StratifiedKFold

    items = load_rag_dataset()
    y = np.array([c.style for c in items])
    embedder = default_embedder()
    vectors = embedder.encode([c.text for c in items])
    scores = []  # the earlier figure, for comparison: stratified folds split near-paraphrases
    for train, test in StratifiedKFold(folds, shuffle=True, random_state=seed).split(vectors, y):
        with tempfile.TemporaryDirectory() as d:
            clf = EmbeddedClassifier([items[i] for i in train], embedder=embedder, cache_dir=d)
        texts = [items[i].text for i in test]
        probs = clf.probabilities(texts, vectors[test])
        pred = np.array(clf.classes)[probs.argmax(axis=1)]
        scores.append(float(np.mean(pred == y[test])))
    cv = grouped_cv(items, vectors, folds=folds, random_state=seed)
    res = cv.summary()
    res["stratified_cv_accuracy"] = round(100 * float(np.mean(scores)), 1)
    res["embedder"] = embedder.id
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        res["reliability_diagram"] = str(cv.plot(Path(out) / "reliability.png"))
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--out", help="write the reliability diagram (reliability.png) here")
    args = ap.parse_args()
    res = run(out=args.out)
    print(json.dumps(res) if args.json else "\n".join(f"{k:>24}: {v}" for k, v in res.items() if k != "reliability"))


if __name__ == "__main__":
    main()
