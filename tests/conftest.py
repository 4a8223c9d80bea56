"""Test-wide settings."""

from __future__ import annotations

import os

import pytest

from lcpersona.cache import default_cache_dir

# Derived model files (the fine-tuned MiniLM, optimised ONNX graphs) depend only on the data and the
# code: every test, and every process a test starts, shares the user's copy even where a test gives
# itself an empty LCPERSONA_CACHE, so the one-time fine-tuning runs once, not once per test folder.
os.environ.setdefault("LCPERSONA_MODELS", str(default_cache_dir()))


def pytest_configure(config: pytest.Config) -> None:
    """With ``-n`` (pytest-xdist), the controller fine-tunes MiniLM on the RAG set once before the
    workers start, on a free machine: otherwise the first test of each worker that needs it would wait
    for the other's build (the cache's lock) inside its own time limit."""
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    if config.option.collectonly:
        return
    from lcpersona.interpret.model.classifier import tuned_style_embedder
    from lcpersona.interpret.retrieval.dataset import load_rag_dataset

    tuned_style_embedder(load_rag_dataset())
