"""The diagnostics knobs of the ONNX embedder: another graph-optimisation level and a fixed thread
count give the same embeddings up to the kernels' rounding; bad values are one clear error."""

from __future__ import annotations

import numpy as np
import pytest

from lcpersona.errors import RagError
from lcpersona.interpret.retrieval.embedder import ORT_LEVEL_ENV, ORT_THREADS_ENV, OnnxMiniLMEmbedder

TEXTS = ["I'm late for my flight", "My baby is asleep in the back", "Drive a bit more carefully please."]


def test_other_optimisation_levels_and_threads_embed_the_same(monkeypatch: pytest.MonkeyPatch) -> None:
    ref = OnnxMiniLMEmbedder().encode(TEXTS)
    for level in ("disable", "basic", "all"):
        monkeypatch.setenv(ORT_LEVEL_ENV, level)
        monkeypatch.setenv(ORT_THREADS_ENV, "1")
        emb = OnnxMiniLMEmbedder()
        assert emb.threads == 1
        out = emb.encode(TEXTS)
        # unit vectors: a fused or reordered float32 kernel moves a cosine by far less than 1e-3
        # (the int8 weights are the same; only the activations' rounding differs)
        assert np.abs(out - ref).max() < 2e-2, level
        assert np.sum(out * ref, axis=1).min() > 1 - 1e-3, level


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        (ORT_LEVEL_ENV, "fastest", f"{ORT_LEVEL_ENV} must be one of disable, basic, extended, all; got 'fastest'."),
        (ORT_THREADS_ENV, "0", f"{ORT_THREADS_ENV} must be a whole number >= 1; got '0'."),
    ],
)
def test_bad_values_are_refused(monkeypatch: pytest.MonkeyPatch, name: str, value: str, message: str) -> None:
    monkeypatch.setenv(name, value)
    with pytest.raises(RagError) as err:
        OnnxMiniLMEmbedder().encode(TEXTS)
    assert str(err.value) == message
