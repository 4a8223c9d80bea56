"""Shared, expensive fixtures of the RAG tests (the MiniLM model loads once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lcpersona.interpret.model.classifier import EmbeddedClassifier, plain_index
from lcpersona.interpret.retrieval.index import RagIndex


@pytest.fixture(scope="session")
def index_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("rag-index")


@pytest.fixture(scope="session")
def embedded(index_dir: Path) -> EmbeddedClassifier:
    return EmbeddedClassifier(cache_dir=str(index_dir))


@pytest.fixture(scope="session")
def plain(index_dir: Path) -> RagIndex:
    """The RAG set indexed with the frozen MiniLM (the paper's retrieval)."""
    return plain_index(cache_dir=str(index_dir))
