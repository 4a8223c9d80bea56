"""The default ONNX int8 embedder against the sentence-transformers one, and the numpy-only
compiled heads against scikit-learn's, with their caches."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from lcpersona.errors import RagError
from lcpersona.interpret.model.classifier import EmbeddedClassifier
from lcpersona.interpret.model.features import cue_features
from lcpersona.interpret.model.heads import CUE_WEIGHT, CompiledHeads, TwoHeads, cached_heads
from lcpersona.interpret.retrieval.dataset import load_eval_set, load_rag_dataset
from lcpersona.interpret.retrieval.embedder import MiniLMEmbedder, OnnxMiniLMEmbedder, default_embedder

ODD = ["", "   x", "Ünïcödé straße, bitte", "a", "?!", "drive " * 200]


def test_the_default_embedder_is_the_onnx_one_and_a_bad_choice_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("LCPERSONA_EMBEDDER", raising=False)
    assert isinstance(default_embedder(), OnnxMiniLMEmbedder)
    monkeypatch.setenv("LCPERSONA_EMBEDDER", "torch")
    assert isinstance(default_embedder(), MiniLMEmbedder)
    monkeypatch.setenv("LCPERSONA_EMBEDDER", "bert")
    with pytest.raises(RagError, match=r"^Unknown embedder 'bert' in LCPERSONA_EMBEDDER; allowed: onnx, torch\.$"):
        default_embedder()


@pytest.mark.slow
def test_onnx_vectors_match_sentence_transformers() -> None:
    texts = [c.text for c in load_rag_dataset()[::5]] + ODD[1:]
    a = OnnxMiniLMEmbedder().encode(texts)
    b = MiniLMEmbedder().encode(texts)
    assert a.shape == b.shape == (len(texts), 384) and a.dtype == np.float32
    assert np.allclose(np.linalg.norm(a, axis=1), 1.0, atol=1e-5)
    cos = (a * b).sum(axis=1)
    assert cos.min() >= 0.99 and cos.mean() >= 0.998, (cos.min(), cos.mean())
    # batching and padding do not change a sentence's vector
    one = OnnxMiniLMEmbedder(batch_size=1).encode(texts[:20])
    assert np.abs(one - a[:20]).max() < 1e-4


def test_compiled_heads_give_scikit_learns_probabilities(embedded: EmbeddedClassifier, tmp_path: Path) -> None:
    items = embedded.items
    texts = [c.text for c in items]
    heads = TwoHeads(c_embed=4.0, c_tfidf=10.0, embed_weight=0.5).fit(
        texts, embedded.index.vectors, [c.style for c in items], extra=CUE_WEIGHT * cue_features(texts)
    )
    compiled = CompiledHeads.from_heads(heads)
    probe = texts[::3] + [c.text for s in ("explicit", "implicit") for c in load_eval_set(s)] + ODD
    vec = embedded.embedder.encode(probe)
    ex = CUE_WEIGHT * cue_features(probe)
    assert (
        np.abs(compiled.predict_proba(probe, vec, extra=ex) - heads.predict_proba(probe, vec, extra=ex)).max() < 1e-12
    )
    again = CompiledHeads.load(compiled.save(tmp_path / "h.npz"))
    assert np.abs(again.predict_proba(probe, vec, extra=ex) - compiled.predict_proba(probe, vec, extra=ex)).max() == 0
    assert again.classes == heads.classes == ["aggressive", "conservative", "normal"]


def test_cached_heads_fit_once_and_refit_when_stale_or_damaged(embedded: EmbeddedClassifier, tmp_path: Path) -> None:
    texts = [c.text for c in embedded.items][::8]  # all three styles
    labels = [c.style for c in embedded.items][::8]
    calls = {"n": 0}

    def fit() -> TwoHeads:
        calls["n"] += 1
        return TwoHeads(c_embed=1.0, c_tfidf=1.0, embed_weight=0.5).fit(texts, embedded.index.vectors[::8], labels)

    key = {"data": "x", "embedder": "e"}
    first = cached_heads("h", key, fit, tmp_path)
    second = cached_heads("h", key, fit, tmp_path)
    assert calls["n"] == 1 and second.classes == first.classes
    cached_heads("h", {**key, "data": "y"}, fit, tmp_path)  # stale key: refit
    assert calls["n"] == 2
    (npz,) = tmp_path.glob("h-*.npz")
    npz.write_bytes(npz.read_bytes()[:100])  # torn
    cached_heads("h", {**key, "data": "y"}, fit, tmp_path)
    assert calls["n"] == 3
    (meta,) = tmp_path.glob("h-*.json")
    assert json.loads(meta.read_text())["format"] == CompiledHeads.FORMAT
    cached_heads("h", key, fit, "/proc/lcpersona-cache")  # unwritable: fits, classifies, warns
    assert calls["n"] == 4
