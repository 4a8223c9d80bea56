"""A FAISS inner-product index over the RAG dataset, saved with the dataset hash and the
embedder id, and rebuilt automatically when either changed."""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.cache import default_cache_dir, warn_not_cached
from lcpersona.errors import OutputError, RagError
from lcpersona.files import atomic_path, atomic_write_text, prepare_output_dir
from lcpersona.interpret.retrieval.dataset import Command, dataset_hash
from lcpersona.interpret.retrieval.embedder import Embedder, Matrix, embedder_tag

__all__ = ["Hit", "RagIndex"]

log = logging.getLogger(__name__)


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
        tag = embedder_tag(embedder)
        meta_path, index_path = d / f"rag_index-{tag}.json", d / f"rag_index-{tag}.faiss"
        want = {"dataset_hash": dataset_hash(items), "embedder": embedder.id, "n": len(items), "dim": embedder.dim}
        cached = _read_cached(meta_path, index_path, want)
        if cached is not None:
            return cls(items, cached, embedder, rebuilt=False)
        index = cls.build(items, embedder)
        try:
            prepare_output_dir(d, what="cache folder")
            # the index first, its metadata last: metadata on disk always describes a complete index
            meta_path.unlink(missing_ok=True)
            with atomic_path(index_path) as tmp:
                faiss.write_index(index.index, str(tmp))
            atomic_write_text(meta_path, json.dumps(want))
        except (OutputError, OSError, RuntimeError) as exc:  # FAISS raises RuntimeError on a full disk
            # an unwritable cache costs the next start a rebuild, nothing else
            warn_not_cached("RAG index", exc)
        return index

    def search(self, queries: Matrix, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(scores, ids), each (n_queries, k)."""
        scores, ids = self.index.search(np.ascontiguousarray(queries, dtype=np.float32), k)
        return scores, ids

    def retrieve(self, query_vector: Matrix, k: int = 3) -> list[Hit]:
        scores, ids = self.search(query_vector.reshape(1, -1), k)
        return [Hit(self.items[int(i)], float(s)) for s, i in zip(scores[0], ids[0], strict=True) if i >= 0]


def _read_cached(meta_path: Path, index_path: Path, want: dict[str, Any]) -> Matrix | None:
    """The cached vectors when the cache is complete and matches ``want``; None when it is
    missing, stale, torn or unreadable (the caller rebuilds it)."""
    import faiss

    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if meta != want:
        return None
    try:
        stored = faiss.read_index(str(index_path))
    except (RuntimeError, OSError):  # a truncated or corrupt file: FAISS raises RuntimeError
        log.warning("the cached RAG index %s is damaged; rebuilding it", index_path)
        return None
    if stored.ntotal != want["n"] or stored.d != want["dim"]:
        return None
    vectors = np.ascontiguousarray(stored.reconstruct_n(0, stored.ntotal), dtype=np.float32)
    if not np.all(np.isfinite(vectors)):
        return None
    return vectors
