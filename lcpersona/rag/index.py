"""A FAISS inner-product index over the RAG dataset, saved with the dataset hash and the
embedder id, and rebuilt automatically when either changed."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.errors import RagError
from lcpersona.rag.dataset import Command, dataset_hash
from lcpersona.rag.embedder import Embedder, Matrix

__all__ = ["Hit", "RagIndex", "default_cache_dir"]


def default_cache_dir() -> Path:
    """``$LCPERSONA_CACHE`` or ``~/.cache/lcpersona``."""
    return Path(os.environ.get("LCPERSONA_CACHE", Path.home() / ".cache" / "lcpersona"))


@dataclass(frozen=True)
class Hit:
    """One retrieved example: the command and its cosine similarity to the query."""

    command: Command
    score: float


class RagIndex:
    """Normalised embeddings of the dataset in a ``faiss.IndexFlatIP`` (exact cosine search)."""

    def __init__(self, items: Sequence[Command], vectors: Matrix, embedder: Embedder, *, rebuilt: bool) -> None:
        import faiss

        if len(items) != len(vectors):
            raise RagError(f"{len(items)} commands but {len(vectors)} vectors.")
        self.items = list(items)
        self.vectors = vectors
        self.embedder = embedder
        self.rebuilt = rebuilt
        self.index: Any = faiss.IndexFlatIP(vectors.shape[1])
        self.index.add(vectors)

    @property
    def hash(self) -> str:
        return dataset_hash(self.items)

    @classmethod
    def build(cls, items: Sequence[Command], embedder: Embedder) -> RagIndex:
        return cls(items, embedder.encode([c.text for c in items]), embedder, rebuilt=True)

    @classmethod
    def load_or_build(
        cls, items: Sequence[Command], embedder: Embedder, cache_dir: str | Path | None = None
    ) -> RagIndex:
        """Load the saved index when its dataset hash and embedder id match, else build and save it."""
        import faiss

        d = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        meta_path, index_path = d / "rag_index.json", d / "rag_index.faiss"
        want = {"dataset_hash": dataset_hash(items), "embedder": embedder.id, "n": len(items), "dim": embedder.dim}
        if meta_path.exists() and index_path.exists():
            try:
                meta = json.loads(meta_path.read_text())
            except json.JSONDecodeError:
                meta = {}
            if meta == want:
                stored = faiss.read_index(str(index_path))
                vectors = np.ascontiguousarray(stored.reconstruct_n(0, stored.ntotal), dtype=np.float32)
                return cls(items, vectors, embedder, rebuilt=False)
        index = cls.build(items, embedder)
        d.mkdir(parents=True, exist_ok=True)
        tmp = index_path.with_name(index_path.name + ".tmp")
        faiss.write_index(index.index, str(tmp))
        tmp.replace(index_path)
        meta_path.write_text(json.dumps(want))
        return index

    def search(self, queries: Matrix, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(scores, ids), each (n_queries, k)."""
        scores, ids = self.index.search(np.ascontiguousarray(queries, dtype=np.float32), k)
        return scores, ids

    def retrieve(self, query_vector: Matrix, k: int = 3) -> list[Hit]:
        scores, ids = self.search(query_vector.reshape(1, -1), k)
        return [Hit(self.items[int(i)], float(s)) for s, i in zip(scores[0], ids[0], strict=True) if i >= 0]
