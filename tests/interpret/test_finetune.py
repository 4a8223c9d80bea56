"""Fine-tuning MiniLM (lcpersona.interpret.model.finetune): it learns, its ONNX export computes what the torch
model computes (padded batches included), it is cached by its training data, and bad input is
refused with a clear message."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lcpersona.errors import RagError
from lcpersona.interpret.model.finetune import export_onnx, fine_tune, tuned_embedder, tuning_key
from lcpersona.interpret.retrieval.dataset import load_rag_dataset
from lcpersona.interpret.retrieval.embedder import OnnxMiniLMEmbedder

PROBE = ["Go.", "I'm late for my flight, please hurry up as much as you safely can on this motorway.", "ok"]


@pytest.fixture(scope="module")
def small() -> tuple[list[str], list[str]]:
    items = load_rag_dataset()
    picked = items[:24] + [c for c in items if c.style == "conservative"][:24]  # 48: 3 batches an epoch
    return [c.text for c in picked], [c.style for c in picked]


@pytest.mark.slow
def test_tuning_moves_the_embedding_and_the_export_matches_torch(
    small: tuple[list[str], list[str]], tmp_path: Path
) -> None:
    texts, labels = small
    steps: list[int] = []
    model = fine_tune(texts, labels, progress=lambda done, total, _s: steps.append(total - done))
    assert steps[-1] == 0 and len(steps) == 4 * 3  # epochs x batches, every step reported
    onnx = OnnxMiniLMEmbedder(model_path=export_onnx(model, tmp_path / "m.onnx"), ident="test")
    ref = model.encode(PROBE, normalize_embeddings=True)
    got = onnx.encode(PROBE)  # one padded batch
    assert np.allclose((got * ref).sum(axis=1), 1.0, atol=1e-5)
    base = OnnxMiniLMEmbedder().encode(PROBE)
    assert float((got * base).sum(axis=1).min()) < 0.999  # the tuning changed the embedding


@pytest.mark.slow
def test_the_tuned_model_is_cached_by_its_training_data(small: tuple[list[str], list[str]], tmp_path: Path) -> None:
    texts, labels = small
    calls: list[int] = []
    first = tuned_embedder(texts, labels, cache_dir=tmp_path, progress=lambda d, t, s: calls.append(d))
    assert calls and Path(str(first.model_path)).parent == tmp_path / "tuned"
    n = len(calls)
    again = tuned_embedder(texts, labels, cache_dir=tmp_path, progress=lambda d, t, s: calls.append(d))
    assert len(calls) == n and again.model_path == first.model_path and again.id == first.id  # not tuned again
    assert np.allclose(again.encode(PROBE), first.encode(PROBE))
    assert tuning_key(texts, labels, 0) != tuning_key(texts[:-1], labels[:-1], 0)


def test_one_class_is_refused() -> None:
    with pytest.raises(RagError, match="at least 2 classes; got 1"):
        fine_tune(["a", "b"], ["normal", "normal"])
