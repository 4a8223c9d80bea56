"""The cache folder of lcpersona's derived files (the interpreter's indexes, fitted heads,
embeddings and tuned models; the passenger profiles' database): where it is, and one way to keep
an artefact in it under a key, rebuilt when the key changed or the file is damaged, built once
when processes ask at the same time, and built in memory when the folder cannot be written."""

from __future__ import annotations

import json
import logging
import os
import zipfile
from pathlib import Path
from typing import Any

from lcpersona.errors import OutputError, RagError
from lcpersona.files import atomic_write_text, exclusive_lock, prepare_output_dir

__all__ = ["cached", "default_cache_dir", "model_cache_dir", "warn_not_cached"]

log = logging.getLogger(__name__)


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


def cached(
    folder: Path, stem: str, suffix: str, want: dict[str, Any], *, load: Any, build: Any, save: Any, what: str
) -> Any:
    """The artefact cached as ``folder/<stem><suffix>`` with ``folder/<stem>.json`` describing it:
    ``load(path)`` when the description equals ``want`` (None or an exception from it: damaged),
    else ``build()``, written by ``save(value, path)`` and then its description (last, so a
    description always belongs to a whole file). An unwritable cache costs only the rebuild. The
    check and the build hold ``folder/<stem>.lock`` (:func:`~lcpersona.files.exclusive_lock`), so
    processes started together (parallel tests, two commands) build an artefact once."""
    meta_path, data_path = folder / f"{stem}.json", folder / f"{stem}{suffix}"
    with exclusive_lock(folder / f"{stem}.lock"):  # another process building it: wait, then load its copy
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
