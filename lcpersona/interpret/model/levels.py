"""The level of a command (L1 / L2 / L3) from its intensity words, scoped to the driving.

A level says how far to go in the chosen style. It comes from words of degree, and only where they
modify the *driving*: "a bit faster" is L1 and "drive very carefully" L3, but "I'm a bit anxious",
"my passenger is very nervous" or "I really need the toilet" describe the situation, not the
manoeuvre, and stay L2 (the RAG set labels them so). The rule, checked on the RAG set only
(docs/interpretation.md; minimal pairs in the tests):

- **L1**: a small degree word ("a bit", "a little", "a touch", "slightly", "somewhat", ...) within
  three words before or two after a *manner word* (faster, slower, careful, gentle, smooth,
  aggressive, sporty, brisk, pace, speed, more, less, ...): "a touch faster", "speed up a bit".
- **L3**: a large degree word ("very", "really", "much", "a lot", "massively", "extremely",
  ...) in the same window around a manner word ("much calmer", "slow down a lot"); a superlative
  construction of a manner word ("as fast as possible", "as gentle as you can", but not "as much as
  possible"), "fastest", "maximum", "full speed", "flat out", "floor it", "all the way"; "way" counts
  only as an adverb of degree ("way faster", "tone it way down"; not "in a relaxed way").
- A negation in the three words before the degree word or superlative cancels it: "not very fast",
  "let's not be the slowest car" say nothing about the level.
- Otherwise there is no cue (the caller's default: L2).

A small word wins over a large one in the same sentence ("a little slower, not much").

**A continuous intensity first, the level from it.** The wording is placed on the intensity dial X
in [0, 1] of :mod:`lcpersona.intensity`, where L1, L2 and L3 sit at 0.2, 0.5 and 0.8 (the
quantiles of the derived table): a very small degree word ("a tiny bit", "a smidge", "ever so
slightly", "marginally", "a tad") 0.1, a small one 0.2, no degree word 0.5, a large one 0.8, an
extreme or doubled one ("extremely", "massively", "much much") 0.9, a superlative 1.0
(:func:`intensity_score`). The level is the tercile of X (:func:`level_of`: L1 below 1/3, L3
above 2/3), so the three levels are exactly those of the rule above, and a passenger's profile
keeps the finer X (a request "Drive extremely carefully." starts at 0.9, not at L3's 0.8). A
command that names only a situation has no degree word and sits at 0.5: in the RAG set such
situations are labelled L2 and L3 alike ("I'm late for my flight." L3, "I'm running late for
work." L2), and neither a learned level head nor a rule for acute situations predicted them
better than L2 (docs/interpretation.md).
"""

from __future__ import annotations

import re

from lcpersona.intensity import LEVEL_INTENSITY
from lcpersona.params import Level

__all__ = ["LARGE_DEGREE", "SMALL_DEGREE", "intensity_cue", "intensity_score", "level_of"]

#: Small degree words (L1; a small step in feedback). Multi-word ones are matched as phrases.
SMALL_DEGREE: tuple[str, ...] = (
    "a little", "a bit", "a touch", "a tad", "a smidge", "a notch", "a hair", "a tiny bit", "a little bit",
    "a wee bit", "bit", "slightly", "somewhat", "marginally", "ever so slightly", "a fraction",
)  # fmt: skip
#: Large degree words (L3; a large step in feedback).
LARGE_DEGREE: tuple[str, ...] = (
    "very", "really", "much", "a lot", "lots", "far", "massively", "hugely", "extremely", "super",
    "seriously", "considerably", "significantly", "a great deal", "totally", "completely", "properly",
    "incredibly", "so much",
)  # fmt: skip
#: Degree words that go further than their class: X 0.1 (small) and 0.9 (large); the rest 0.2 and 0.8.
TINY_DEGREE = frozenset({"a tiny bit", "a smidge", "a hair", "ever so slightly", "marginally", "a fraction",
                         "a wee bit", "a tad"})  # fmt: skip
EXTREME_DEGREE = frozenset({"extremely", "massively", "hugely", "incredibly", "totally", "completely", "so much",
                            "seriously"})  # fmt: skip
