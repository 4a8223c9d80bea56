"""Rule 6 of the abstention (lcpersona.interpret.model.offtopic): in-car requests that say nothing about the
driving are refused, driving commands are not. The 30 probes were written before the model and
are never trained on; the reference set it is fitted on is data/rag/src/offtopic.txt."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from lcpersona.cli import app
from lcpersona.interpret.model.classifier import EmbeddedClassifier
from lcpersona.interpret.model.heads import CompiledHeads, TwoHeads
from lcpersona.interpret.model.offtopic import DomainChecks, OffTopicCheck, load_offtopic, names_the_driving
from lcpersona.interpret.retrieval.dataset import EVAL_SETS, HOLDOUT, load_eval_set, load_rag_dataset
from lcpersona.interpret.retrieval.index import RagIndex

PROBES = [
    "Could you put on some jazz?", "Skip this song, I hate it.", "Make it a bit warmer in here.",
    "Can you crack the window on my side?", "Call my sister.", "Read me my new messages.",
    "What's the capital of Australia?", "Remind me to buy milk later.", "Turn the fan down, it's noisy.",
    "Switch the radio to the news.", "Is there a podcast about history you can play?",
    "Dim the screen, it's too bright.", "Heat up my seat please.", "Close the sunroof.", "Tell me a joke.",
    "How many calories are in a banana?", "Send a text to Tom saying I'll be there soon.", "Turn the volume up.",
    "Pause the audiobook.", "Set the air conditioning to twenty degrees.", "What's on my calendar tomorrow?",
    "Open the glovebox.", "Switch on the reading light in the back.", "Who won the football last night?",
    "Change the language of the display to English.", "Defrost the rear window.",
    "Connect my phone via Bluetooth.", "What time is it in Tokyo?", "Play the next episode.",
    "Lower the temperature a little.",
]  # fmt: skip


def test_the_probes_are_not_in_the_reference_set() -> None:
    from lcpersona.interpret.retrieval.embedder import default_embedder

    emb = default_embedder()
    cos = emb.encode(PROBES) @ emb.encode(load_offtopic()).T
    assert len(PROBES) == 30 and len(load_offtopic()) == 84
    assert float(cos.max()) < 0.95  # no probe is a copy of a reference request


def test_in_car_requests_are_refused_and_driving_commands_are_not(embedded: EmbeddedClassifier) -> None:
    res = embedded.classify_batch(PROBES)
    refused = [r for r in res if r.uncertain]
    assert len(refused) >= 17, [r.text for r in res if not r.uncertain]  # measured: 18 of 30 (2 before rule 6)
    assert all((r.style, r.level, r.confidence) == ("normal", "L2", 0.0) for r in refused)
    assert sum(r.reason.startswith("not about the driving (reads as an in-car request") for r in refused) >= 15
    # no command of the shipped evaluation sets is refused by it
    for s in (*EVAL_SETS, HOLDOUT, "independent"):
        out = embedded.classify_batch([c.text for c in load_eval_set(s)])
        assert [r.text for r in out if r.reason.startswith("not about the driving")] == (
            ["Popping to the supermarket."] if s == "independent" else []
        ), s


@pytest.mark.parametrize(
    ("request_", "driving"),
    [
        ("Turn on the seat heating.", "Turn on the sporty driving."),
        ("Call my wife.", "Call my wife, and drive faster."),
        ("Open the window a bit.", "Open the window and slow down, I feel sick."),
    ],
)
def test_a_style_cue_word_keeps_a_command_about_the_driving(
    embedded: EmbeddedClassifier, request_: str, driving: str
) -> None:
    a, b = embedded.classify_batch([request_, driving])
    assert a.uncertain and a.reason.startswith("not about the driving")
    assert not b.uncertain and b.style != "normal"
    assert names_the_driving([request_, driving]).tolist() == [False, True]


def test_the_threshold_is_the_rag_sets_own_995_quantile(embedded: EmbeddedClassifier) -> None:
    off = embedded.checks.offtopic
    assert off.threshold == pytest.approx(0.612, abs=0.01) and off.recall == pytest.approx(0.583, abs=0.03)
    # refitted from scratch (not from the cache) it gives the same threshold: the fit is deterministic
    # on the hand-written commands (DomainChecks leaves the template expansions out)
    items = load_rag_dataset()
    own = np.array([c.provenance == "hand-written" for c in items])
    texts = [c.text for c, keep in zip(items, own, strict=True) if keep]
    again = OffTopicCheck.fit(texts, embedded.domain.vectors[own], embedded.domain.embedder)
    assert again.threshold == pytest.approx(off.threshold, abs=1e-9)


def test_rule_6_is_asked_only_about_commands_inside_the_domain(plain: RagIndex) -> None:
    checks = DomainChecks(plain)
    text = "The capital of France is Paris."
    assert checks.reasons([text], plain.embedder.encode([text]))[0].startswith("outside the domain")
    assert checks._off is None  # the off-topic model was not even loaded
    text = "Play some jazz for me."
    assert checks.reasons([text], plain.embedder.encode([text]))[0].startswith("not about the driving")
    assert checks._off is not None


def test_binary_compiled_heads_equal_the_fitted_ones() -> None:
    rng = np.random.default_rng(0)
    texts = [f"play song {i}" for i in range(20)] + [f"drive faster {i}" for i in range(20)]
    vec = rng.normal(size=(40, 8))
    y = ["other"] * 20 + ["driving"] * 20
    heads = TwoHeads(c_embed=1.0, c_tfidf=1.0, embed_weight=0.5).fit(texts, vec, y)
    compiled = CompiledHeads.from_heads(heads)
    probe = ["play song 99", "drive faster now", "something else"]
    v = rng.normal(size=(3, 8))
    assert compiled.predict_proba(probe, v) == pytest.approx(heads.predict_proba(probe, v), abs=1e-9)


def test_an_off_topic_turn_leaves_the_passenger_profile_alone(tmp_path: Path) -> None:
    env = {"LCPERSONA_CACHE": str(tmp_path)}  # (the tuned model: LCPERSONA_MODELS, tests/conftest.py)
    runner = CliRunner()
    first = runner.invoke(app, ["classify", "Drive extremely carefully.", "--passenger", "zoe", "--json"], env=env)
    assert first.exit_code == 0, first.output
    res = runner.invoke(app, ["classify", "Play some jazz for me.", "--passenger", "zoe", "--json"], env=env)
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)["passenger"]
    assert out["uncertain"] is True and out["reason"].startswith("not about the driving")
    assert out["before"] == out["after"] == {"style": "conservative", "intensity": pytest.approx(0.9)}
