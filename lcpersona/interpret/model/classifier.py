"""The embedded default interpreter: deterministic, offline, no server.

It classifies with a small head trained on the RAG set: the mean of two logistic regressions, one
on the embedding of MiniLM fine-tuned on the RAG set (:mod:`lcpersona.interpret.model.finetune`), one on
word/character TF-IDF, both with the lexical cue counts of :mod:`lcpersona.interpret.model.features` appended;
it retrieves the top-k examples in the same space for the explanation, and checks the domain with
the frozen MiniLM. The level comes from :mod:`lcpersona.interpret.model.levels`. Hyper-parameters were chosen
by grouped cross-validation on the RAG set only (docs/interpretation.md), never on the evaluation sets.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lcpersona.errors import RagError
from lcpersona.intensity import LEVEL_INTENSITY
from lcpersona.interpret.model.decision import ESCALATE_CONFIDENCE, decide, without_pace
from lcpersona.interpret.model.features import CUE_NAMES, cue_features
from lcpersona.interpret.model.heads import (
    C_EMBED,
    C_TFIDF,
    CUE_WEIGHT,
    EMBED_WEIGHT,
    TwoHeads,
    cached_heads,
    model_key,
)
from lcpersona.interpret.model.levels import X_NEUTRAL, intensity_cue, intensity_score, level_of
from lcpersona.interpret.model.offtopic import DomainChecks
from lcpersona.interpret.retrieval.dataset import Command, load_rag_dataset
from lcpersona.interpret.retrieval.embedder import Embedder, default_embedder
from lcpersona.interpret.retrieval.index import Hit, RagIndex
from lcpersona.interpret.rules.abstain import SAFE_LEVEL, SAFE_STYLE, check_command, check_text
from lcpersona.interpret.rules.clauses import standing_request, standing_texts
from lcpersona.interpret.rules.constraints import SpeedConstraints, parse_constraints
from lcpersona.params import Level, Style

__all__ = [
    "STYLE_DESCRIPTIONS",
    "EmbeddedClassifier",
    "Interpretation",
    "RetrievalVoteClassifier",
    "ZeroShotEmbeddingClassifier",
    "intensity_cue",
    "plain_index",
    "tuned_style_embedder",
]

#: What each style means, in words (the zero-shot embedding baseline compares commands to these).
STYLE_DESCRIPTIONS: dict[str, str] = {
    "aggressive": "Drive fast and aggressively with quick lane changes and overtakes, because I am in a hurry "
    "or late, or the road is empty.",
    "normal": "Drive normally at an ordinary, balanced pace, like on a routine trip where we are on schedule.",
    "conservative": "Drive slowly, gently and carefully with smooth lane changes, because a passenger is asleep, "
    "sick, pregnant or elderly, the cargo is fragile, or the weather is bad.",
}


@dataclass(frozen=True)
class Interpretation:
    """What a command means.

    Attributes:
        text: the command.
        style, level: the interpretation ("L1".."L3").
        confidence: the probability of ``style`` (0..1).
        rationale: one sentence on why.
        backend: which backend produced it (e.g. "embedded", "openai:<model>@<url>").
        retrieved: the top-k RAG examples (text, style, level, cosine).
        latency_ms: time to interpret [ms].
        fallback_from: the backend that failed before this one answered ("" if none).
        error: the failure of that backend ("" if none).
        uncertain: the text could not be interpreted (:mod:`lcpersona.interpret.rules.abstain`): the style is
            the safe default (normal L2) with confidence 0, and ``reason`` says why.
        intensity: how strongly to drive the style, X in [0, 1] on the intensity dial
            (:func:`lcpersona.interpret.model.levels.intensity_score`; ``level`` is its tercile); by default the
            level's position (L1 0.2, L2 0.5, L3 0.8).
    """

    text: str
    style: str
    level: str
    confidence: float
    rationale: str
    backend: str
    retrieved: tuple[tuple[str, str, str, float], ...] = ()
    latency_ms: float = 0.0
    fallback_from: str = ""
    error: str = ""
    probabilities: dict[str, float] = field(default_factory=dict)
    uncertain: bool = False
    reason: str = ""
    intensity: float = math.nan
    constraints: SpeedConstraints | None = None
    reversal: str = ""

    def __post_init__(self) -> None:
        if math.isnan(self.intensity):
            object.__setattr__(self, "intensity", LEVEL_INTENSITY[Level.parse(self.level or "L2")])
        if self.constraints is None:
            # the speeds the standing request states, on every backend; none from a refused text
            said = SpeedConstraints() if self.uncertain else parse_constraints(standing_request(self.text).standing)
            object.__setattr__(self, "constraints", said)

    @classmethod
    def abstain(cls, text: str, reason: str, *, backend: str, latency_ms: float = 0.0, **extra: Any) -> Interpretation:
        """The safe default for a text that cannot be interpreted."""
        return cls(
            text=text, style=SAFE_STYLE, level=SAFE_LEVEL, confidence=0.0,
            rationale=f"uncertain: {reason}; the safe default is normal", backend=backend, latency_ms=latency_ms,
            uncertain=True, reason=reason, **extra,
        )  # fmt: skip

    def as_dict(self, *, explain: bool = False) -> dict[str, Any]:
        out: dict[str, Any] = {
            "text": self.text,
            "style": self.style,
            "level": self.level,
            "intensity": round(self.intensity, 4),
            "confidence": round(self.confidence, 4),
            "uncertain": self.uncertain,
            "reason": self.reason or None,
            "backend": self.backend,
            "rationale": self.rationale,
            "latency_ms": round(self.latency_ms, 3),
            "constraints": self.constraints.as_dict() if self.constraints is not None else None,
        }
        if self.reversal:
            out["reversal"] = self.reversal
        if self.fallback_from:
            out["fallback_from"] = self.fallback_from
            out["error"] = self.error
        if explain:
            out["retrieved"] = [
                {"text": t, "style": s, "level": lv, "score": round(sc, 4)} for t, s, lv, sc in self.retrieved
            ]
            out["probabilities"] = {k: round(v, 4) for k, v in self.probabilities.items()}
        return out


def tuned_style_embedder(items: Sequence[Command], random_state: int = 0) -> Embedder:
    """MiniLM fine-tuned on ``items``' styles, as :class:`EmbeddedClassifier` embeds with it: trained on
    what is classified, each command's standing request (:mod:`lcpersona.interpret.rules.clauses`);
    cached (:func:`lcpersona.interpret.model.finetune.tuned_embedder`)."""
    from lcpersona.interpret.model.finetune import tuned_embedder

    return tuned_embedder(standing_texts([c.text for c in items]), [c.style for c in items], seed=random_state)


class EmbeddedClassifier:
    """Retrieval + a small trained head over the RAG set (see the module docstring).

    Args:
        items: the RAG dataset (default: the shipped one).
        embedder: the embedding of the heads, the explanation and the domain check; default: MiniLM
            fine-tuned on ``items`` (:mod:`lcpersona.interpret.model.finetune`, once, then cached). Pass
            :func:`~lcpersona.interpret.retrieval.embedder.default_embedder` for the frozen model.
        k: retrieved examples per command (3, as in the paper).
        cache_dir: where the FAISS index is kept (default: ``$LCPERSONA_CACHE``).
        random_state: seed of the heads' solvers.
        low_memory: hold one MiniLM in memory at a time: the tuned model is released before the
            frozen one of the domain check loads, and loads again on the next call (about 0.2 s
            each time; the CLI's single command, where the process ends after one answer).
    """

    backend_id = "embedded (supervised)"

    def __init__(
        self,
        items: Sequence[Command] | None = None,
        *,
        embedder: Embedder | None = None,
        k: int = 3,
        cache_dir: str | None = None,
        random_state: int = 0,
        low_memory: bool = False,
    ) -> None:
        if k < 1:
            raise RagError(
                f"The 'k' parameter of EmbeddedClassifier must be an int in the range [1, inf). Got {k} instead."
            )
        self.items = list(items) if items is not None else load_rag_dataset()
        #: the embedding is MiniLM fine-tuned on ``items`` (not a given one)
        self.tuned = embedder is None
        if embedder is None:
            embedder = tuned_style_embedder(self.items, random_state)
        self.embedder = embedder
        self.k = k
        self.index = RagIndex.load_or_build(self.items, self.embedder, cache_dir)
        self.random_state = random_state
        self.low_memory = low_memory
        #: the domain check's space: the frozen MiniLM (a tuned embedding keeps the styles apart, not
        #: what is off the topic); loaded only for commands the tuned model is not sure of (below)
        self.domain = plain_index(self.items, cache_dir) if self.tuned else self.index
        #: rules 5 and 6 of the abstention, in the frozen space
        self.checks = DomainChecks(self.domain, cache_dir, random_state)
        from lcpersona.interpret.model.calibration import UNCALIBRATED, shipped_calibration

        # the tuned classifier's calibration, measured with a fine-tune per fold (benchmarks/rag_cv.py)
        self._calibration = shipped_calibration(self.items) if self.tuned else dict(UNCALIBRATED)
        #: a tuned cosine to the RAG set at or above this is in the domain without the frozen check
        #: (the median held-out cosine of the grouped CV, shipped with the calibration); 1.01: always check
        self.domain_sure = self._calibration["domain_sure"]
        self._fit(cache_dir)

    def _fit(self, cache_dir: str | None) -> None:
        full = [c.text for c in self.items]
        texts = standing_texts(full)
        y = [c.style for c in self.items]
        vectors = self.index.vectors
        changed = [i for i, (a, b) in enumerate(zip(full, texts, strict=True)) if a != b]
        if changed:  # the heads see the standing request's vector, as at inference
            vectors = vectors.copy()
            vectors[changed] = self.embedder.encode([texts[i] for i in changed])
        settings = {"c_embed": C_EMBED, "c_tfidf": C_TFIDF, "embed_weight": EMBED_WEIGHT, "cue_weight": CUE_WEIGHT}

        def fit() -> TwoHeads:
            from lcpersona.interpret.model.crossval import grouped_cv

            heads = TwoHeads(
                c_embed=C_EMBED, c_tfidf=C_TFIDF, embed_weight=EMBED_WEIGHT, random_state=self.random_state
            )
            heads.fit(texts, vectors, y, extra=CUE_WEIGHT * cue_features(texts))
            # confidences calibrated on held-out folds: the temperature of the grouped cross-validation
            if self.tuned:
                heads.temperature = self._calibration["temperature"]
            else:
                cv = grouped_cv(self.items, self.index.vectors, random_state=self.random_state)
                heads.temperature = cv.temperature
            return heads

        key = model_key(
            texts, y, embedder=self.embedder.id, random_state=self.random_state, calibrated=True, **settings
        )
        if self.tuned:
            key["calibration"] = self._calibration["temperature"]
        self._heads = cached_heads("embedded_heads", key, fit, cache_dir)
        self.classes = self._heads.classes

    def probabilities(
        self, texts: Sequence[str], vectors: np.ndarray | None = None, cues: np.ndarray | None = None
    ) -> np.ndarray:
        """(n, 3) class probabilities in ``self.classes`` order, calibrated: temperature-scaled with
        the temperature of the grouped cross-validation (:mod:`lcpersona.interpret.model.calibration`).
        ``cues``: the texts' :func:`cue_features`, where the caller has them."""
        from lcpersona.interpret.model.calibration import temperature_scale

        vec = self.embedder.encode(texts) if vectors is None else vectors
        counts = cue_features(texts) if cues is None else cues
        raw = self._heads.predict_proba(texts, vec, extra=CUE_WEIGHT * counts)
        return temperature_scale(raw, self._heads.temperature)

    def classify(self, text: str) -> Interpretation:
        return self.classify_batch([text])[0]

    def retrieve(self, text: str, k: int | None = None) -> list[Hit]:
        return self.index.retrieve(self.embedder.encode([text])[0], k or self.k)

    def _domain_reasons(self, texts: Sequence[str], vec: np.ndarray, best: np.ndarray, reasons: list[str]) -> list[str]:
        """Rules 5 and 6 (:class:`DomainChecks`) for each command the input rules let through, in
        the frozen MiniLM's space: with the tuned embedding only for the commands whose tuned
        cosine to the RAG set is below ``domain_sure`` (encoded by the frozen model for those only)."""
        out = [""] * len(texts)
        if self.domain is self.index:
            need = [r for r in range(len(texts)) if not reasons[r]]
            frozen, top = vec[need], np.asarray(best)[need]
        else:
            need = [r for r in range(len(texts)) if not reasons[r] and best[r] < self.domain_sure]
            if not need:
                return out
            if self.low_memory:
                _release(self.embedder)
            frozen, top = self.domain.embedder.encode([texts[r] for r in need]), None
            if self.low_memory:
                _release(self.domain.embedder)
        for r, why in zip(need, self.checks.reasons([texts[r] for r in need], frozen, top), strict=True):
            out[r] = why
        return out

    def classify_batch(self, texts: Sequence[str], *, current: str | None = None) -> list[Interpretation]:
        """Interpret many commands at once (one embedding pass, one search). Each is read for its
        standing request first (:mod:`lcpersona.interpret.rules.clauses`: after a reversal, the later clause);
        the style is the least expected cost (:mod:`lcpersona.interpret.model.decision`), never riskier than
        the passenger's ``current`` style on an uncertain answer."""
        for i, t in enumerate(texts):
            check_command(t, where=f"command {i + 1}" if len(texts) > 1 else "")
        t0 = time.perf_counter()
        clauses = [standing_request(t) for t in texts]
        scored = [c.standing for c in clauses]
        vec = self.embedder.encode(scored)
        cues = cue_features(scored)  # the heads' inputs and the pace rule's signs
        probs = self.probabilities(scored, vec, cues)
        scores, ids = self.index.search(vec, self.k)
        reasons = [check_text(t) for t in texts]
        domain = self._domain_reasons(scored, vec, scores[:, 0], reasons)
        per = (time.perf_counter() - t0) * 1e3 / max(len(texts), 1)
        out = []
        for row, text in enumerate(texts):
            p = probs[row]
            pace = not without_pace(dict(zip(CUE_NAMES, cues[row], strict=True)))
            style = decide(p, self.classes, pace=pace)
            hits = [(self.items[int(i)], float(s)) for s, i in zip(scores[row], ids[row], strict=True) if i >= 0]
            reason = reasons[row] or domain[row]
            if not reason and current is not None and decide(p, self.classes, current=current, pace=pace) != style:
                # an unsure answer riskier than the passenger's current style: nothing changes (a "keep"
                # turn), rather than the current style at an intensity the wording meant for another
                sure = float(p[list(self.classes).index(style)])
                reason = (
                    f"unsure ({style} at p = {sure:.2f}, below {ESCALATE_CONFIDENCE}) and riskier than the current "
                    f"{current}: the current style is kept"
                )
            if reason:
                out.append(
                    Interpretation.abstain(
                        text, reason, backend=self.backend_id, latency_ms=per,
                        retrieved=tuple((h[0].text, h[0].style, h[0].level, h[1]) for h in hits),
                        probabilities={c: float(v) for c, v in zip(self.classes, p, strict=True)},
                    )
                )  # fmt: skip
                continue
            # the intensity, and its level, from the degree words only: the retrieved examples' level vote scored
            # below always-L2 on the RAG set (leave-one-out 76.7 % against 81.0 %; degree words 90.1 %)
            x = _wording_intensity(scored[row])
            same = [h for h in hits if h[0].style == style]
            why = (
                "closest examples: " + "; ".join(f"'{h[0].text}' ({h[0].style})" for h in hits[:2])
                if hits
                else "no examples retrieved"
            )
            rev = clauses[row].reason
            notes = [rev] if rev else []
            if not pace and decide(p, self.classes) == "aggressive":
                notes.append("no request for pace, only signs of restraint: not aggressive")
            out.append(
                Interpretation(
                    text=text,
                    style=Style.parse(style).value,
                    level=level_of(x),
                    intensity=x,
                    confidence=float(p[self.classes.index(style)]),
                    rationale="".join(f"{n}; " for n in notes) + f"{len(same)} of {len(hits)} {why}",
                    backend=self.backend_id,
                    retrieved=tuple((h[0].text, h[0].style, h[0].level, h[1]) for h in hits),
                    latency_ms=per,
                    probabilities={c: float(v) for c, v in zip(self.classes, p, strict=True)},
                    reversal=rev,
                    constraints=parse_constraints(scored[row]),  # the standing request's, read once here
                )
            )
        return out


def _wording_intensity(text: str) -> float:
    """X on the intensity dial from the command's degree words; the neutral 0.5 without any."""
    x = intensity_score(text)
    return X_NEUTRAL if x is None else x


def _release(embedder: Embedder) -> None:
    """Free an embedder's model where it can be (it loads again on its next use)."""
    release = getattr(embedder, "release", None)
    if callable(release):
        release()


def plain_index(items: Sequence[Command] | None = None, cache_dir: str | None = None) -> RagIndex:
    """The RAG set (default: the shipped one) indexed with the frozen MiniLM (:func:`default_embedder`):
    the paper's retrieval, used for the LLM prompts and the retrieval baseline."""
    return RagIndex.load_or_build(list(items) if items is not None else load_rag_dataset(), default_embedder(),
                                  cache_dir)  # fmt: skip


def _neighbour_level(hits: list[tuple[Command, float]], style: str) -> str:
    votes: dict[str, float] = {}
    for cmd, score in hits:
        if cmd.style == style and cmd.level:
            votes[cmd.level] = votes.get(cmd.level, 0.0) + score
    return max(votes, key=lambda k: votes[k]) if votes else ""


class ZeroShotEmbeddingClassifier:
    """The zero-shot baseline of the embedded backend: no RAG data, the style whose description
    (:data:`STYLE_DESCRIPTIONS`) is the most similar to the command."""

    backend_id = "embedded (zero-shot)"

    def __init__(self, embedder: Embedder | None = None) -> None:
        self.embedder = embedder or default_embedder()
        self.classes = list(STYLE_DESCRIPTIONS)
        self._protos = self.embedder.encode([STYLE_DESCRIPTIONS[c] for c in self.classes])

    def classify_batch(self, texts: Sequence[str]) -> list[Interpretation]:
        t0 = time.perf_counter()
        sims = self.embedder.encode(texts) @ self._protos.T
        per = (time.perf_counter() - t0) * 1e3 / max(len(texts), 1)
        out = []
        for text, row in zip(texts, sims, strict=True):
            reason = check_text(text)
            if reason:
                out.append(Interpretation.abstain(text, reason, backend=self.backend_id, latency_ms=per))
                continue
            e = np.exp((row - row.max()) / 0.05)
            p = e / e.sum()
            style = self.classes[int(np.argmax(row))]
            out.append(
                Interpretation(
                    text=text, style=style, level=level_of(x := _wording_intensity(text)), intensity=x,
                    confidence=float(p.max()),
                    rationale=f"closest style description: {style}", backend=self.backend_id, latency_ms=per,
                    probabilities={c: float(v) for c, v in zip(self.classes, p, strict=True)},
                )
            )  # fmt: skip
        return out

    def classify(self, text: str) -> Interpretation:
        return self.classify_batch([text])[0]


class RetrievalVoteClassifier:
    """The retrieval baseline: the style most of the top-k retrieved RAG commands have (votes
    weighted by cosine), their level likewise; no trained head. What retrieval alone can do, with
    the frozen MiniLM of the paper's retrieval (``index``: default, the RAG set's)."""

    backend_id = "embedded (retrieval)"

    def __init__(self, index: RagIndex | None = None, *, k: int = 3) -> None:
        self.index = index or plain_index()
        self.k = k
        self.checks = DomainChecks(self.index)

    def classify_batch(self, texts: Sequence[str]) -> list[Interpretation]:
        t0 = time.perf_counter()
        vec = self.index.embedder.encode(texts)
        scores, ids = self.index.search(vec, self.k)
        domain = self.checks.reasons(texts, vec, scores[:, 0])
        per = (time.perf_counter() - t0) * 1e3 / max(len(texts), 1)
        out = []
        for row, text in enumerate(texts):
            hits = [(self.index.items[int(i)], float(sc)) for sc, i in zip(scores[row], ids[row], strict=True)
                    if i >= 0]  # fmt: skip
            retrieved = tuple((h[0].text, h[0].style, h[0].level, h[1]) for h in hits)
            reason = check_text(text) or domain[row]
            if reason:
                out.append(Interpretation.abstain(text, reason, backend=self.backend_id, latency_ms=per,
                                                  retrieved=retrieved))  # fmt: skip
                continue
            votes = {st.value: 0.0 for st in Style}
            for cmd, sc in hits:
                votes[cmd.style] += max(sc, 0.0)
            total = sum(votes.values()) or 1.0
            style = max(votes, key=lambda k: votes[k])
            out.append(
                Interpretation(
                    text=text, style=style, level=_neighbour_level(hits, style) or Level.L2.value,
                    confidence=votes[style] / total, rationale=f"{self.k} nearest RAG commands vote {style}",
                    backend=self.backend_id, retrieved=retrieved, latency_ms=per,
                    probabilities={k: v / total for k, v in votes.items()},
                )
            )  # fmt: skip
        return out

    def classify(self, text: str) -> Interpretation:
        return self.classify_batch([text])[0]