#: X of each kind of degree word (see the module docstring): the dial's level positions, and beyond.
X_SMALL, X_NEUTRAL, X_LARGE = (LEVEL_INTENSITY[lv] for lv in (Level.L1, Level.L2, Level.L3))
X_TINY, X_EXTREME, X_SUPERLATIVE = 0.1, 0.9, 1.0
#: Prefixes of manner words: what a degree word must modify to set the level.
MANNER: tuple[str, ...] = (
    "fast", "quick", "slow", "speed", "pace", "careful", "caution", "cautious", "gentl", "smooth", "calm",
    "aggress", "sport", "assertive", "dynamic", "brisk", "soft", "relax", "easy", "easier", "steady", "hurr",
    "rush", "lively", "livel", "spirit", "pep", "punch", "push", "defensiv", "safe", "patient", "decisive",
    "sharp", "snapp", "swift", "rapid", "prompt", "harder", "firm", "abrupt", "jerk", "tame", "mellow",
    "sluggish", "timid", "more", "less", "accelerat", "overtak", "passing", "earlier", "sooner", "tone",
)  # fmt: skip
_NEGATORS = {"not", "don't", "dont", "no", "never", "isn't", "aren't", "wasn't", "won't", "can't", "cannot",
             "without", "nor", "neither", "nothing"}  # fmt: skip
#: "way" is a degree word only before these ("way faster", "tone it way down"; not "in a calm way").
_WAY_BEFORE = {"more", "less", "too", "down", "faster", "quicker", "slower", "calmer", "gentler", "smoother", "up"}
_WORD = re.compile(r"[a-z']+")
#: Superlatives of the manner: always the strongest level.
_SUPERLATIVE = re.compile(
    r"\bas (?P<manner>\w+)( \w+)? as (you (possibly )?can|possible|possibly|(is )?(safely |legally )?allowed|"
    r"(the )?(rules|law|limit) allows?|is (reasonable|safe|legal))|\b(fastest|quickest|slowest|gentlest|"
    r"smoothest|safest|calmest)\b|\bmax(imum|imal|imally)?\b|\bfull (speed|throttle|aggress\w*|sport\w*|"
    r"attack|power|gas)\b|\bflat out\b|\bfloor it\b|\ball the way\b|\bpedal to the metal\b|\bgo full\b"
)


def _phrases(tokens: list[str], words: tuple[str, ...]) -> list[tuple[int, int]]:
    """(start, end) token spans of the phrases of ``words`` in ``tokens``."""
    spans = []
    split = [w.split() for w in words]
    for i in range(len(tokens)):
        for w in split:
            if tokens[i : i + len(w)] == w:
                spans.append((i, i + len(w)))
    return spans


def _modifies_manner(tokens: list[str], start: int, end: int) -> bool:
    near = tokens[max(start - 3, 0) : start] + tokens[end : end + 3]
    return any(t.startswith(MANNER) for t in near)


def _negated(tokens: list[str], start: int) -> bool:
    return any(t in _NEGATORS for t in tokens[max(start - 3, 0) : start])


def intensity_score(text: str) -> float | None:
    """Where the wording puts the command on the intensity dial X in [0, 1], or None when it has no
    degree word that modifies the driving (the caller's default: 0.5); see the module docstring."""
    t = text.lower().replace("\u2019", "'")
    tokens = _WORD.findall(t)
    small = [s for s in _phrases(tokens, SMALL_DEGREE) if _modifies_manner(tokens, *s) and not _negated(tokens, s[0])]
    if small:
        return X_TINY if any(" ".join(tokens[a:b]) in TINY_DEGREE for a, b in small) else X_SMALL
    for m in _SUPERLATIVE.finditer(t):
        before = _WORD.findall(t[: m.start()])
        if (m.group("manner") is None or m.group("manner").startswith(MANNER)) and not _negated(before, len(before)):
            return X_SUPERLATIVE
    large = _phrases(tokens, LARGE_DEGREE) + [
        (i, i + 1) for i, w in enumerate(tokens[:-1]) if w == "way" and tokens[i + 1] in _WAY_BEFORE
    ]
    large = [s for s in large if _modifies_manner(tokens, *s) and not _negated(tokens, s[0])]
    if not large:
        return None
    ends = {b for _, b in large}
    doubled = any(a in ends for a, _ in large)  # "much much faster", "really very careful"
    extreme = any(" ".join(tokens[a:b]) in EXTREME_DEGREE for a, b in large)
    return X_EXTREME if doubled or extreme else X_LARGE


def level_of(x: float) -> str:
    """The level of an intensity X: its tercile (L1 below 1/3, L3 above 2/3, else L2)."""
    return "L1" if x < 1 / 3 else "L3" if x > 2 / 3 else "L2"


def intensity_cue(text: str) -> str:
    """``"L1"`` / ``"L3"`` when the wording says to change the driving a little / a lot, else ``""``
    (the level of :func:`intensity_score`)."""
    x = intensity_score(text)
    return "" if x is None or level_of(x) == "L2" else level_of(x)
