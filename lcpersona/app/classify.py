"""Interpret commands: one command, a batch file, or a passenger's turn (request or feedback).

The interpreter for a backend and mode is built here once (:func:`make_interpreter`) and closed
after the call; ``drive --command``, ``classify`` and ``accuracy`` share it."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lcpersona.app.outcome import Outcome

__all__ = [
    "EMBEDDED_MODES",
    "LLM_MODES",
    "ClassifyRequest",
    "InterpreterSpec",
    "check_mode",
    "classify",
    "format_turn",
    "interpreter",
    "loaded_turn",
    "make_interpreter",
    "passenger_turn",
    "read_commands",
    "turn_outcome",
]

EMBEDDED_MODES = ("supervised", "retrieval", "zero-shot")
LLM_MODES = ("rag", "zero-shot")


@dataclass(frozen=True)
class InterpreterSpec:
    """Which interpreter: ``backend`` embedded (offline), openai or ollama; ``mode`` auto, or one of
    the backend's modes; the LLM's ``model``, ``base_url`` and ``timeout`` [s]; ``k`` retrieved
    examples; ``fallback`` to the embedded interpreter when the LLM fails."""

    backend: str = "embedded"
    mode: str = "auto"
    model: str | None = None
    base_url: str | None = None
    k: int = 3
    fallback: bool = False
    timeout: float = 30.0

    @property
    def name(self) -> str:
        """The backend as the evaluation tables name it."""
        return self.backend if self.backend == "embedded" else f"{self.backend}:{self.model or 'default'}"


def check_mode(backend: str, mode: str) -> str:
    """``auto`` -> supervised (embedded) or rag (LLM); a mode the backend has not is refused."""
    from lcpersona.errors import RagError

    if mode == "auto":
        return "supervised" if backend == "embedded" else "rag"
    if backend == "embedded" and mode not in EMBEDDED_MODES:
        hint = (
            " ('rag' is an LLM prompted with retrieved examples: --backend openai or ollama)" if mode == "rag" else ""
        )
        raise RagError(f"Unknown mode {mode!r} for the embedded backend; allowed: {', '.join(EMBEDDED_MODES)}{hint}.")
    if backend != "embedded" and mode not in LLM_MODES:
        raise RagError(f"Unknown mode {mode!r} for an LLM backend; allowed: {', '.join(LLM_MODES)}.")
    return mode


def make_interpreter(spec: InterpreterSpec, *, single: bool = False) -> Any:
    """The classifier ``spec`` names (embedded needs no server). ``single``: one command, then the
    process ends, so the embedded classifier holds one MiniLM at a time (``low_memory``)."""
    from lcpersona.interpret.model.classifier import (
        EmbeddedClassifier,
        RetrievalVoteClassifier,
        ZeroShotEmbeddingClassifier,
        plain_index,
    )

    mode = check_mode(spec.backend, spec.mode)
    if spec.backend == "embedded":
        if mode == "zero-shot":
            return ZeroShotEmbeddingClassifier()
        if mode == "retrieval":
            return RetrievalVoteClassifier(k=spec.k)
        return EmbeddedClassifier(k=spec.k, low_memory=single)
    from lcpersona.interpret.llm.backends import make_backend
    from lcpersona.interpret.llm.classifier import LLMClassifier

    chat = make_backend(spec.backend, base_url=spec.base_url, model=spec.model, timeout=spec.timeout)
    # the paper's retrieval (frozen MiniLM) for the prompts; the embedded classifier only as the fallback
    backup = EmbeddedClassifier(k=spec.k, low_memory=single) if spec.fallback else None
    return LLMClassifier(chat, index=plain_index(), mode=mode, k=spec.k, fallback=backup)


def close(obj: Any) -> None:
    """Close an interpreter or an LLM backend that holds a connection (others have nothing to close)."""
    fn = getattr(obj, "close", None)
    if callable(fn):
        fn()


@contextmanager
def interpreter(spec: InterpreterSpec, *, single: bool = False) -> Iterator[Any]:
    """:func:`make_interpreter`, closed on exit."""
    clf = make_interpreter(spec, single=single)
    try:
        yield clf
    finally:
        close(clf)


def read_commands(path: str | Path) -> list[str]:
    """One command per line, or CSV/TSV/JSONL with a 'text' (or 'command') column; each command
    is checked (empty, too long) before any model loads, its line named."""
    from lcpersona.errors import RagError
    from lcpersona.files import parse_json, read_csv, read_text
    from lcpersona.interpret.rules.abstain import check_command

    p = Path(path)
    raw = read_text(p, what="the command file", error=RagError)
    suffix = p.suffix.lower()
    out: list[tuple[int, str]] = []
    if suffix == ".jsonl":
        for n, line in enumerate(raw.splitlines(), start=1):
            if line.strip():
                obj = parse_json(line, source=f"{p} line {n}", error=RagError)
                text = obj.get("text", obj.get("command")) if isinstance(obj, dict) else None
                if not isinstance(text, str):
                    raise RagError(f"{p} line {n}: no 'text' field.")
                out.append((n, text))
    elif suffix in (".csv", ".tsv"):
        header, rows = read_csv(raw, source=str(p), error=RagError, delimiter="\t" if suffix == ".tsv" else ",")
        col = next((c for c in ("text", "command") if c in header), None)
        if col is None:
            raise RagError(f"{p}: no 'text' column; columns: {', '.join(header)}.")
        out = [(n, row.get(col) or "") for n, row in rows]
    else:
        out = [(n, line) for n, line in enumerate(raw.splitlines(), start=1) if line.strip()]
    for n, text in out:
        check_command(text, where=f"{p} line {n}")
    return [text for _, text in out]


def passenger_turn(passenger: str, text: str, spec: InterpreterSpec) -> Any:
    """Take one turn of a passenger (request or feedback) and record it in their profile."""
    from lcpersona.interpret.feedback import FeedbackRecognizer
    from lcpersona.profiles import ProfileStore, check_passenger, take_turn

    check_passenger(passenger)
    with ProfileStore() as store:  # checked first: an unwritable profile store fails before any model loads
        store.check_writable()
        with interpreter(spec, single=True) as clf:
            return take_turn(store, passenger, text, interpreter=clf, recognizer=FeedbackRecognizer())


def loaded_turn(passenger: str, text: str, clf: Any, recognizer: Any) -> Any:
    """:func:`passenger_turn` with an interpreter and a feedback recognizer already loaded (the
    HTTP service keeps both for its lifetime); the profile store is opened for this turn."""
    from lcpersona.profiles import ProfileStore, check_passenger, take_turn

    check_passenger(passenger)
    with ProfileStore() as store:
        return take_turn(store, passenger, text, interpreter=clf, recognizer=recognizer)


def turn_outcome(passenger: str, text: str, result: Any, explain: bool = False) -> Outcome:
    """A taken turn as ``classify --passenger ID`` reports it: the interpretation (a request) and
    how the profile moved (``data["passenger"]``)."""
    data = {"text": text, **(result.interpretation.as_dict(explain=explain) if result.interpretation else {}),
            "passenger": {"id": passenger, **result.as_dict()}}  # fmt: skip
    return Outcome(data, [format_turn(passenger, result)])


def format_turn(passenger: str, result: Any) -> str:
    """One line: what the turn was read as and how the passenger's profile moved."""
    b, a = result.entry.before, result.entry.after
    turn = result.turn
    what = (
        f"request: {result.interpretation.style} {result.interpretation.level}"
        if result.interpretation is not None
        else f"feedback: {turn.kind}" + (f" (step {turn.delta:g})" if turn.step else "")
    )
    if result.uncertain_reason:
        what = f"uncertain: {result.uncertain_reason}; nothing changed"
    return f'"{result.entry.text}" -> {what}; passenger {passenger}: {b[0]} {b[1]:.2f} -> {a[0]} {a[1]:.2f}'


