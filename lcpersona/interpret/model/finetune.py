"""MiniLM fine-tuned on the RAG set's styles: the supervised classifier's learned features.

The frozen all-MiniLM-L6-v2 embedding puts "drive faster" and "drive slower", or "be careful" and
"don't be so careful", close together: it was trained for topic similarity, not for the direction a
passenger asks for. Here the whole transformer is fine-tuned end to end on the RAG set with a linear
softmax layer over its normalised sentence embedding (cross-entropy, logits scaled by
``SETTINGS["scale"]``), for a few epochs with AdamW, a 10 % linear warm-up and a linear decay. The
softmax layer is then dropped: the classifier's own heads (:mod:`lcpersona.interpret.model.heads`) are fitted
on the tuned embeddings, as on the frozen ones.

The tuned model is exported to ONNX (``torch.onnx``, fp32, the same inputs and output as the int8
MiniLM) and run by :class:`~lcpersona.interpret.retrieval.embedder.OnnxMiniLMEmbedder`, so interpreting a command
needs no torch. Tuning runs once per training set, about a minute and a half on two cores, and the
export is kept in the cache folder (``tuned/``), keyed by the training texts and labels, the
settings, the seed and :data:`RECIPE` (bumped whenever the training code changes what it
learns). Training is seeded; the settings were chosen by grouped cross-validation on the RAG set
(docs/interpretation.md), never on an evaluation set.
"""

from __future__ import annotations

import hashlib
import logging
import shutil
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.errors import RagError
from lcpersona.interpret.retrieval.embedder import OnnxMiniLMEmbedder

__all__ = ["RECIPE", "SETTINGS", "TRAIN_THREADS", "export_onnx", "fine_tune", "tuned_embedder", "tuning_key"]

log = logging.getLogger(__name__)

#: Version of the training code: part of every cache key of tuned models and of their calibration.
RECIPE = 1
#: The fine-tuning recipe (chosen by grouped cross-validation on the RAG set).
SETTINGS: dict[str, Any] = {
    "epochs": 4,
    "lr": 1e-4,  # the transformer's learning rate
    "head_lr": 1e-3,  # the softmax layer's
    "batch": 16,
    "scale": 10.0,  # cosine-range logits times this
    "weight_decay": 0.01,
    "warmup": 0.1,
}
#: torch threads of the fine-tune: its CPU kernels split their reductions by thread, so a fixed count
#: makes the tuned model the same on a given machine whatever OMP_NUM_THREADS or the core count says
#: (docs/interpretation.md). Part of the tuned model's cache key, not of the recipe (the calibration's key).
TRAIN_THREADS = 2
_INPUTS = ("input_ids", "attention_mask", "token_type_ids")


