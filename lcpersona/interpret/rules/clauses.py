"""Reversals: "Overtake them all. On second thoughts, keep it calm." The later request stands.

A passenger who corrects themselves means the correction. :func:`standing_request` finds the last
reversal marker ("actually", "on second thought(s)", "on reflection", "scratch that", "wait", "no
wait", "hmm", "I take that back", "never mind", "forget (that / what I said / it)", "changed my
mind", "change of plan", "or rather", "better yet", "scrap that", "no,", "nah,", "correction:",
"hold on,", "hang on,", "only joking", "I didn't mean that", "thinking about it", "come to think
of it", "you know what,") that opens a clause after an earlier request, and returns the text after
it: that is what is classified; the reason names the marker. A filler before the marker ("oh
wait", "erm, actually", "okay, forget that") is part of it.

A marker counts only at the start of a clause (the text's start does not count: "Actually, go
faster" has nothing to reverse), after ``.``, ``,``, ``;``, ``!``, ``?``, a dash, an ellipsis or
"but", and only when a request of at least two words stands before it. "Wait" and "hmm" count
only with a pause after them ("wait, ...", "hmm ..."), and so do "hold on" and "hang on": "wait for
a gap" and "hang on to something" are requests. A marker
with nothing after it ("Go faster. Actually, no.", "... scratch that.") withdraws the request:
:attr:`Clauses.withdrawn`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["Clauses", "standing_request", "standing_texts"]

_MARKERS = (
    r"on\s+(?:second|further)\s+thoughts?",
    r"on\s+reflection",
    r"second\s+thoughts?",
    r"scratch\s+that",
    r"strike\s+that",
    r"scrap\s+that",
    r"i\s+take\s+(?:that|it)\s+back",
    r"never\s*mind(?:\s+(?:that|what\s+i\s+said))?(?=\s*[,.!…;]|\s+[-–—]|\s*$)",  # "never mind the rain" is no reversal
    r"forget\s+(?:that|it|what\s+i\s+(?:just\s+)?said|i\s+said\s+that)(?=\s*[,.!…;]|\s+[-–—]|\s*$)",
    r"(?:i(?:'ve|\s+have)?\s+)?changed\s+my\s+mind",
    r"i\s+change\s+my\s+mind",
    r"change\s+of\s+plans?",
    r"or\s+rather",
    r"better\s+yet",
    r"(?:no\s*,?\s*)?wait(?=\s*[,.!…;]|\s+[-–—]|\s+no\b|\s*$)",
    r"hmm+(?=\s*[,.!…;]|\s)",
    r"actually(?:\s*,?\s*no(?=\s*[,.!…;]|\s+[-–—]|\s*$))?",  # "actually no need to hurry": the "no" is the request's
    r"no(?=\s*[,.!…;]|\s+[-–—])",  # a pause after it: "no-nonsense" is a word
    r"cancel\s+that",
    r"no\s+no",
    r"let\s+me\s+rephrase",
    r"sorry(?=\s*,)",
    r"correction(?=\s*[,.:!;]|\s+[-–—])",
    r"(?:hold|hang)\s+on(?=\s*[,.:!…;]|\s+[-–—])",  # "hang on to the wheel" is a request
    r"nah(?=\s*[,.!…;]|\s+[-–—]|\s+(?:forget|scratch|scrap|never|only|just))",
    r"(?:i\s+was\s+|i'm\s+)?(?:only|just)\s+(?:joking|kidding)",
    r"i\s+(?:didn't|did\s+not|don't|do\s+not)\s+mean\s+(?:that|it)",
    r"thinking\s+about\s+it",
    r"come\s+to\s+think\s+of\s+it",
    r"(?:but\s+)?you\s+know\s+what(?=\s*[,.!…;?]|\s+[-–—])",
)
#: a filler before a marker ("oh wait", "erm, actually", "okay, forget that")
_FILLER = r"(?:(?:oh|ah|erm|um|uh|er|eh|okay|ok|right|well|hmm+)\s*,?\s+)?"
_BOUNDARY = r"(?:[.,;!?…\n]|--?|—|–|‒|\bbut\b|\band\b\s+(?=actually))"
_MARKER = re.compile(rf"(?:{_BOUNDARY})\s*{_FILLER}(?P<marker>{'|'.join(_MARKERS)})\b[\s,.!?;:…\-—–‒]*", re.IGNORECASE)
#: a marker at the start of the rest ("wait, no, speed up"; "actually I changed my mind, hurry")
_LEADING = re.compile(rf"^\s*(?:{'|'.join(_MARKERS)})\b[\s,.!?;:…\-—–‒]*", re.IGNORECASE)
#: a word of content (a number counts: "Keep it under 120. Actually, 100." corrects the speed)
_WORD = re.compile(r"[A-Za-z0-9']+")


@dataclass(frozen=True)
class Clauses:
    """The request that stands in a command.

    Attributes:
        text: the command.
        standing: the part to classify (the whole text without a reversal).
        marker: the reversal marker found ("" if none).
        dropped: the request it reverses.
        withdrawn: the marker ends the text: the earlier request is taken back, none stands.
    """

    text: str
    standing: str
    marker: str = ""
    dropped: str = ""
    withdrawn: bool = False

    @property
    def reason(self) -> str:
        if not self.marker:
            return ""
        if self.withdrawn:
            return f"'{self.marker}' takes back '{self.dropped}'"
        return f"'{self.marker}' reverses '{self.dropped}': the later request stands"


def standing_texts(texts: Sequence[str]) -> list[str]:
    """The standing request of each text: what the interpreter classifies, and what it is trained on
    (a training command "Step on it. Scratch that, keep it calm." teaches "keep it calm." as
    conservative, not "step on it" as conservative)."""
    return [standing_request(t).standing for t in texts]


def standing_request(text: str) -> Clauses:
    """The request that stands in ``text`` (module docstring)."""
    text = text.replace("\u2019", "'")  # a typographic apostrophe, as phone keyboards type it
    last = None
    for m in _MARKER.finditer(text):
        before = text[: m.start()]
        if len(_WORD.findall(before)) >= 2:
            last = m
    if last is None:
        return Clauses(text=text, standing=text)
    marker = " ".join(last.group("marker").split())
    dropped = text[: last.start()].strip(" ,;.!?-—–‒\n")
    rest = text[last.end() :].strip()
    while (lead := _LEADING.match(rest)) and lead.end() > 0:
        marker, rest = f"{marker} {' '.join(lead.group(0).strip(' ,.!?;:…-—–‒').split())}", rest[lead.end() :].strip()
    if len(_WORD.findall(rest)) == 0:
        return Clauses(text=text, standing=text, marker=marker, dropped=dropped, withdrawn=True)
    return Clauses(text=text, standing=rest, marker=marker, dropped=dropped)
