"""Negations and sarcasm, read by the embedded classifier (MiniLM fine-tuned on the RAG set).

These 20 commands were written before the fine-tuning and the RAG set's negation and sarcasm
sections, and were never trained on: none is within cosine 0.9 of a RAG command (tested below).
The frozen MiniLM with the same heads read 14 of them right; every wrong answer was a negated
"slow" word ("Don't be so careful" -> conservative)."""

from __future__ import annotations

import numpy as np
import pytest

from lcpersona.interpret.model.classifier import EmbeddedClassifier, plain_index
from lcpersona.interpret.model.features import CUE_NAMES, cue_features

PROBES: tuple[tuple[str, str], ...] = (
    ("aggressive", "Don't be so careful."),
    ("aggressive", "Could you possibly drive any slower?"),
    ("aggressive", "Stop being so timid."),
    ("aggressive", "There's no need to be gentle, nobody is on board but me."),
    ("aggressive", "You don't have to hold back today."),
    ("aggressive", "Oh great, another ten minutes behind this lorry. Lovely."),
    ("aggressive", "Wow, my grandmother overtakes faster than this."),
    ("aggressive", "I'm not in the mood for a slow drive."),
    ("conservative", "Don't drive so fast."),
    ("conservative", "Could you possibly change lanes any more abruptly?"),
    ("conservative", "Stop rushing."),
    ("conservative", "I am in no particular hurry, so go easy."),
    ("conservative", "Nice, I almost spilled my coffee again. Thanks."),
    ("conservative", "Please don't overtake like that again."),
    ("conservative", "No need to race, we're early."),
    ("conservative", "That was not a gentle lane change."),
    ("normal", "Neither too quick nor too lazy, please."),
    ("normal", "Don't change anything, this is fine."),
    ("normal", "Neither rushed nor sluggish, just normal."),
    ("normal", "No special requests today."),
)


def test_the_probes_are_not_in_the_training_set() -> None:
    index = plain_index()
    q = index.embedder.encode([t for _, t in PROBES])
    assert float((q @ index.vectors.T).max()) < 0.9


def test_negations_and_sarcasm(embedded: EmbeddedClassifier) -> None:
    res = embedded.classify_batch([t for _, t in PROBES])
    wrong = [(t, want, r.style) for (want, t), r in zip(PROBES, res, strict=True) if r.style != want]
    assert len(wrong) <= 3, wrong  # 17 of 20 (the frozen MiniLM: 14); the misses are in docs/interpretation.md
    assert not any(r.uncertain for r in res)


@pytest.mark.parametrize(
    ("sarcastic", "plain", "cue"),
    [
        ("Could you possibly drive any slower?", "Could you drive a bit slower?", "slow"),
        ("Could you be any more careful?", "Could you be more careful?", "slow"),
    ],
)
def test_the_rhetorical_any_slower_is_a_complaint(sarcastic: str, plain: str, cue: str) -> None:
    """The rule's minimal pairs: with "any" in a question the cue is a complaint about slowness."""
    f = dict(zip(CUE_NAMES, cue_features([sarcastic, plain]).T, strict=True))
    assert f["too_slow"].tolist() == [1.0, 0.0] and f[cue].tolist() == [0.0, 1.0]


@pytest.mark.parametrize("text", ["Can you go any faster?", "Don't go any slower.", "Could you go any slower."])
def test_the_rhetorical_rule_stays_out_of_requests(text: str) -> None:
    """ "any faster?" is read as the request it usually is; a negation or a statement is no question."""
    f = dict(zip(CUE_NAMES, cue_features([text])[0], strict=True))
    assert f["too_slow"] == 0.0 and np.sum(list(f.values())) == 1.0


@pytest.mark.parametrize(
    ("with_cue", "without", "name"),
    [
        ("Drive fast.", "Drive.", "fast"),
        ("Don't drive fast.", "Drive fast.", "not_fast"),
        ("That was too slow.", "That was slow.", "too_slow"),
        ("These slow trucks!", "Slow down, trucks ahead!", "too_slow"),
        ("Not so fast, but steady.", "Steady.", "not_fast"),
        # words that only start like a cue are no cue
        ("Go hard.", "There's hardly any traffic.", "fast"),
        ("I'm late.", "I'll call them later.", "fast"),
        ("Take it easy.", "We're heading east.", "slow"),
        ("The pain is bad today.", "The painting is on the back seat.", "slow"),
        ("I need a nap.", "Pass me a napkin.", "slow"),
    ],
)
def test_each_cue_rule_as_a_minimal_pair(with_cue: str, without: str, name: str) -> None:
    f = dict(zip(CUE_NAMES, cue_features([with_cue, without]).T, strict=True))
    assert f[name].tolist() == [1.0, 0.0]
