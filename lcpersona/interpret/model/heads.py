"""The small supervised text model lcpersona's embedded interpreters share: the mean of two
logistic regressions, one on the MiniLM sentence embedding and one on word (1-2 gram) and
character (2-5 gram) TF-IDF, with optional extra features appended to both inputs."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.cache import cached, default_cache_dir
from lcpersona.errors import RagError
from lcpersona.interpret.retrieval.embedder import embedder_tag

__all__ = ["CUE_WEIGHT", "C_EMBED", "C_TFIDF", "EMBED_WEIGHT", "CompiledHeads", "TwoHeads", "cached_heads", "model_key"]

# The style interpreter's heads (the classifier and its grouped cross-validation; chosen by that
# cross-validation on the RAG set, docs/interpretation.md; re-chosen with the 15 cue counts: 0.4 / 1.0 /
# 4 / 20 against 0.5 / 0.5 / 4 / 10 before):
EMBED_WEIGHT = 0.4  # share of the embedding head in the mean of the two heads
CUE_WEIGHT = 1.0  # scale of the cue counts appended to both heads' inputs
C_EMBED = 4.0
C_TFIDF = 20.0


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
        #: the calibration temperature of the probabilities (1: none), set by whoever calibrates
        self.temperature = 1.0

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


_TOKEN = re.compile(r"(?u)\b\w\w+\b")  # scikit-learn's default token pattern
_SPACES = re.compile(r"\s\s+")


def _word_ngrams(text: str, n_min: int, n_max: int) -> list[str]:
    tokens = _TOKEN.findall(text.lower())
    out = list(tokens) if n_min == 1 else []
    for n in range(max(n_min, 2), n_max + 1):
        out += [" ".join(tokens[i : i + n]) for i in range(len(tokens) - n + 1)]
    return out


def _char_wb_ngrams(text: str, n_min: int, n_max: int) -> list[str]:
    out = []
    for word in _SPACES.sub(" ", text.lower()).split():
        w = f" {word} "
        for n in range(n_min, n_max + 1):
            offset = 0
            out.append(w[offset : offset + n])
            while offset + n < len(w):
                offset += 1
                out.append(w[offset : offset + n])
            if offset == 0:  # a word shorter than n is counted once
                break
    return out


@dataclass(frozen=True, eq=False)
class _Tfidf:
    """One fitted TF-IDF vectorizer: vocabulary, idf, analyzer and n-gram range (sublinear tf,
    l2 norm, as fitted)."""

    vocab: dict[str, int]
    idf: np.ndarray
    analyzer: str
    ngram: tuple[int, int]

    def row(self, text: str) -> dict[int, float]:
        grams = (_word_ngrams if self.analyzer == "word" else _char_wb_ngrams)(text, *self.ngram)
        counts: dict[int, int] = {}
        for g in grams:
            j = self.vocab.get(g)
            if j is not None:
                counts[j] = counts.get(j, 0) + 1
        vals = {j: (1.0 + math.log(c)) * float(self.idf[j]) for j, c in counts.items()}
        norm = math.sqrt(sum(v * v for v in vals.values()))
        return {j: v / norm for j, v in vals.items()} if norm > 0 else {}


class CompiledHeads:
    """A fitted :class:`TwoHeads` as plain arrays, evaluated with numpy alone: the same
    probabilities without importing scikit-learn (whose import alone costs about a second), and a
    file that loads in milliseconds."""

    FORMAT = 1

    def __init__(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        self.meta = meta
        self.classes: list[str] = list(meta["classes"])
        self.embed_weight = float(meta["embed_weight"])
        self.temperature = float(meta.get("temperature", 1.0))
        self._vec = [
            _Tfidf(dict(v["vocab"]), arrays[f"idf{i}"], str(v["analyzer"]), (int(v["ngram"][0]), int(v["ngram"][1])))
            for i, v in enumerate(meta["tfidf"])
        ]
        self._offsets = np.cumsum([0] + [len(v.vocab) for v in self._vec])
        self._coef_t, self._b_t = arrays["coef_t"], arrays["intercept_t"]
        self._coef_e, self._b_e = arrays["coef_e"], arrays["intercept_e"]

    @classmethod
    def from_heads(cls, heads: TwoHeads) -> CompiledHeads:
        union = heads._tfidf
        tfidf_meta, arrays = [], {}
        for i, (_, vec) in enumerate(union.transformer_list):
            vocab = {str(k): int(v) for k, v in vec.vocabulary_.items()}
            tfidf_meta.append({"vocab": vocab, "analyzer": vec.analyzer, "ngram": list(vec.ngram_range)})
            arrays[f"idf{i}"] = np.asarray(vec.idf_, dtype=np.float64)
        for name, lr in (("t", heads._head_t), ("e", heads._head_e)):
            coef, intercept = np.asarray(lr.coef_, dtype=np.float64), np.asarray(lr.intercept_, dtype=np.float64)
            if len(heads.classes) == 2 and coef.shape[0] == 1:
                # binary: sigmoid(w.x + b) is the softmax of the scores (0, w.x + b)
                coef, intercept = np.vstack([np.zeros_like(coef), coef]), np.r_[0.0, intercept]
            if coef.shape[0] != len(heads.classes):
                raise RagError("CompiledHeads needs one row of coefficients per class (or a binary head).")
            arrays[f"coef_{name}"] = coef
            arrays[f"intercept_{name}"] = intercept
        meta = {"format": cls.FORMAT, "classes": heads.classes, "embed_weight": heads.embed_weight, "tfidf": tfidf_meta,
                "temperature": float(heads.temperature)}  # fmt: skip
        return cls(arrays, meta)

    def predict_proba(self, texts: Sequence[str], vectors: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
        n = len(texts)
        ex = np.zeros((n, 0)) if extra is None else np.asarray(extra, dtype=np.float64)
        n_tfidf = int(self._offsets[-1])
        scores_t = np.tile(self._b_t, (n, 1))
        for r, text in enumerate(texts):
            for vec, off in zip(self._vec, self._offsets[:-1], strict=True):
                row = vec.row(text)
                if row:
                    idx = np.fromiter(row.keys(), dtype=np.int64) + int(off)
                    scores_t[r] += self._coef_t[:, idx] @ np.fromiter(row.values(), dtype=np.float64)
        if ex.shape[1]:
            scores_t += ex @ self._coef_t[:, n_tfidf:].T
        scores_e = np.hstack([np.asarray(vectors, dtype=np.float64), ex]) @ self._coef_e.T + self._b_e
        return np.asarray(self.embed_weight * _softmax(scores_e) + (1 - self.embed_weight) * _softmax(scores_t))

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """``path`` (.npz): the arrays and the metadata (JSON inside), written atomically."""
        from lcpersona.files import atomic_path

        arrays = {"coef_t": self._coef_t, "intercept_t": self._b_t, "coef_e": self._coef_e, "intercept_e": self._b_e}
        arrays |= {f"idf{i}": v.idf for i, v in enumerate(self._vec)}
        meta = np.frombuffer(json.dumps(self.meta).encode(), dtype=np.uint8)
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, meta=meta, **arrays)  # type: ignore[arg-type]
        return Path(path)

    @classmethod
    def load(cls, path: str | Path) -> CompiledHeads:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as data:
            meta = json.loads(bytes(data["meta"]).decode())
            if meta.get("format") != cls.FORMAT:
                raise RagError(f"{path}: compiled heads of format {meta.get('format')}, expected {cls.FORMAT}.")
            arrays = {k: np.asarray(data[k]) for k in data.files if k != "meta"}
        return cls(arrays, meta)


def _softmax(z: np.ndarray) -> np.ndarray:
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return np.asarray(e / e.sum(axis=1, keepdims=True))


#: The source files (of this room) that :func:`model_key` hashes: the features, the heads, and the
#: grouped cross-validation with the calibration it fits (a heads' temperature, the off-topic folds).
MODEL_CODE = ("features.py", "heads.py", "crossval.py", "calibration.py")


def model_key(texts: Sequence[str], labels: Sequence[str], **settings: Any) -> dict[str, Any]:
    """What a fitted model depends on: its training texts and labels, its settings, and the source
    of the code that makes its features (so a changed cue list or vectorizer refits)."""
    import hashlib
    from importlib import resources

    h = hashlib.sha256()
    for t, y in zip(texts, labels, strict=True):
        h.update(f"{t}\t{y}\n".encode())
    code = hashlib.sha256()
    for module in MODEL_CODE:
        code.update((resources.files("lcpersona") / "interpret" / "model" / module).read_bytes())
    return {"data": h.hexdigest()[:16], "code": code.hexdigest()[:16], **settings}


def cached_heads(name: str, key: dict[str, Any], fit: Any, cache_dir: str | Path | None = None) -> CompiledHeads:
    """The compiled heads cached as ``cache_dir/<name>-<embedder>.npz`` under ``key``
    (:func:`lcpersona.cache.cached`); ``fit()`` (returning a fitted :class:`TwoHeads`) runs
    only when the cache is missing, stale or damaged."""
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    tag = embedder_tag(str(key.get("embedder", "")))
    compiled: CompiledHeads = cached(
        folder, f"{name}-{tag}", ".npz", {**key, "format": CompiledHeads.FORMAT}, load=CompiledHeads.load,
        build=lambda: CompiledHeads.from_heads(fit()), save=lambda value, path: value.save(path), what=f"{name} heads",
    )  # fmt: skip
    return compiled
