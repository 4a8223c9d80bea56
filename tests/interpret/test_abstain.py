"""Abstention: text that is not an English driving request gets uncertain: true, a reason and the
safe default (normal L2, confidence 0); minimal pairs show each rule firing on its cue only."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lcpersona.cli import app
from lcpersona.interpret.feedback import FEEDBACK_SETS, load_feedback_set
from lcpersona.interpret.model.classifier import EmbeddedClassifier
from lcpersona.interpret.retrieval.dataset import EVAL_SETS, HOLDOUT, load_eval_set, load_rag_dataset
from lcpersona.interpret.retrieval.index import RagIndex
from lcpersona.interpret.rules.abstain import check_text


@pytest.mark.parametrize(
    ("english", "other", "reason"),
    [
        ("I'm in a hurry, drive faster please.", "Ich habe es eilig, fahr bitte schneller.", "looks like German"),
        ("Slow down, the baby is asleep.", "Fahr bitte langsamer, das Baby schläft.", "looks like German"),
        ("I'm late, faster please.", "Je suis en retard, vite s'il vous plaît.", "looks like French"),
        ("I'm in a rush, faster please.", "Tengo prisa, más rápido por favor.", "looks like Spanish"),
        ("I'm in a hurry, faster please.", "Ho fretta, più veloce per favore.", "looks like Italian"),
        ("I'm in a hurry, drive faster.", "Ik heb haast, rijd sneller alsjeblieft.", "looks like Dutch"),
        ("I'm in a hurry, faster please.", "Estou com pressa, mais rápido por favor.", "looks like Portuguese"),
        ("I'm in a hurry.", "我很着急。", "unsupported script (CJK)"),
        ("I'm in a hurry.", "Я очень спешу.", "unsupported script (CYRILLIC)"),
        ("Drive faster.", "Drive\x00 faster.", "control characters"),
        ("Drive faster!", "!!! ??? ...", "no words to interpret"),
    ],
)
def test_minimal_pairs(english: str, other: str, reason: str) -> None:
    assert check_text(english) == ""
    assert reason in check_text(other)


def test_no_shipped_command_is_refused_by_the_input_rules() -> None:
    sets = [c.text for c in load_rag_dataset()]
    sets += [c.text for s in (*EVAL_SETS, HOLDOUT) for c in load_eval_set(s)]
    sets += [t.text for s in FEEDBACK_SETS for t in load_feedback_set(s)]
    assert [t for t in sets if check_text(t)] == []
    # English words that are function words elsewhere do not trip it
    for text in ("Drive as fast as allowed.", "I don't want to die.", "Plus, go a bit faster.", "c'mon c'mon"):
        assert check_text(text) == "", text


def test_the_embedded_interpreter_abstains_out_of_domain(embedded: EmbeddedClassifier) -> None:
    res = embedded.classify_batch(["The capital of France is Paris.", "asdkjh qwe zzzt", "I'm late for my flight"])
    assert [r.uncertain for r in res] == [True, True, False]
    assert res[0].reason.startswith("outside the domain (best cosine to the RAG commands 0.")
    assert (res[0].style, res[0].level, res[0].confidence) == ("normal", "L2", 0.0)
    assert res[2].style == "aggressive" and res[2].reason == ""
    # the threshold is the RAG set's own 0.5 % quantile, so the evaluation sets are not refused
    for s in (*EVAL_SETS, HOLDOUT):
        refused = [r.text for r in embedded.classify_batch([c.text for c in load_eval_set(s)]) if r.uncertain]
        assert refused == [], (s, refused)


def test_low_memory_holds_one_model_and_answers_the_same(embedded: EmbeddedClassifier, index_dir: Path) -> None:
    """The CLI's single command: the tuned MiniLM is released before the frozen domain check loads,
    and the frozen one after it; every answer is the same as with both models held."""
    lean = EmbeddedClassifier(cache_dir=str(index_dir), low_memory=True)
    texts = ["The capital of France is Paris.", "I'm late for my flight", "asdkjh qwe zzzt", "Take it easy, please."]
    for text in texts:
        a = lean.classify(text)
        if a.uncertain:  # the frozen check ran: neither model is left loaded
            assert lean.embedder._session is None and lean.domain.embedder._session is None  # type: ignore[attr-defined]
        b = embedded.classify(text)  # (the frozen embedder is shared: this loads it again)
        assert (a.style, a.level, a.uncertain, a.reason) == (b.style, b.level, b.uncertain, b.reason), text
        assert a.confidence == pytest.approx(b.confidence, abs=1e-6)
    assert embedded.low_memory is False and lean.embedder._session is not None  # type: ignore[attr-defined]


@pytest.mark.parametrize("text", ["我很着急", "Fahr bitte schneller, ich bin spät dran.", "\x01\x02\x03", "???"])
def test_classify_json_says_uncertain(text: str, index_dir: Path) -> None:
    res = CliRunner().invoke(app, ["classify", text, "--json"], env={"LCPERSONA_CACHE": str(index_dir)})
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["uncertain"] is True and out["reason"] and out["style"] == "normal" and out["confidence"] == 0.0
    text_out = CliRunner().invoke(app, ["classify", text], env={"LCPERSONA_CACHE": str(index_dir)}).stdout
    assert "uncertain: " in text_out and "(the safe default: normal L2)" in text_out


def test_an_llm_backend_is_not_asked_about_unreadable_text(embedded: EmbeddedClassifier, plain: RagIndex) -> None:
    import httpx

    from lcpersona.interpret.llm.backends import OpenAIBackend
    from lcpersona.interpret.llm.classifier import LLMClassifier

    calls: list[bytes] = []

    def handler(request: httpx.Request) -> httpx.Response:  # the error path's stand-in server
        calls.append(request.content)
        content = '{"style": "aggressive", "level": "L2", "confidence": 0.9, "rationale": "x"}'
        return httpx.Response(200, json={"choices": [{"message": {"content": content}}]})

    b = OpenAIBackend("http://llm.test/v1", "m", transport=httpx.MockTransport(handler), schema_format="json_object")
    clf = LLMClassifier(b, index=embedded.index)
    res = clf.classify("Ich bin spät dran, fahr bitte schneller.")
    assert res.uncertain and "German" in res.reason and res.style == "normal" and calls == []
    assert not clf.classify("I'm late for my flight").uncertain and len(calls) == 1
    # rules 5 and 6 run on the frozen vectors the prompt's retrieval computes: the LLM is not asked either
    rag = LLMClassifier(b, index=plain)
    off = [rag.classify(t) for t in ("The capital of France is Paris.", "Play some jazz for me.")]
    assert [r.reason.split(" (")[0] for r in off] == ["outside the domain", "not about the driving"]
    assert all(r.uncertain and r.style == "normal" for r in off) and len(calls) == 1
    assert rag.classify("My baby is asleep in the back.").style == "aggressive" and len(calls) == 2