@dataclass(frozen=True)
class ClassifyRequest:
    """One command (``text``), a batch file (``input``, answers to ``output`` or the result), or a
    passenger's turn (``passenger``); ``explain`` adds the retrieved examples."""

    text: str | None = None
    input: str | None = None
    output: str | None = None
    passenger: str | None = None
    explain: bool = False
    interpreter: InterpreterSpec = InterpreterSpec()


def _interpretation_lines(res: Any, explain: bool) -> list[str]:
    lines = [
        f"style: {res.style}  level: {res.level} (intensity {res.intensity:.2f})  "
        f"confidence: {res.confidence:.2f}  backend: {res.backend}"
    ]
    if res.uncertain:
        lines.append(f"  uncertain: {res.reason} (the safe default: normal L2)")
    if res.fallback_from:
        lines.append(f"  (fell back from {res.fallback_from}: {res.error})")
    if explain:
        lines.append(f"  rationale: {res.rationale}")
        lines += [f"  {sc:.3f}  {s:<12} {lv or '-':<3} {t}" for t, s, lv, sc in res.retrieved]
    return lines


def classify(req: ClassifyRequest) -> Outcome:
    """Interpret ``req``: the interpretation (``--json``: as ``classify --json`` prints it), or for a
    batch one object per command (``data["results"]``)."""
    from lcpersona.errors import RagError
    from lcpersona.files import atomic_write_text, check_output_file
    from lcpersona.interpret.rules.abstain import check_command

    spec = req.interpreter
    if req.passenger is not None:
        if req.input is not None:
            raise RagError("--passenger takes one command at a time (a turn), not --input.")
        text = check_command(req.text, example="that was too abrupt")
        return turn_outcome(req.passenger, text, passenger_turn(req.passenger, text, spec), req.explain)
    if req.output is not None and req.input is None:
        raise RagError("--output needs --input FILE (a batch); a single command prints its answer.")
    if req.output is not None:
        if not req.output.strip():
            raise RagError("--output is empty; give a file path for the JSON lines.")
        check_output_file(req.output)
    if req.input is None:
        text = check_command(req.text)
        with interpreter(spec, single=True) as clf:
            res = clf.classify(text)
        return Outcome(res.as_dict(explain=req.explain), _interpretation_lines(res, req.explain))
    texts = read_commands(req.input)
    if not texts:
        raise RagError(f"{req.input}: the command file holds no commands.")
    with interpreter(spec) as clf:
        results = clf.classify_batch(texts)
    rows = [r.as_dict(explain=req.explain) for r in results]
    lines = [json.dumps(r) for r in rows]
    if req.output:
        atomic_write_text(req.output, "\n".join(lines) + "\n")
        return Outcome({"results": rows, "output": req.output}, [f"{len(lines)} commands interpreted -> {req.output}"])
    return Outcome({"results": rows}, lines)
