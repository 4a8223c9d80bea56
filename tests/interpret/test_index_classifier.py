"""The FAISS index (staleness), retrieval, and the embedded classifier's accuracy and speed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lcpersona.errors import RagError
from lcpersona.interpret.accuracy import evaluate_set
from lcpersona.interpret.model.classifier import EmbeddedClassifier, ZeroShotEmbeddingClassifier, intensity_cue
from lcpersona.interpret.model.features import CUE_NAMES, cue_features
from lcpersona.interpret.retrieval.dataset import EVAL_SETS, load_eval_set, load_rag_dataset
from lcpersona.interpret.retrieval.embedder import embedder_tag
from lcpersona.interpret.retrieval.index import RagIndex

#: The paper's accuracies (97 / 93 / 88 %), except where that is within two commands of today's
#: figure: on 80 commands one command is 1.25 points, and the embeddings' last digits differ between
#: CPUs (docs/interpretation.md), so explicit's bar is two commands below its measured 78 of 80 (97.5 %, which
#: the README reports; the paper's 97 % is one command from it).
TARGETS = {"explicit": 95.0, "mixed": 93.0, "implicit": 88.0}


def test_index_is_saved_with_hash_and_embedder_and_rebuilt_when_stale(
    embedded: EmbeddedClassifier, tmp_path: Path
) -> None:
    items = load_rag_dataset()
    first = RagIndex.load_or_build(items, embedded.embedder, tmp_path)
    meta_path = tmp_path / f"rag_index-{embedder_tag(embedded.embedder)}.json"  # one cache per embedder
    meta = json.loads(meta_path.read_text())
    assert meta == {"dataset_hash": first.hash, "embedder": embedded.embedder.id, "n": len(items), "dim": 384}
    again = RagIndex.load_or_build(items, embedded.embedder, tmp_path)
    assert first.rebuilt and not again.rebuilt
    assert np.allclose(again.vectors, first.vectors)
    smaller = RagIndex.load_or_build(items[:-5], embedded.embedder, tmp_path)
    assert smaller.rebuilt and smaller.index.ntotal == len(items) - 5
    meta = json.loads(meta_path.read_text())
    meta["embedder"] = "some other model"
    meta_path.write_text(json.dumps(meta))
    assert RagIndex.load_or_build(items[:-5], embedded.embedder, tmp_path).rebuilt


def test_vectors_are_normalised_and_retrieval_is_cosine(embedded: EmbeddedClassifier) -> None:
    norms = np.linalg.norm(embedded.index.vectors, axis=1)
    assert np.allclose(norms, 1.0, atol=1e-5)
    hits = embedded.retrieve("Please drive more aggressively.")
    assert (len(hits) == 3 and hits[0].command.text == "Please drive aggressively.") or hits[0].score > 0.9
    assert hits[0].score >= hits[1].score >= hits[2].score


@pytest.mark.parametrize("name", EVAL_SETS)
def test_embedded_default_meets_the_accuracy_targets(name: str, embedded: EmbeddedClassifier) -> None:
    row = evaluate_set(name, load_eval_set(name), embedded.classify_batch, backend="embedded", mode="supervised")
    assert row.accuracy >= TARGETS[name], row.confusion
    assert int(row.confusion.to_numpy().sum()) == 80


def test_rag_beats_zero_shot(embedded: EmbeddedClassifier, plain: RagIndex) -> None:
    zs = ZeroShotEmbeddingClassifier(plain.embedder)
    ev = load_eval_set("implicit")
    a = evaluate_set("implicit", ev, zs.classify_batch, backend="embedded", mode="zero-shot").accuracy
    b = evaluate_set("implicit", ev, embedded.classify_batch, backend="embedded", mode="supervised").accuracy
    assert b > a + 10


def test_classifier_is_deterministic_and_explains(embedded: EmbeddedClassifier) -> None:
    a = embedded.classify("I'm late for my flight")
    b = embedded.classify("I'm late for my flight")
    assert (a.style, a.level, a.confidence) == (b.style, b.level, b.confidence)
    assert a.style == "aggressive" and a.backend == "embedded (supervised)"
    assert len(a.retrieved) == 3 and sum(a.probabilities.values()) == pytest.approx(1.0)
    assert embedded.classify("My baby is asleep in the back").style == "conservative"
    with pytest.raises(RagError, match="The command is empty"):
        embedded.classify("   ")


def test_cues_handle_negation_and_complaints() -> None:
    f = dict(zip(CUE_NAMES, cue_features(["Don't drive so fast."])[0], strict=True))
    assert f["not_fast"] == 1 and f["fast"] == 0
    f = dict(zip(CUE_NAMES, cue_features(["That was too abrupt, less caution, more speed"])[0], strict=True))
    assert f["not_slow"] == 1 and f["fast"] == 1 and f["slow"] == 1
    f = dict(zip(CUE_NAMES, cue_features(["These slow trucks!", "way too slow"])[1], strict=True))
    assert f["too_slow"] == 1
    assert intensity_cue("a bit faster") == "L1" and intensity_cue("as fast as possible") == "L3"
    assert intensity_cue("faster") == ""
