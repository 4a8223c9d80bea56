"""Multi-agent generation of RAG commands (paper "RAG Dataset"): question agents write a command
for a target configuration, an answer agent labels it, a validation agent checks it; a sample whose
three labels agree is accepted, the rest go to an ambiguous set for manual review.

Resumable and de-duplicated: every configuration has an index; ``accepted.jsonl``,
``ambiguous.jsonl`` and ``rejected.jsonl`` (duplicates) in the output folder record what was done,
and a re-run skips the indices found there. A configuration whose agents failed (server down,
timeout, unusable answer) is logged to ``failed.jsonl`` but stays pending: a re-run tries it
again. Each record is one ``write`` of a whole line, flushed and fsynced; a torn last line (a kill
mid-write) is dropped on the next run and its configuration redone. A command whose MiniLM
embedding has cosine >= ``dup_threshold`` to the RAG set or to an earlier output is a duplicate.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lcpersona.errors import LLMError, OutputError, RagError
from lcpersona.files import describe_os_error, mask_secrets, prepare_output_dir
from lcpersona.interpret.llm.backends import ChatBackend
from lcpersona.interpret.llm.prompts import ANSWER_SCHEMA, build_messages, parse_answer
from lcpersona.interpret.retrieval.dataset import Command, length_bucket
from lcpersona.interpret.retrieval.embedder import Embedder

__all__ = ["GenerationConfig", "Generator", "configurations"]

STYLES = ("aggressive", "normal", "conservative")
EXPLICITNESS = ("explicit", "implicit")
DIFFICULTY = ("easy", "medium", "hard")
LENGTH = ("short", "medium", "long")
_WORDS = {"short": "3 to 5 words", "medium": "6 to 14 words", "long": "15 to 30 words"}
QUESTION_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {"command": {"type": "string", "maxLength": 240}},
    "required": ["command"],
}
VALIDATION_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "consistent": {"type": "boolean"},
        "style": {"type": "string", "enum": list(STYLES)},
    },
    "required": ["consistent", "style"],
}


@dataclass(frozen=True)
class GenerationConfig:
    index: int
    style: str
    explicitness: str
    difficulty: str
    length: str


def configurations(n: int, *, seed: int = 0) -> list[GenerationConfig]:
    """``n`` configurations cycling through every (style, explicitness, difficulty, length),
    in a seeded order."""
    grid = list(itertools.product(STYLES, EXPLICITNESS, DIFFICULTY, LENGTH))
    order = np.random.default_rng(seed).permutation(len(grid))
    return [GenerationConfig(i, *grid[int(order[i % len(grid)])]) for i in range(n)]


def question_messages(cfg: GenerationConfig) -> list[dict[str, str]]:
    how = (
        "It names the wanted driving behaviour directly (for example speed, lane changes, or the style itself)."
        if cfg.explicitness == "explicit"
        else "It does not name any driving style or speed; the wish must follow from the passenger's situation, "
        "mood, passengers, cargo, schedule, weather or feedback on the last manoeuvre."
    )
    return [
        {"role": "system", "content": "You write realistic things passengers say to an automated car on a motorway."},
        {
            "role": "user",
            "content": f"Write one thing a passenger might say that means the car should drive in a {cfg.style} "
            f"style. {how} Difficulty for a reader to infer the style: {cfg.difficulty}. Length: {_WORDS[cfg.length]}. "
            'Answer with JSON only: {"command": "..."}',
        },
    ]


def validation_messages(command: str, style: str) -> list[dict[str, str]]:
    return [
        {"role": "system", "content": "You check labelled examples for a driving-style dataset."},
        {
            "role": "user",
            "content": f'Command: "{command}"\nProposed label: {style} (aggressive = quick, assertive; normal = '
            "ordinary, balanced; conservative = slow, gentle, careful). Is the label consistent with the command? "
            'Answer with JSON only: {"consistent": true or false, "style": the style you think fits}',
        },
    ]


def _json(text: str) -> dict[str, Any]:
    dec = json.JSONDecoder()
    for i, ch in enumerate(text):
        if ch == "{":
            try:
                obj, _ = dec.raw_decode(text[i:])
            except json.JSONDecodeError:
                continue
            if isinstance(obj, dict):
                return obj
    raise RagError(f"no JSON object in {text.strip()[:60]!r}")


class Generator:
    """Runs the three agents over configurations and writes the outcome to ``out``.

    Args:
        question_agents: one or more backends; configuration i goes to agent i mod len.
        answer_agent, validation_agent: the labeller and the checker.
        embedder: for de-duplication.
        existing: commands the output must not duplicate (e.g. the RAG set).
        dup_threshold: cosine at or above which a command is a duplicate.
    """

    def __init__(
        self,
        question_agents: Sequence[ChatBackend],
        answer_agent: ChatBackend,
        validation_agent: ChatBackend,
        embedder: Embedder,
        *,
        existing: Sequence[Command] = (),
        dup_threshold: float = 0.95,
    ) -> None:
        if not question_agents:
            raise RagError("at least one question agent is needed.")
        self.question_agents = list(question_agents)
        self.answer_agent = answer_agent
        self.validation_agent = validation_agent
        self.embedder = embedder
        self.dup_threshold = dup_threshold
        self._seen = (
            embedder.encode([c.text for c in existing]) if existing else np.zeros((0, embedder.dim), np.float32)
        )

    def run(
        self,
        configs: Sequence[GenerationConfig],
        out: str | Path,
        *,
        progress: Callable[[int, int], None] | None = None,
    ) -> dict[str, int]:
        d = prepare_output_dir(out, what="generation output folder")
        files = {k: d / f"{k}.jsonl" for k in ("accepted", "ambiguous", "rejected", "failed")}
        done: set[int] = set()
        for kind, path in files.items():
            for rec in _read_records(path):
                if kind == "failed":
                    continue  # still pending
                done.add(int(rec["config"]))
                if rec.get("text") and rec.get("outcome") != "duplicate":
                    self._seen = np.vstack([self._seen, self.embedder.encode([str(rec["text"])])])
        counts = {"accepted": 0, "ambiguous": 0, "rejected": 0, "failed": 0, "skipped": 0}
        for n, cfg in enumerate(configs):
            if cfg.index in done:
                counts["skipped"] += 1
                continue
            rec = self._one(cfg)
            kind = rec.pop("_file")
            _append_record(files[kind], rec)
            counts[kind] += 1
            if progress:
                progress(n + 1, len(configs))
        return counts

    def _one(self, cfg: GenerationConfig) -> dict[str, Any]:
        agent = self.question_agents[cfg.index % len(self.question_agents)]
        base: dict[str, Any] = {
            "config": cfg.index,
            "target": cfg.style,
            "explicitness": cfg.explicitness,
            "difficulty": cfg.difficulty,
            "length_target": cfg.length,
            "question_agent": agent.id,
        }
        try:
            text = str(_json(agent.chat(question_messages(cfg), schema=QUESTION_SCHEMA)).get("command", "")).strip()
            if not text:
                raise RagError("empty command")
            vec = self.embedder.encode([text])
            if len(self._seen) and float(np.max(self._seen @ vec[0])) >= self.dup_threshold:
                return {**base, "text": text, "outcome": "duplicate", "_file": "rejected"}
            self._seen = np.vstack([self._seen, vec])
            answer = parse_answer(self.answer_agent.chat(build_messages(text, None), schema=ANSWER_SCHEMA))
            check = _json(self.validation_agent.chat(validation_messages(text, cfg.style), schema=VALIDATION_SCHEMA))
        except (LLMError, RagError) as exc:
            return {**base, "outcome": "failed", "error": mask_secrets(str(exc))[:300], "_file": "failed"}
        v_style = str(check.get("style", "")).lower()
        agree = answer.style == cfg.style and v_style == cfg.style and bool(check.get("consistent"))
        outcome = "accepted" if agree else "ambiguous"
        return {
            **base,
            "text": text,
            "style": cfg.style,
            "level": answer.level,
            "length": length_bucket(text),
            "answer_label": answer.style,
            "validation_label": v_style,
            "validation_consistent": bool(check.get("consistent")),
            "provenance": f"generated:{agent.model}",
            "situation": "generated",
            "outcome": outcome,
            "_file": outcome,
        }


def _read_records(path: Path) -> list[dict[str, Any]]:
    """The records of one output file. A torn last line (no newline at the end: the run was
    killed mid-write) is cut off the file, so its configuration is redone; a damaged line
    anywhere else is an error naming the line."""
    if not path.exists():
        return []
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RagError(f"{path}: cannot read ({describe_os_error(exc)}).") from None
    body = raw
    if raw and not raw.endswith(b"\n"):
        body = raw[: raw.rfind(b"\n") + 1]
        try:
            with path.open("r+b") as fh:
                fh.truncate(len(body))
        except OSError as exc:
            raise RagError(f"{path}: cannot drop its torn last line ({describe_os_error(exc)}).") from None
    out: list[dict[str, Any]] = []
    for n, line in enumerate(body.decode("utf-8", errors="replace").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            rec = None
        if not isinstance(rec, dict) or not isinstance(rec.get("config"), int):
            raise RagError(f"{path} line {n}: not a generation record; move the file away to start afresh.")
        out.append(rec)
    return out


def _append_record(path: Path, rec: dict[str, Any]) -> None:
    """Append one record as a single write of a whole line, flushed and fsynced."""
    data = (json.dumps(rec) + "\n").encode("utf-8")
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            size = os.fstat(fd).st_size
            try:
                if os.write(fd, data) != len(data):
                    raise OSError(28, "no space left on device")
                os.fsync(fd)
            except OSError:
                os.ftruncate(fd, size)  # no torn line left behind
                raise
        finally:
            os.close(fd)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({describe_os_error(exc)}).") from None
