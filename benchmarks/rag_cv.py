"""5-fold cross-validation of the embedded classifier on the RAG set itself (stratified, seeded):
the estimate that no evaluation set could have tuned.

    python benchmarks/rag_cv.py [--json]
"""

from __future__ import annotations

import argparse
import json
import tempfile

import numpy as np

from lcpersona.rag.classifier import EmbeddedClassifier
from lcpersona.rag.dataset import load_rag_dataset
from lcpersona.rag.embedder import default_embedder


def run(folds: int = 5, seed: int = 0) -> dict[str, float]:
    from sklearn.model_selection import StratifiedKFold

    items = load_rag_dataset()
    y = np.array([c.style for c in items])
    embedder = default_embedder()
    vectors = embedder.encode([c.text for c in items])
    scores = []
    for train, test in StratifiedKFold(folds, shuffle=True, random_state=seed).split(vectors, y):
        with tempfile.TemporaryDirectory() as d:
            clf = EmbeddedClassifier([items[i] for i in train], embedder=embedder, cache_dir=d)
        texts = [items[i].text for i in test]
        probs = clf.probabilities(texts, vectors[test])
        pred = np.array(clf.classes)[probs.argmax(axis=1)]
        scores.append(float(np.mean(pred == y[test])))
    return {"cv_accuracy": round(100 * float(np.mean(scores)), 1), "folds": folds, "n": len(items)}


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = run()
    print(json.dumps(res) if args.json else "\n".join(f"{k:>12}: {v}" for k, v in res.items()))


if __name__ == "__main__":
    main()
