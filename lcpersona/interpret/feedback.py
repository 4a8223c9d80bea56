"""Feedback turns: is a passenger's sentence a new request or feedback on the last drive, and which way?

Kinds (:data:`TURN_KINDS`):

- ``request``: a new, absolute request ("I'm late for my flight", "drive normally"): the style
  interpreter decides the style and level;
- ``calmer`` / ``livelier``: less / more dynamic than the last drive ("that was too abrupt",
  "you can go a bit faster");
- ``more`` / ``less``: a stronger / milder expression of the current style ("a bit more");
- ``keep``: no change ("perfect, keep it like that").

The kind comes from the same two-head model as the style interpreter (:class:`TwoHeads` over
MiniLM and TF-IDF), trained on ``data/feedback/feedback_train.txt`` plus the RAG set (its
commands outside the feedback situations as requests, its aggressive / conservative feedback
commands as livelier / calmer). The step size comes from the wording (:func:`step_cue`): small
("a bit", "slightly", "a touch") 0.1, large ("much", "a lot", "way", "far") 0.4, else 0.2 of
intensity. ``data/feedback/feedback_eval.txt`` was written before this model and is only
evaluated (``lcpersona accuracy --feedback``, docs/personalisation.md).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np

from lcpersona.errors import RagError
from lcpersona.interpret.model.heads import TwoHeads, cached_heads, model_key
from lcpersona.interpret.retrieval.dataset import load_rag_dataset
from lcpersona.interpret.retrieval.embedder import Embedder, cached_embeddings, default_embedder
from lcpersona.interpret.rules.abstain import check_command

__all__ = [
    "STEPS",
    "TURN_KINDS",
    "FeedbackRecognizer",
    "FeedbackTurn",
    "Turn",
    "evaluate_feedback",
    "load_feedback_set",
    "step_cue",
]

TURN_KINDS: tuple[str, ...] = ("request", "calmer", "livelier", "keep", "more", "less")
FEEDBACK_SETS: tuple[str, ...] = ("train", "eval", "blind")
#: Intensity step of each step size (s: small, n: normal, l: large).
STEPS: dict[str, float] = {"s": 0.1, "n": 0.2, "l": 0.4}
_DIRECTIONAL = {"calmer", "livelier", "more", "less"}
_SMALL = re.compile(
    r"\b(a (little|bit|touch|tad|smidge|notch|hair|tiny bit)|slightly|somewhat|marginally|ever so slightly|"
    r"a wee bit|just a (little|bit|touch|hair))\b"
)
_LARGE = re.compile(
    r"\b(much|a lot|lots|far|way|massively|hugely|seriously|a great deal|considerably|significantly|"
    r"loads|heaps|right (down|up)|totally|completely)\b"
)
_LEVEL_STEP = {"L1": "s", "L2": "n", "L3": "l", "": "n"}


def step_cue(text: str) -> str:
    """``"s"`` for a small step ("a bit"), ``"l"`` for a large one ("much"), else ``"n"``; a small
    word wins over a large one in the same sentence ("a little less, not much")."""
    t = text.lower()
    if _SMALL.search(t):
        return "s"
    if _LARGE.search(t):
        return "l"
    return "n"


@dataclass(frozen=True)
class FeedbackTurn:
    """One labelled turn of a feedback set."""

    text: str
    kind: str
    step: str  # "s", "n", "l" or "" (request, keep)


@dataclass(frozen=True)
class Turn:
    """What a sentence is as a turn of a conversation.

    Attributes:
        text: the sentence.
        kind: one of :data:`TURN_KINDS`.
        step: "s", "n" or "l" for a directional kind, "" otherwise; ``delta`` its size in intensity.
        confidence: the probability of ``kind``; probabilities: all of them.
    """

    text: str
    kind: str
    step: str
    confidence: float
    probabilities: dict[str, float] = field(default_factory=dict)

    @property
    def delta(self) -> float:
        return STEPS.get(self.step, 0.0)

    @property
    def is_feedback(self) -> bool:
        return self.kind != "request"

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "step": self.step or None,
            "delta": self.delta if self.kind in _DIRECTIONAL else None,
            "confidence": round(self.confidence, 4),
        }


def load_feedback_set(name: str) -> list[FeedbackTurn]:
    """``"train"``, ``"eval"`` or ``"blind"``: the shipped feedback turns."""
    if name not in FEEDBACK_SETS:
        raise RagError(f"Unknown feedback set {name!r}; allowed: {', '.join(FEEDBACK_SETS)}.")
    fname = f"feedback_{name}.txt"
    text = (resources.files("lcpersona") / "data" / "feedback" / fname).read_text(encoding="utf-8")
    out = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split(" ", 2)
        if len(parts) < 3 or parts[0] not in TURN_KINDS or parts[1] not in ("s", "n", "l", "-"):
            raise RagError(f"{fname} line {lineno}: expected '<kind> <s|n|l|-> <text>'. Got {raw!r}.")
        out.append(FeedbackTurn(parts[2].strip(), parts[0], "" if parts[1] == "-" else parts[1]))
    return out


#: A request names a style (or a mode); a sentence that only compares ("quicker", "smoother")
#: is relative, which after a drive is feedback.
_NAMES_STYLE = re.compile(
    r"\b(aggressiv\w*|conservativ\w*|normal\w*|sport\w*|mode|style|usual\w*|regular|standard|ordinar\w*)\b"
)


def training_turns() -> list[FeedbackTurn]:
    """The hand-written training turns plus the RAG set's: its implicit commands outside the
    feedback situations (situations: absolute requests) and its explicit ones that name a style as
    requests, its aggressive / conservative feedback commands as livelier / calmer turns. The RAG
    set's explicit commands that only compare ("make the lane changes quicker") are left out:
    as a first command they ask for a style, after a drive they are feedback."""
    turns = load_feedback_set("train")
    # no sentence of the evaluation sets is trained on (the RAG set shares a few with them)
    held_out = {t.text.lower() for name in ("eval", "blind") for t in load_feedback_set(name)}
    for c in load_rag_dataset(templates=False):  # the hand-written commands (the templates are for the styles)
        if c.text.lower() in held_out:
            continue
        if c.situation == "feedback":
            if c.style in ("aggressive", "conservative"):
                kind = "livelier" if c.style == "aggressive" else "calmer"
                turns.append(FeedbackTurn(c.text, kind, _LEVEL_STEP[c.level]))
        elif c.explicitness == "implicit" or _NAMES_STYLE.search(c.text.lower()):
            turns.append(FeedbackTurn(c.text, "request", ""))
    return turns


C_EMBED = 4.0
C_TFIDF = 10.0
EMBED_WEIGHT = 0.5


class FeedbackRecognizer:
    """Request or feedback, and which way (see the module docstring)."""

    def __init__(
        self, turns: Sequence[FeedbackTurn] | None = None, *, embedder: Embedder | None = None, random_state: int = 0,
        cache_dir: str | None = None,
    ) -> None:  # fmt: skip
        self.turns = list(turns) if turns is not None else training_turns()
        self.embedder = embedder or default_embedder()
        texts = [t.text for t in self.turns]
        vectors = cached_embeddings(texts, self.embedder, "feedback_turns", cache_dir)
        labels = [t.kind for t in self.turns]

        def fit() -> TwoHeads:
            # requests outnumber every feedback kind: the classes are weighed by inverse frequency
            heads = TwoHeads(
                c_embed=C_EMBED, c_tfidf=C_TFIDF, embed_weight=EMBED_WEIGHT, random_state=random_state,
                class_weight="balanced",
            )  # fmt: skip
            return heads.fit(texts, vectors, labels)

        settings = {"c_embed": C_EMBED, "c_tfidf": C_TFIDF, "embed_weight": EMBED_WEIGHT, "class_weight": "balanced"}
        key = model_key(texts, labels, embedder=self.embedder.id, random_state=random_state, **settings)
        self._heads = cached_heads("feedback_heads", key, fit, cache_dir)
        self.classes = self._heads.classes

    def recognise_batch(self, texts: Sequence[str], vectors: np.ndarray | None = None) -> list[Turn]:
        for i, t in enumerate(texts):
            check_command(t, example="that was too abrupt", where=f"command {i + 1}" if len(texts) > 1 else "")
        vec = self.embedder.encode(texts) if vectors is None else vectors
        probs = self._heads.predict_proba(texts, vec)
        out = []
        for text, p in zip(texts, probs, strict=True):
            kind = self.classes[int(np.argmax(p))]
            step = step_cue(text) if kind in _DIRECTIONAL else ""
            out.append(
                Turn(text, kind, step, float(p.max()), {c: float(v) for c, v in zip(self.classes, p, strict=True)})
            )
        return out

    def recognise(self, text: str) -> Turn:
        return self.recognise_batch([text])[0]


def evaluate_feedback(recognizer: FeedbackRecognizer, name: str) -> dict[str, Any]:
    """Accuracy of ``recognizer`` on feedback set ``name`` (``"eval"`` or ``"blind"``): the kind,
    request-vs-feedback, the step where the kind is right and has one, and recall per kind [%]."""
    items = load_feedback_set(name)
    res = recognizer.recognise_batch([t.text for t in items])
    kind_ok = [r.kind == t.kind for r, t in zip(res, items, strict=True)]
    split_ok = [(r.kind == "request") == (t.kind == "request") for r, t in zip(res, items, strict=True)]
    stepped = [(r, t) for r, t in zip(res, items, strict=True) if r.kind == t.kind and t.step]
    recall = {
        k: round(100.0 * float(np.mean([ok for ok, t in zip(kind_ok, items, strict=True) if t.kind == k])), 1)
        for k in TURN_KINDS
        if any(t.kind == k for t in items)
    }
    return {
        "set": name,
        "n": len(items),
        "kind_accuracy": round(100.0 * float(np.mean(kind_ok)), 1),
        "request_vs_feedback": round(100.0 * float(np.mean(split_ok)), 1),
        "step_accuracy": round(100.0 * float(np.mean([r.step == t.step for r, t in stepped])), 1) if stepped else None,
        "recall": recall,
    }
