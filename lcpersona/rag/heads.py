"""The small supervised text model lcpersona's embedded interpreters share: the mean of two
logistic regressions, one on the MiniLM sentence embedding and one on word (1-2 gram) and
character (2-5 gram) TF-IDF, with optional extra features appended to both inputs."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["TwoHeads"]


class TwoHeads:
    """Fit with :meth:`fit`, then :meth:`predict_proba` gives ``(n, len(classes))`` probabilities.

    Args:
        c_embed, c_tfidf: inverse regularisation of the two heads.
        embed_weight: share of the embedding head in the mean.
        random_state: seed of the solvers.
        class_weight: ``"balanced"`` weighs each class by the inverse of its frequency.
    """

    def __init__(
        self, *, c_embed: float, c_tfidf: float, embed_weight: float, random_state: int = 0,
        class_weight: str | None = None,
    ) -> None:  # fmt: skip
        self.c_embed = c_embed
        self.class_weight = class_weight
        self.c_tfidf = c_tfidf
        self.embed_weight = embed_weight
        self.random_state = random_state
        self.classes: list[str] = []

    def fit(
        self, texts: Sequence[str], vectors: np.ndarray, y: Sequence[str], extra: np.ndarray | None = None
    ) -> TwoHeads:
        import scipy.sparse as sp
        from sklearn.feature_extraction.text import TfidfVectorizer
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_union

        labels = np.asarray(y)
        ex = np.zeros((len(texts), 0)) if extra is None else extra
        self._tfidf: Any = make_union(
            TfidfVectorizer(analyzer="word", ngram_range=(1, 2), sublinear_tf=True),
            TfidfVectorizer(analyzer="char_wb", ngram_range=(2, 5), sublinear_tf=True, min_df=2),
        )
        T = sp.hstack([self._tfidf.fit_transform(list(texts)), sp.csr_matrix(ex)]).tocsr()
        self._head_t = LogisticRegression(
            C=self.c_tfidf, max_iter=5000, random_state=self.random_state, class_weight=self.class_weight
        ).fit(T, labels)
        E = np.hstack([vectors, ex])
        self._head_e = LogisticRegression(
            C=self.c_embed, max_iter=5000, random_state=self.random_state, class_weight=self.class_weight
        ).fit(E, labels)
        self.classes = [str(c) for c in self._head_e.classes_]
        return self

    def predict_proba(self, texts: Sequence[str], vectors: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
        import scipy.sparse as sp

        ex = np.zeros((len(texts), 0)) if extra is None else extra
        pe = self._head_e.predict_proba(np.hstack([vectors, ex]))
        pt = self._head_t.predict_proba(sp.hstack([self._tfidf.transform(list(texts)), sp.csr_matrix(ex)]).tocsr())
        return np.asarray(self.embed_weight * pe + (1 - self.embed_weight) * pt)
