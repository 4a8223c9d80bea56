"""Training commands written as templates x vocabularies (``data/rag/src/templates.txt``).

The families a reader gets right and a classifier trained on plain requests does not (negation,
stated limits, time to spare, reversals, manoeuvre-only and mode words, registers, the normal
class in many words) need many commands in many voices. They are written as templates over
shared vocabulary slots and expanded here, deterministically:

- ``@NAME: value one | value two``: a slot (global, defined before its first use);
- ``## <family> <style> <level 1-3 or ->``: a section;
- any other line under a section: a template with ``{NAME}`` references.

Each template yields at most :data:`PER_TEMPLATE` sentences: a seeded sample (seed: the line
number) of the cartesian product of its slots' values. The sentences of one template share its
id (``templates.txt:<line>``, with ``#k`` per sentence), so the grouped cross-validation never puts
two of them on both sides of a split (:func:`template_key`).
"""

from __future__ import annotations

import math
import random
import re
from functools import partial

from lcpersona.errors import RagError
from lcpersona.params import Style

__all__ = ["FAMILIES", "PER_TEMPLATE", "expand_templates", "template_key"]

PER_TEMPLATE = 4
FAMILIES = ("negation", "limits", "spare_time", "reversal", "manoeuvre", "register", "plain_normal")
_SLOT = re.compile(r"^@([A-Z_][A-Z0-9_]*):\s*(.+)$")
_REF = re.compile(r"\{([A-Z_][A-Z0-9_]*)\}")


def _fill(chosen: dict[str, str], m: re.Match[str]) -> str:
    return chosen[m.group(1)]


def template_key(command_id: str) -> str:
    """The template a command came from (its id less ``#k``); other commands: their own id."""
    return command_id.split("#", 1)[0]


def expand_templates(text: str, *, name: str = "templates.txt") -> list[tuple[str, str, str, str, str]]:
    """(sentence, style, level, family, id) for every expansion of ``text`` (module docstring)."""
    slots: dict[str, list[str]] = {}
    section: tuple[str, str, str] | None = None
    out: list[tuple[str, str, str, str, str]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("# "):
            continue
        if m := _SLOT.match(line):
            values = [v.strip() for v in m.group(2).split(" | ")]
            if any(not v for v in values):
                raise RagError(f"{name} line {lineno}: slot {m.group(1)} has an empty value.")
            slots[m.group(1)] = values
            continue
        if line.startswith("## "):
            parts = line[3:].split()
            if len(parts) != 3 or parts[0] not in FAMILIES or parts[2] not in ("1", "2", "3", "-"):
                raise RagError(
                    f"{name} line {lineno}: expected '## <family> <style> <level 1-3 or ->' with a family of "
                    f"{', '.join(FAMILIES)}. Got {raw!r}."
                )
            section = (parts[0], Style.parse(parts[1]).value, "" if parts[2] == "-" else f"L{parts[2]}")
            continue
        if section is None:
            raise RagError(f"{name} line {lineno}: a template before any '## <family> <style> <level>' section.")
        refs = list(dict.fromkeys(_REF.findall(line)))
        missing = [r for r in refs if r not in slots]
        if missing:
            raise RagError(f"{name} line {lineno}: slot {missing[0]} is not defined before its use.")
        sizes = [len(slots[r]) for r in refs]
        total = math.prod(sizes)
        picks = random.Random(lineno).sample(range(total), min(PER_TEMPLATE, total))
        for k, pick in enumerate(sorted(picks)):
            chosen: dict[str, str] = {}
            for ref, size in zip(refs, sizes, strict=True):
                pick, digit = divmod(pick, size)
                chosen[ref] = slots[ref][digit]
            sentence = _REF.sub(partial(_fill, chosen), line)
            if sentence[:1].isalpha() and refs[:1] and line.startswith("{"):
                sentence = sentence[0].upper() + sentence[1:]
            family, style, level = section
            out.append((sentence, style, level, family, f"{name}:{lineno}#{k}"))
    return out
