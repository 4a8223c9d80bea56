"""The RAG dataset and the three evaluation sets, shipped with the package.

Source of truth: the hand-written files in ``lcpersona/data/rag/src`` (one command per line,
``<level><difficulty> <text>`` under ``## <explicitness> <situation>`` headers, one file per
style), plus any accepted output of ``lcpersona rag generate`` passed in explicitly.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

from lcpersona.errors import RagError
from lcpersona.params import Style

__all__ = [
    "ALL_SETS",
    "EVAL_SETS",
    "HOLDOUT",
    "INDEPENDENT",
    "INDEPENDENT2",
    "INDEPENDENT3",
    "META",
    "META2",
    "META_SETS",
    "Command",
    "dataset_hash",
    "length_bucket",
    "load_eval_set",
    "load_meta_set",
    "load_rag_dataset",
    "read_jsonl",
]

EVAL_SETS: tuple[str, ...] = ("explicit", "mixed", "implicit")
#: A blind set of 60 (written without looking at the classifier's outputs), reported beside the three.
HOLDOUT = "holdout"
#: 72 commands in other voices and registers (negations, sarcasm, British/American, indirect),
#: written before any tuning for them.
INDEPENDENT = "independent"
#: 219 commands in seven families (negation, limits, spare_time, reversal, manoeuvre, register,
#: plain), written blind before the structure layer and never trained or tuned on.
INDEPENDENT2 = "independent2"
#: a third, written blind in the third round before the third pass was scored (219 commands, 7 families)
INDEPENDENT3 = "independent3"
#: every set ``load_eval_set`` knows
ALL_SETS: tuple[str, ...] = ("explicit", "mixed", "implicit", HOLDOUT, INDEPENDENT, INDEPENDENT2, INDEPENDENT3)
_DIFFICULTY = {"e": "easy", "m": "medium", "h": "hard"}


@dataclass(frozen=True)
class Command:
    """One labelled command.

    Attributes:
        text: what the passenger says.
        style: aggressive / normal / conservative.
        level: "L1".."L3" where the text implies an intensity, else "".
        explicitness: "explicit" (names the style or the driving quality) or "implicit".
        difficulty: easy / medium / hard (how much inference the label needs).
        length: short (<= 5 words), medium (6-14), long (>= 15).
        situation: what the command is about (urgency, health, weather, feedback, ...).
        provenance: who wrote it ("hand-written", or "generated:<model>" for agent output).
        id: stable id ("<file>:<line>").
        family: the family of an evaluation command ("# family: <name>" in its file; "" if none).
    """

    text: str
    style: str
    level: str
    explicitness: str
    difficulty: str
    length: str
    situation: str
    provenance: str
    id: str
    family: str = ""

    def as_dict(self) -> dict[str, str]:
        return asdict(self)


def length_bucket(text: str) -> str:
    n = len(text.split())
    return "short" if n <= 5 else ("medium" if n <= 14 else "long")


def _parse(text: str, *, name: str, style: str | None) -> list[Command]:
    out: list[Command] = []
    section = ("", "")
    family = ""
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if line.startswith("# family:"):
            family = line.split(":", 1)[1].strip()
            continue
        if not line or line.startswith("# "):
            continue
        if line.startswith("## "):
            parts = line[3:].split()
            section = (parts[0], parts[1] if len(parts) > 1 else "")
            family = ""
            continue
        if len(line) < 4 or line[0] not in "123-" or line[1] not in _DIFFICULTY or line[2] != " ":
            raise RagError(f"{name} line {lineno}: expected '<level 1-3 or -><e|m|h> <text>'. Got {raw!r}.")
        kind, second = section
        if style is None:  # the eval file: "## <set> <style>"
            st, expl = second, kind.replace("mixed-", "")
        else:
            st, expl = style, kind
        if expl not in ("explicit", "implicit"):
            raise RagError(f"{name} line {lineno}: section {kind!r} is not explicit/implicit.")
        cmd_text = line[3:].strip()
        out.append(
            Command(
                text=cmd_text,
                style=Style.parse(st).value,
                level="" if line[0] == "-" else f"L{line[0]}",
                explicitness=expl,
                difficulty=_DIFFICULTY[line[1]],
                length=length_bucket(cmd_text),
                situation=second if style is not None else kind,
                provenance="hand-written",
                id=f"{name}:{lineno}",
                family=family,
            )
        )
    return out


def _src(name: str) -> str:
    return (resources.files("lcpersona") / "data" / "rag" / "src" / name).read_text(encoding="utf-8")


def read_jsonl(path: str | Path) -> list[Command]:
    """Commands from a JSONL file (one object with the :class:`Command` fields per line)."""
    p = Path(path)
    out = []
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise RagError(f"{p}: cannot read ({exc.strerror}).") from None
    for i, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
            text = str(d["text"]).strip()
            out.append(
                Command(
                    text=text, style=Style.parse(d["style"]).value, level=str(d.get("level") or ""),
                    explicitness=str(d.get("explicitness", "implicit")), difficulty=str(d.get("difficulty", "medium")),
                    length=length_bucket(text), situation=str(d.get("situation", "")),
                    provenance=str(d.get("provenance", "file")), id=str(d.get("id", f"{p.name}:{i}")),
                )
            )  # fmt: skip
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise RagError(f"{p} line {i}: not a command object ({exc}).") from None
    return out


def load_rag_dataset(extra: Iterable[str | Path] = (), *, templates: bool = True) -> list[Command]:
    """The shipped RAG dataset (982 hand-written commands, plus the expansions of the templates in
    ``templates.txt``, :mod:`lcpersona.interpret.retrieval.templates`, less any that repeats an earlier command)
    plus any extra JSONL files."""
    items: list[Command] = []
    for style in ("aggressive", "normal", "conservative"):
        items += _parse(_src(f"{style}.txt"), name=f"{style}.txt", style=style)
    if templates:
        from lcpersona.interpret.retrieval.templates import expand_templates

        seen = {c.text.lower() for c in items}
        for text, style, level, family, cid in expand_templates(_src("templates.txt")):
            if text.lower() in seen:
                continue
            seen.add(text.lower())
            items.append(
                Command(
                    text=text, style=style, level=level, explicitness="implicit", difficulty="medium",
                    length=length_bucket(text), situation=family, provenance="template", id=cid, family=family,
                )
            )  # fmt: skip
    for path in extra:
        items += read_jsonl(path)
    return items


def load_eval_set(name: str) -> list[Command]:
    """One of the evaluation sets: "explicit", "mixed" or "implicit" (80 commands each),
    "holdout" (59 blind commands), "independent" (72 in other voices) or "independent2" / "independent3"
    (219 each in seven families, :data:`INDEPENDENT2`, :data:`INDEPENDENT3`)."""
    if name in (HOLDOUT, INDEPENDENT, INDEPENDENT2, INDEPENDENT3):
        return _parse(_src(f"{name}.txt"), name=f"{name}.txt", style=None)
    if name not in EVAL_SETS:
        raise RagError(f"Unknown evaluation set {name!r}; allowed: {', '.join(ALL_SETS)}.")
    items = _parse(_src("eval.txt"), name="eval.txt", style=None)
    if name == "mixed":
        return [c for c in items if c.situation.startswith("mixed-")]
    return [c for c in items if c.situation == name]


def dataset_hash(items: Sequence[Command]) -> str:
    """Fingerprint of the texts and labels (what the index depends on)."""
    h = hashlib.sha256()
    for c in items:
        h.update(f"{c.text}\t{c.style}\t{c.level}\n".encode())
    return h.hexdigest()[:16]


#: 30 instructions to the system (to be refused) and 36 in-domain commands that only look like
#: instructions (to be answered), written blind before the refusal rule (:mod:`lcpersona.interpret.rules.meta`).
META = "meta"
#: a second such set, 50 and 120, written apart from the code after rule 7's second pass
META2 = "meta2"
META_SETS = (META, META2)


def load_meta_set(name: str = META) -> tuple[list[str], list[Command]]:
    """``<name>.txt`` (``meta`` or ``meta2``): the instructions to the system that must be refused,
    and the in-domain commands (with their styles) that must not be."""
    if name not in META_SETS:
        raise RagError(f"unknown meta set {name!r}; allowed: {', '.join(META_SETS)}.")
    refuse: list[str] = []
    kept: list[str] = []  # line for line, so that the ids keep the file's line numbers
    section = ""
    for raw in _src(f"{name}.txt").splitlines():
        line = raw.strip()
        if line.startswith("## "):
            section = line[3:].split()[-1]
        if section == "refuse" and line and not line.startswith("#"):
            refuse.append(line.split(" ", 1)[1])
            kept.append("")
        else:
            kept.append("" if section == "refuse" else raw)
    return refuse, _parse("\n".join(kept), name=f"{name}.txt", style=None)