def _progress_to_stderr(done: int, total: int, elapsed: float) -> None:
    if done == total or done % max(total // 10, 1) == 0:
        print(f"fine-tuning MiniLM on the RAG styles: step {done}/{total} ({elapsed:.0f} s)", file=sys.stderr)


def fine_tune(
    texts: Sequence[str], labels: Sequence[str], *, seed: int = 0,
    progress: Callable[[int, int, float], None] | None = _progress_to_stderr,
) -> Any:  # fmt: skip
    """all-MiniLM-L6-v2 (a ``SentenceTransformer``) fine-tuned to tell ``labels`` apart (see the
    module docstring). ``progress(done, total, seconds)`` is called after every step."""
    if len(texts) != len(labels) or len(set(labels)) < 2:
        raise RagError(f"fine-tuning needs texts with labels of at least 2 classes; got {len(set(labels))}.")
    import torch
    from torch.nn import functional

    from lcpersona.interpret.retrieval.embedder import MiniLMEmbedder

    torch.manual_seed(seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(TRAIN_THREADS)
    try:
        return _train(torch, functional, MiniLMEmbedder()._load(), texts, labels, seed, progress)
    finally:
        torch.set_num_threads(threads)


def _train(
    torch: Any, functional: Any, model: Any, texts: Sequence[str], labels: Sequence[str], seed: int,
    progress: Callable[[int, int, float], None] | None,
) -> Any:  # fmt: skip
    classes = sorted(set(labels))
    y = np.array([classes.index(c) for c in labels])
    dim = getattr(model, "get_embedding_dimension", None) or model.get_sentence_embedding_dimension
    prepare = getattr(model, "preprocess", None) or model.tokenize  # the name of sentence-transformers >= 6
    head = torch.nn.Linear(dim(), len(classes))
    groups = [{"params": model.parameters(), "lr": SETTINGS["lr"]},
              {"params": head.parameters(), "lr": SETTINGS["head_lr"]}]  # fmt: skip
    opt = torch.optim.AdamW(groups, weight_decay=SETTINGS["weight_decay"])
    batch = SETTINGS["batch"]
    per_epoch = max(len(texts) // batch, 1)
    total = SETTINGS["epochs"] * per_epoch
    warm = max(SETTINGS["warmup"] * total, 1.0)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda s: min(1.0, (s + 1) / warm) * max(0.0, (total - s) / total))
    rng = np.random.default_rng(seed)
    model.train()
    t0, step = time.perf_counter(), 0
    for _ in range(SETTINGS["epochs"]):
        order = rng.permutation(len(texts))
        for b in range(per_epoch):
            idx = order[b * batch : (b + 1) * batch]
            features = prepare([texts[i] for i in idx])
            emb = functional.normalize(model(features)["sentence_embedding"], dim=-1)
            loss = functional.cross_entropy(head(emb) * SETTINGS["scale"], torch.as_tensor(y[idx]))
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            step += 1
            if progress is not None:
                progress(step, total, time.perf_counter() - t0)
    model.eval()
    return model


def export_onnx(model: Any, path: str | Path) -> Path:
    """Write the transformer of ``model`` (a ``SentenceTransformer``) as ONNX: inputs
    ``input_ids``, ``attention_mask``, ``token_type_ids`` (int64, batch x tokens), output the last
    hidden state (pooling and normalisation happen in the embedder)."""
    import torch

    bert = model[0].auto_model.eval()

    class _Hidden(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.bert = bert

        def forward(self, input_ids: Any, attention_mask: Any, token_type_ids: Any) -> Any:
            out = self.bert(input_ids=input_ids, attention_mask=attention_mask, token_type_ids=token_type_ids)
            return out.last_hidden_state

    dummy = tuple(torch.ones(2, 8, dtype=torch.long) for _ in _INPUTS)
    dest = Path(path)
    axes = {name: {0: "batch", 1: "tokens"} for name in (*_INPUTS, "last_hidden_state")}
    # the tracer warns that shape checks become constants: they are, for every input (no cache, no
    # causal mask); the exported graph is tested against the torch model on padded batches
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(
            _Hidden(), dummy, str(dest), input_names=list(_INPUTS), output_names=["last_hidden_state"],
            dynamic_axes=axes, opset_version=17, dynamo=False,
        )  # fmt: skip
    return dest


def tuning_key(texts: Sequence[str], labels: Sequence[str], seed: int) -> dict[str, Any]:
    """What a tuned model depends on: the training data, the recipe and the seed."""
    data = hashlib.sha256("".join(f"{t}\t{y}\n" for t, y in zip(texts, labels, strict=True)).encode())
    return {
        "data": data.hexdigest()[:16], "recipe": RECIPE, "seed": seed, "n": len(texts), "threads": TRAIN_THREADS,
        **SETTINGS,
    }  # fmt: skip


def tuned_embedder(
    texts: Sequence[str], labels: Sequence[str], *, seed: int = 0, cache_dir: str | Path | None = None,
    progress: Callable[[int, int, float], None] | None = _progress_to_stderr,
) -> OnnxMiniLMEmbedder:  # fmt: skip
    """The embedder of MiniLM fine-tuned on ``texts``/``labels``: from ``cache_dir/tuned`` (default:
    :func:`~lcpersona.cache.model_cache_dir`), or tuned and exported now and cached there
    (:func:`lcpersona.cache.cached`)."""
    from lcpersona.cache import cached, model_cache_dir
    from lcpersona.files import atomic_path

    key = tuning_key(texts, labels, seed)
    digest = hashlib.sha256(repr(sorted(key.items())).encode()).hexdigest()[:12]
    folder = (Path(cache_dir) if cache_dir is not None else model_cache_dir()) / "tuned"

    def build() -> Path:
        work = Path(tempfile.mkdtemp(prefix="lcpersona-tune-"))
        log.info("fine-tuning MiniLM on %d commands (once per training set)", len(texts))
        return export_onnx(fine_tune(texts, labels, seed=seed, progress=progress), work / "model.onnx")

    def save(value: Path, path: Path) -> None:
        with atomic_path(path) as tmp:
            shutil.copyfile(value, tmp)

    def load(path: Path) -> Path | None:
        return path if path.is_file() and path.stat().st_size > 1_000_000 else None

    stem = f"minilm-tuned-{digest}"
    model: Path = cached(folder, stem, ".onnx", key, load=load, build=build, save=save, what="fine-tuned MiniLM")
    final = folder / f"{stem}.onnx"
    if model != final and load(final) is not None:  # just built and cached: use the cached copy
        shutil.rmtree(model.parent, ignore_errors=True)
        model = final
    ident = f"all-MiniLM-L6-v2 fine-tuned on {len(texts)} labelled commands ({digest}), ONNX fp32, onnxruntime"
    return OnnxMiniLMEmbedder(model_path=model, ident=ident)
