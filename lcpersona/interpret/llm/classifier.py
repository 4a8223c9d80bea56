"""Interpretation by an LLM: retrieve the top-k examples, build the RAG (or zero-shot) prompt,
ask for schema-constrained JSON, parse it with one repair retry."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor

from lcpersona.errors import LLMError, RagError
from lcpersona.interpret.llm.backends import ChatBackend
from lcpersona.interpret.llm.prompts import ANSWER_SCHEMA, build_messages, parse_answer, repair_messages
from lcpersona.interpret.model.classifier import EmbeddedClassifier, Interpretation
from lcpersona.interpret.model.offtopic import DomainChecks
from lcpersona.interpret.retrieval.index import RagIndex
from lcpersona.interpret.rules.abstain import check_command, check_text

__all__ = ["MODES", "LLMClassifier"]

MODES = ("rag", "zero-shot")


class LLMClassifier:
    """Classifies commands with ``backend``.

    Args:
        backend: an OpenAI-compatible or Ollama backend.
        index: the RAG index (its embedder encodes the command); needed for ``mode="rag"``.
        mode: "rag" (top-k examples in the prompt) or "zero-shot".
        k: examples per prompt (3, as in the paper).
        fallback: answer with this classifier when the backend fails (the answer says so);
            None (default) raises the :class:`LLMError` instead.
        concurrency: parallel requests in :meth:`classify_batch`.
        use_schema: ask for schema-constrained output.
    """

    def __init__(
        self,
        backend: ChatBackend,
        *,
        index: RagIndex | None = None,
        mode: str = "rag",
        k: int = 3,
        fallback: EmbeddedClassifier | None = None,
        concurrency: int = 4,
        use_schema: bool = True,
    ) -> None:
        if mode not in MODES:
            raise RagError(f"Unknown mode {mode!r}; allowed: {', '.join(MODES)}.")
        if mode == "rag" and index is None:
            raise RagError("mode 'rag' needs the RAG index.")
        if concurrency < 1:
            raise RagError(
                f"The 'concurrency' parameter must be an int in the range [1, inf). Got {concurrency} instead."
            )
        self.backend = backend
        self.index = index
        #: rules 5 and 6 of the abstention on the index's (frozen) vectors, before the LLM is asked
        self.checks = DomainChecks(index) if index is not None else None
        self.mode = mode
        self.k = k
        self.fallback = fallback
        self.concurrency = concurrency
        self.use_schema = use_schema

    def classify(self, text: str) -> Interpretation:
        check_command(text)
        t0 = time.perf_counter()
        reason = check_text(text)
        vec = None
        if not reason and self.checks is not None:
            vec = self.checks.index.embedder.encode([text])
            reason = self.checks.reasons([text], vec)[0]
        if reason:  # nothing to ask the LLM
            return Interpretation.abstain(text, reason, backend=f"{self.backend.id} ({self.mode})")
        hits = []
        if self.mode == "rag" and self.checks is not None and vec is not None:
            hits = self.checks.index.retrieve(vec[0], self.k)
        messages = build_messages(text, hits if self.mode == "rag" else None)
        schema = ANSWER_SCHEMA if self.use_schema else None
        try:
            raw = self.backend.chat(messages, schema=schema)
            try:
                ans = parse_answer(raw)
            except RagError as first:
                raw2 = self.backend.chat(repair_messages(messages, raw, str(first)), schema=schema)
                try:
                    ans = parse_answer(raw2)
                except RagError as second:
                    raise LLMError(
                        f"{self.backend.id}: unusable answer after one repair ({second})",
                        backend=self.backend.id,
                        cause=f"non-JSON answer: {second}",
                    ) from None
        except LLMError as exc:
            if self.fallback is None:
                raise
            alt = self.fallback.classify(text)  # all of its answer (an abstention stays one), and where it came from
            return dataclasses.replace(
                alt, latency_ms=(time.perf_counter() - t0) * 1e3, fallback_from=self.backend.id, error=str(exc)
            )
        return Interpretation(
            text=text,
            style=ans.style,
            level=ans.level,
            confidence=ans.confidence,
            rationale=ans.rationale,
            backend=f"{self.backend.id} ({self.mode})",
            retrieved=tuple((h.command.text, h.command.style, h.command.level, h.score) for h in hits),
            latency_ms=(time.perf_counter() - t0) * 1e3,
        )

    def close(self) -> None:
        """Close the backend's connections (when it has any)."""
        close = getattr(self.backend, "close", None)
        if callable(close):
            close()

    def classify_batch(self, texts: Sequence[str]) -> list[Interpretation]:
        """In input order, at most ``concurrency`` requests in flight."""
        with ThreadPoolExecutor(max_workers=self.concurrency) as pool:
            return list(pool.map(self.classify, texts))
