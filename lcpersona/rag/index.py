"""A FAISS inner-product index over the RAG dataset, saved with the dataset hash and the
embedder id, and rebuilt automatically when either changed."""

from __future__ import annotations

import json
import logging
import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.errors import OutputError, RagError
from lcpersona.files import atomic_path, atomic_write_text, prepare_output_dir
from lcpersona.rag.dataset import Command, dataset_hash
from lcpersona.rag.embedder import Embedder, Matrix

__all__ = ["Hit", "RagIndex", "cached", "cached_embeddings", "default_cache_dir", "embedder_tag", "model_cache_dir"]

log = logging.getLogger(__name__)


def embedder_tag(embedder: Embedder | str) -> str:
    """A short name of the embedder (or of its id) for cache file names: each embedder keeps its
    own caches."""
    import hashlib

    ident = embedder if isinstance(embedder, str) else embedder.id
    return hashlib.sha256(ident.encode()).hexdigest()[:8]


def default_cache_dir() -> Path:
    """``$LCPERSONA_CACHE`` or ``~/.cache/lcpersona``."""
    return Path(os.environ.get("LCPERSONA_CACHE", Path.home() / ".cache" / "lcpersona"))


_WARNED: set[str] = set()


def warn_not_cached(what: str, reason: object) -> None:
    """Say once per process that the cache cannot be written (then each artefact is built in
    memory and only logged at debug level): an unwritable cache costs a rebuild, nothing else."""
    if not _WARNED:
        log.warning("the cache is not writable (%s): the models are built in memory in this run", reason)
    else:
        log.debug("the %s is not cached: %s", what, reason)
    _WARNED.add(what)


def model_cache_dir() -> Path:
    """``$LCPERSONA_MODELS`` or the cache folder: where derived model files are kept (the
    fine-tuned MiniLM, optimised ONNX graphs). They depend only on the data and the code, so
    sessions with different cache folders (and test runs) can share them."""
    models = os.environ.get("LCPERSONA_MODELS", "").strip()
    return Path(models) if models else default_cache_dir()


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


def cached(
    folder: Path, stem: str, suffix: str, want: dict[str, Any], *, load: Any, build: Any, save: Any, what: str
) -> Any:
    """The artefact cached as ``folder/<stem><suffix>`` with ``folder/<stem>.json`` describing it:
    ``load(path)`` when the description equals ``want`` (None or an exception from it: damaged),
    else ``build()``, written by ``save(value, path)`` and then its description (last, so a
    description always belongs to a whole file). An unwritable cache costs only the rebuild."""
    meta_path, data_path = folder / f"{stem}.json", folder / f"{stem}{suffix}"
    try:
        if json.loads(meta_path.read_text(encoding="utf-8")) == want:
            value = load(data_path)
            if value is not None:
                return value
    except (OSError, ValueError, KeyError, EOFError, RagError, zipfile.BadZipFile):
        pass  # missing, stale or damaged: build again
    value = build()
    try:
        prepare_output_dir(folder, what="cache folder")
        meta_path.unlink(missing_ok=True)
        save(value, data_path)
        atomic_write_text(meta_path, json.dumps(want))
    except (OutputError, OSError, RuntimeError) as exc:
        warn_not_cached(what, exc)
    return value


def cached_embeddings(
    texts: Sequence[str], embedder: Embedder, name: str, cache_dir: str | Path | None = None
) -> Matrix:
    """``embedder.encode(texts)``, kept in ``cache_dir/<name>-<embedder>.npy`` (:func:`cached`,
    keyed by the texts' hash and the embedder) so later starts skip the encoding."""
    import hashlib

    digest = hashlib.sha256("\n".join(texts).encode()).hexdigest()[:16]
    want = {"texts_hash": digest, "embedder": embedder.id, "n": len(texts), "dim": embedder.dim}

    def load(path: Path) -> Matrix | None:
        vectors = np.load(path, allow_pickle=False)
        ok = vectors.shape == (len(texts), embedder.dim) and bool(np.all(np.isfinite(vectors)))
        return np.ascontiguousarray(vectors, dtype=np.float32) if ok else None

    def save(vectors: Matrix, path: Path) -> None:
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.save(fh, vectors, allow_pickle=False)

    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    vectors: Matrix = cached(folder, f"{name}-{embedder_tag(embedder)}", ".npy", want, load=load,
                             build=lambda: embedder.encode(texts), save=save, what=f"{name} embeddings")  # fmt: skip
    return vectors
