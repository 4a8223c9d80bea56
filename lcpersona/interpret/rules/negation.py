"""Negation scope: which words a "not", "no", "don't", "never", "without" ... governs.

"No need to tiptoe around" does not ask for caution; "don't hurry the exit" does not ask for speed.
:func:`negated_positions` marks the tokens a negator governs, so that the cue features
(:mod:`lcpersona.interpret.model.features`) count "tiptoe" there as a negated slow cue, not a slow one.

The scope of a negator is the next :data:`SCOPE` content tokens; function words ("be", "so", "to",
"the", "any", "such", "need", "have", "got" ...) are inside the scope without using it up ("no
need to be so careful": "careful" is negated). A scope ends early at a clause boundary
(:data:`SCOPE_END`: "more", "but", "and", "just", "instead", "rather", "only", punctuation):
"less caution, more speed"; "not fast but steady". "Don't forget" and "don't worry" govern only
their verb (:data:`NOT_NEGATING_AFTER`): "don't forget we left early" does not negate "early".
"""

from __future__ import annotations

__all__ = [
    "FILLERS", "NEGATORS", "NOT_NEGATING_AFTER", "NOT_NEGATING_AFTER_NO", "SCOPE", "SCOPE_END", "is_negator",
    "negated_positions",
]  # fmt: skip

NEGATORS = frozenset({
    "not", "don't", "dont", "no", "never", "less", "stop", "without", "avoid", "neither", "nor", "nothing",
    "cancel", "isn't", "aren't", "wasn't", "won't", "can't", "cannot", "nobody", "none", "quit",
})  # fmt: skip
#: content tokens a negator governs
SCOPE = 3
#: words inside a scope that do not use it up
FILLERS = frozenset({
    "be", "being", "so", "to", "the", "a", "an", "any", "such", "need", "needs", "have", "has", "got", "get",
    "getting", "too", "that", "this", "all", "at", "of", "for", "with", "me", "us", "you", "it", "your", "our",
    "overly", "really", "very", "way", "in", "on", "much", "there's", "there", "is",
})  # fmt: skip
SCOPE_END = frozenset({"more", "but", "and", "just", "instead", "rather", "only", ",", ".", "!", "?", ";"})


#: "no <one of these>" is a fixed phrase, not a negation ("no problem with going fast")
NOT_NEGATING_AFTER_NO = frozenset({"problem", "problems", "worries", "doubt", "wonder", "kidding", "joke"})
#: "don't forget we left early", "don't worry, we're early": a negator before one of these governs it
#: alone, not the request that follows
NOT_NEGATING_AFTER = frozenset({"forget", "worry"})


def is_negator(token: str) -> bool:
    return token in NEGATORS or token.endswith("n't")


def negated_positions(tokens: list[str]) -> set[int]:
    """Indices of the tokens governed by a negator (module docstring). "no more" and "not more"
    keep the scope open ("no more speeding": "more" right after the negator is part of it)."""
    out: set[int] = set()
    for i, tok in enumerate(tokens):
        if not is_negator(tok):
            continue
        if tok == "no" and i + 1 < len(tokens) and tokens[i + 1] in NOT_NEGATING_AFTER_NO:
            continue
        if i + 1 < len(tokens) and tokens[i + 1] in NOT_NEGATING_AFTER:
            continue
        left = SCOPE
        for j in range(i + 1, len(tokens)):
            if tokens[j] == "more" and j == i + 1:
                out.add(j)
                continue
            if tokens[j] in SCOPE_END or left == 0:
                break
            out.add(j)
            if tokens[j] not in FILLERS:
                left -= 1
    return out
