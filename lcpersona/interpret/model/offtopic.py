"""Rule 6 of the abstention (:mod:`lcpersona.interpret.rules.abstain`): an in-car request that says nothing
about the driving ("play some music", "open my window", "call Mum").

Such requests sit close enough to the RAG commands (they name the car, the passengers, the
trip) to pass the domain check of rule 5, and then the supervised heads give them a confident
style. The check is a binary model of the same kind as the interpreter's (:class:`TwoHeads`: the
mean of a logistic regression on the frozen MiniLM embedding and one on TF-IDF, classes weighted
to balance), fitted on the RAG commands (driving) against ``data/rag/src/offtopic.txt`` (84
in-car requests about music, climate, windows and lights, phone, questions and the car's
settings). A command is refused when its probability of being such a request is above the
``1 - OOD_QUANTILE`` (99.5 %) quantile of the RAG commands' own out-of-fold probabilities
(5 folds, near-paraphrases kept together as in :mod:`lcpersona.interpret.model.crossval`), so at most about
0.5 % of driving commands like the RAG set's would be refused, the same budget as rule 5's.

A command that holds a style's cue word (:func:`~lcpersona.interpret.model.features.cue_features`: a word of
speed, care or normality, negated or not) says something about the driving and is never refused
by this rule ("Turn on the sporty driving.": a first version without this guard refused it, on
the explicit evaluation set).

The retrieval baseline and the LLM interpreter check every command (they have its frozen vector
for the retrieval). The embedded classifier asks it only for the commands it asks the frozen
MiniLM about anyway (those not close to the RAG set in the tuned space,
:class:`~lcpersona.interpret.model.classifier.EmbeddedClassifier`), so a command like the RAG set's costs
nothing more. Probes written before the model (never
trained on) measure it in ``tests/interpret/test_offtopic.py``; docs/interpretation.md has the figures.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from lcpersona.cache import cached, default_cache_dir
from lcpersona.interpret.model.heads import CompiledHeads, TwoHeads, model_key
from lcpersona.interpret.retrieval.embedder import Embedder, embedder_tag
from lcpersona.interpret.retrieval.index import RagIndex
from lcpersona.interpret.rules.abstain import OOD_QUANTILE

__all__ = ["OFF_TOPIC", "DomainChecks", "OffTopicCheck", "load_offtopic", "names_the_driving"]

#: The label of an in-car request that is not about the driving (the other class is "driving").
OFF_TOPIC = "off-topic"
_SETTINGS = {"c_embed": 4.0, "c_tfidf": 10.0, "embed_weight": 0.5, "folds": 5, "quantile": 1 - OOD_QUANTILE}


def load_offtopic() -> list[str]:
    """The shipped in-car requests that are not about the driving (``data/rag/src/offtopic.txt``)."""
    text = (resources.files("lcpersona") / "data" / "rag" / "src" / "offtopic.txt").read_text(encoding="utf-8")
    return [s for line in text.splitlines() if (s := line.strip()) and not s.startswith("#")]


@dataclass(frozen=True, eq=False)
class OffTopicCheck:
    """P(an in-car request, not about the driving) of commands, and the threshold above which one
    is refused (see the module docstring). Build it with :meth:`fit` or :meth:`load_or_fit`."""

    heads: CompiledHeads
    threshold: float

    @classmethod
    def fit(cls, driving: Sequence[str], driving_vectors: np.ndarray, embedder: Embedder,
            random_state: int = 0) -> OffTopicCheck:  # fmt: skip
        """Fit on the ``driving`` commands (with their vectors of ``embedder``) against the shipped
        off-topic requests; the threshold from the out-of-fold probabilities of ``driving``."""
        from lcpersona.interpret.model.crossval import group_folds, paraphrase_groups

        other = load_offtopic()
        texts = list(driving) + other
        vectors = np.vstack([np.asarray(driving_vectors, dtype=np.float32), embedder.encode(other)])
        y = np.array(["driving"] * len(driving) + [OFF_TOPIC] * len(other))
        fold = group_folds(paraphrase_groups(vectors), int(_SETTINGS["folds"]))
        oof = np.zeros(len(texts))
        for f in range(int(_SETTINGS["folds"])):
            train, test = fold != f, fold == f
            h = _heads(random_state).fit([texts[i] for i in np.flatnonzero(train)], vectors[train], y[train].tolist())
            oof[test] = h.predict_proba([texts[i] for i in np.flatnonzero(test)], vectors[test])[
                :, h.classes.index(OFF_TOPIC)
            ]
        threshold = float(np.quantile(oof[: len(driving)], float(_SETTINGS["quantile"])))
        compiled = CompiledHeads.from_heads(_heads(random_state).fit(texts, vectors, y.tolist()))
        compiled.meta["threshold"] = threshold
        compiled.meta["oof_recall"] = float(np.mean(oof[len(driving) :] > threshold))
        return cls(compiled, threshold)

    @classmethod
    def load_or_fit(cls, driving: Sequence[str], driving_vectors: np.ndarray, embedder: Embedder,
                    cache_dir: str | Path | None = None, random_state: int = 0) -> OffTopicCheck:  # fmt: skip
        """:meth:`fit`, cached in the cache folder (keyed by both text sets, the embedder, the code
        and the settings)."""
        other = load_offtopic()
        labels = ["driving"] * len(driving) + [OFF_TOPIC] * len(other)
        key = model_key(list(driving) + other, labels, embedder=embedder.id, random_state=random_state, **_SETTINGS)
        folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        heads: CompiledHeads = cached(
            folder, f"offtopic_heads-{embedder_tag(embedder.id)}", ".npz", {**key, "format": CompiledHeads.FORMAT},
            load=CompiledHeads.load, build=lambda: cls.fit(driving, driving_vectors, embedder, random_state).heads,
            save=lambda value, path: value.save(path), what="off-topic heads",
        )  # fmt: skip
        return cls(heads, float(heads.meta["threshold"]))

    @property
    def recall(self) -> float:
        """The share of the off-topic requests refused out of fold, at the threshold."""
        return float(self.heads.meta.get("oof_recall", float("nan")))

    def probability(self, texts: Sequence[str], vectors: np.ndarray) -> np.ndarray:
        """P(off-topic) of each command (``vectors``: the embedder's, as fitted); 0 for a command
        with a style's cue word (:func:`names_the_driving`)."""
        p = self.heads.predict_proba(list(texts), vectors)[:, self.heads.classes.index(OFF_TOPIC)]
        return np.where(names_the_driving(texts), 0.0, p)

    def reason(self, p: float) -> str:
        """The abstention reason for probability ``p`` ("" when the command is about the driving)."""
        if p <= self.threshold:
            return ""
        return (f"not about the driving (reads as an in-car request such as music, climate or a call: "
                f"P = {p:.2f} > {self.threshold:.2f})")  # fmt: skip


def names_the_driving(texts: Sequence[str]) -> np.ndarray:
    """Whether each command holds a cue word of a style (fast, slow or normal; negated, or in a
    complaint such as "too slow"), a stated speed or time to spare; a manoeuvre word alone ("turn
    on the radio") does not count."""
    from lcpersona.interpret.model.features import CUE_NAMES, cue_features

    cues = cue_features(list(texts))
    cues[:, CUE_NAMES.index("manoeuvre_only")] = 0.0
    return np.asarray(cues.sum(axis=1) > 0)


def _heads(random_state: int) -> TwoHeads:
    return TwoHeads(c_embed=float(_SETTINGS["c_embed"]), c_tfidf=float(_SETTINGS["c_tfidf"]),
                    embed_weight=float(_SETTINGS["embed_weight"]), random_state=random_state,
                    class_weight="balanced")  # fmt: skip


class DomainChecks:
    """Rules 5 and 6 of the abstention in one index's embedding space (the frozen MiniLM's for
    every interpreter that uses them): a command unlike every RAG command (best cosine below the
    RAG set's own 0.5 % quantile, :func:`~lcpersona.interpret.rules.abstain.domain_threshold`), or an in-car
    request about something else (:class:`OffTopicCheck`, fitted or loaded on first use)."""

    def __init__(self, index: RagIndex, cache_dir: str | Path | None = None, random_state: int = 0) -> None:
        from lcpersona.interpret.rules.abstain import domain_threshold

        self.index = index
        #: the hand-written commands: the thresholds and the off-topic model are theirs (the template
        #: expansions, lcpersona.interpret.retrieval.templates, are near-paraphrases of one another by design and would
        #: raise the quantile of best cosines); a command is still compared with every RAG command
        self._own = np.array([getattr(c, "provenance", "") != "template" for c in index.items], dtype=bool)
        self.threshold = domain_threshold(index.vectors[self._own])
        self._cache_dir = cache_dir
        self._random_state = random_state
        self._off: OffTopicCheck | None = None
        self._lock = threading.Lock()  # an LLM batch asks from several threads

    @property
    def offtopic(self) -> OffTopicCheck:
        with self._lock:
            if self._off is None:
                own = [c.text for c, keep in zip(self.index.items, self._own, strict=True) if keep]
                self._off = OffTopicCheck.load_or_fit(
                    own, self.index.vectors[self._own], self.index.embedder, self._cache_dir, self._random_state
                )
            return self._off

    def reasons(self, texts: Sequence[str], vectors: np.ndarray, best: np.ndarray | None = None) -> list[str]:
        """The abstention reason of each command ("" where rules 5 and 6 let it through);
        ``vectors`` are the commands' in the index's space, ``best`` their best cosines to it
        (searched when not given)."""
        if not len(texts):
            return []
        if best is None:
            top, _ = self.index.search(np.asarray(vectors, dtype=np.float32), 1)
            best = top[:, 0]
        best = np.asarray(best, dtype=float)
        out = [
            f"outside the domain (best cosine to the RAG commands {cos:.2f} < {self.threshold:.2f})"
            if cos < self.threshold else ""
            for cos in best
        ]  # fmt: skip
        inside = [int(i) for i in np.flatnonzero(best >= self.threshold)]  # only these are asked about rule 6
        if len(inside):
            p_off = self.offtopic.probability([texts[i] for i in inside], np.asarray(vectors)[inside])
            for i, p in zip(inside, p_off, strict=True):
                out[i] = self.offtopic.reason(float(p))
        return out
