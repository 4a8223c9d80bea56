"""Grouped cross-validation of the supervised classifier on the RAG set.

- **Groups.** Near-paraphrases must never sit on both sides of a split: RAG commands whose MiniLM
  cosine is >= ``GROUP_COSINE`` (0.8) are joined, and each connected component is one group.
  Groups go to folds largest first, each to the fold with the fewest commands (so folds stay
  even), deterministically.
- **Per fold**: the heads are fitted on the other folds and predict the held-out commands, so every
  command gets one out-of-fold probability vector.
- **Fine-tuning** (``tune=True``): each fold fine-tunes MiniLM on its training folds only
  (:mod:`lcpersona.interpret.model.finetune`), so no held-out command shaped the features that
  classify it.
- **Calibration**: the out-of-fold probabilities give the temperature and the calibration error
  (:mod:`lcpersona.interpret.model.calibration`), shown in a reliability diagram.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.interpret.model.calibration import calibrate, expected_calibration_error, temperature_scale
from lcpersona.interpret.retrieval.dataset import Command

__all__ = ["GROUP_COSINE", "CrossValidation", "group_folds", "grouped_cv", "paraphrase_groups"]

GROUP_COSINE = 0.8


def paraphrase_groups(
    vectors: np.ndarray, threshold: float = GROUP_COSINE, keys: Sequence[str] | None = None
) -> np.ndarray:
    """Group id per row: connected components of the graph cosine >= ``threshold``; rows with the
    same ``keys`` entry (the expansions of one template, :func:`~lcpersona.interpret.retrieval.templates.template_key`)
    are joined as well."""
    n = len(vectors)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    sims = vectors @ vectors.T
    rows, cols = np.nonzero(np.triu(sims >= threshold, k=1))
    pairs = list(zip(rows.tolist(), cols.tolist(), strict=True))
    if keys is not None:
        first: dict[str, int] = {}
        for i, key in enumerate(keys):
            pairs.append((first.setdefault(key, i), i))
    for a, b in pairs:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    roots = [find(i) for i in range(n)]
    ids = {r: k for k, r in enumerate(dict.fromkeys(roots))}
    return np.array([ids[r] for r in roots])


def group_folds(groups: np.ndarray, folds: int = 5) -> np.ndarray:
    """Fold id per row: whole groups, largest first, each to the currently smallest fold."""
    sizes = np.bincount(groups)
    order = sorted(range(len(sizes)), key=lambda g: (-int(sizes[g]), g))
    load = [0] * folds
    fold_of_group = np.zeros(len(sizes), dtype=int)
    for g in order:
        f = min(range(folds), key=lambda k: (load[k], k))
        fold_of_group[g] = f
        load[f] += int(sizes[g])
    return np.asarray(fold_of_group[groups])


@dataclass(frozen=True, eq=False)
class CrossValidation:
    """Out-of-fold results of the grouped cross-validation (see the module docstring)."""

    classes: list[str]
    labels: np.ndarray
    probabilities: np.ndarray
    folds: np.ndarray
    groups: np.ndarray
    temperature: float
    #: each command's best cosine to its fold's training commands, in that fold's feature space
    nearest: np.ndarray | None = None

    @property
    def accuracy(self) -> float:
        return float(np.mean(self.probabilities.argmax(axis=1) == self.labels))

    def recall(self) -> dict[str, float]:
        pred = self.probabilities.argmax(axis=1)
        return {c: float(np.mean(pred[self.labels == k] == k)) for k, c in enumerate(self.classes)}

    def summary(self) -> dict[str, Any]:
        ece_raw, _ = expected_calibration_error(self.probabilities, self.labels)
        cal = temperature_scale(self.probabilities, self.temperature)
        ece_cal, table = expected_calibration_error(cal, self.labels)
        return {
            "grouped_cv_accuracy": round(100 * self.accuracy, 1),
            "recall": {k: round(100 * v, 1) for k, v in self.recall().items()},
            "folds": int(self.folds.max()) + 1,
            "groups": int(self.groups.max()) + 1,
            "n": len(self.labels),
            "temperature": round(self.temperature, 4),
            "ece_before": round(ece_raw, 4),
            "ece_after": round(ece_cal, 4),
            "reliability": table,
            **({"nearest_median": round(float(np.median(self.nearest)), 4)} if self.nearest is not None else {}),
        }

    def plot(self, path: str | Path) -> Path:
        """The reliability diagram: accuracy against confidence per bin, before and after."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from lcpersona.files import save_figure

        fig, ax = plt.subplots(figsize=(5, 5))
        ax.plot([0, 1], [0, 1], "--", color="0.5", lw=1, label="perfect calibration")
        for probs, name in ((self.probabilities, "raw"), (temperature_scale(self.probabilities, self.temperature),
                                                          f"T = {self.temperature:.2f}")):  # fmt: skip
            ece, table = expected_calibration_error(probs, self.labels)
            ax.plot(
                [b["confidence"] for b in table], [b["accuracy"] for b in table], "o-", label=f"{name} (ECE {ece:.3f})"
            )
        ax.set_xlabel("confidence")
        ax.set_ylabel("accuracy (out of fold)")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title("Supervised classifier, grouped 5-fold CV on the RAG set")
        fig.tight_layout()
        return save_figure(fig, path)


def grouped_cv(
    items: Sequence[Command], vectors: np.ndarray, *, folds: int = 5, random_state: int = 0, tune: bool = False,
    progress: Callable[[str], None] | None = None,
) -> CrossValidation:  # fmt: skip
    """Grouped cross-validation of the supervised classifier's heads on ``items``. ``vectors``
    (the frozen MiniLM's) define the paraphrase groups and, without ``tune``, are the features;
    with ``tune`` each fold's features come from MiniLM fine-tuned on that fold's training part."""
    from lcpersona.interpret.model.features import cue_features
    from lcpersona.interpret.model.heads import C_EMBED, C_TFIDF, CUE_WEIGHT, EMBED_WEIGHT, TwoHeads
    from lcpersona.interpret.rules.clauses import standing_texts

    # trained and scored on each command's standing request, as the classifier is
    texts = np.array(standing_texts([c.text for c in items]), dtype=object)
    styles = np.array([c.style for c in items])
    classes = sorted(set(styles.tolist()))
    labels = np.array([classes.index(s) for s in styles])
    from lcpersona.interpret.retrieval.templates import template_key

    groups = paraphrase_groups(vectors, keys=[template_key(c.id) for c in items])
    fold = group_folds(groups, folds)
    cues = CUE_WEIGHT * cue_features(list(texts))
    probs = np.zeros((len(items), len(classes)))
    nearest = np.zeros(len(items))
    for f in range(folds):
        train, test = fold != f, fold == f
        feats = vectors
        if tune:
            from lcpersona.interpret.model.finetune import tuned_embedder

            if progress is not None:
                progress(f"fold {f + 1}/{folds}: fine-tuning on {int(train.sum())} commands")
            emb = tuned_embedder(list(texts[train]), styles[train].tolist(), seed=random_state)
            feats = emb.encode(list(texts))
        heads = TwoHeads(c_embed=C_EMBED, c_tfidf=C_TFIDF, embed_weight=EMBED_WEIGHT, random_state=random_state)
        heads.fit(list(texts[train]), feats[train], styles[train].tolist(), extra=cues[train])
        p = heads.predict_proba(list(texts[test]), feats[test], extra=cues[test])
        probs[np.flatnonzero(test)] = p[:, [heads.classes.index(c) for c in classes]]
        nearest[np.flatnonzero(test)] = (feats[test] @ feats[train].T).max(axis=1)
    return CrossValidation(classes, labels, probs, fold, groups, calibrate(probs, labels), nearest)
