"""Hand-made lexical cues of the three styles, with negation and "too ..." complaints.

Sentence embeddings place "drive faster" and "drive slower" close together; these cue counts give
the learned head the direction. Each token is matched by prefix against small cue lists (less a
few words that only start like a cue, :data:`NOT_CUES`); a
negator ("not", "don't", "no", "less", "stop", "never", "without", "avoid", "neither", "nor")
flips the cues in the next three tokens, and "too <speed word>" ("too fast", "too timid"), "slow
<traffic>" or the rhetorical question "could you (possibly) go any slower?" is a complaint that
asks for the opposite.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

__all__ = ["CUE_NAMES", "cue_features"]

FAST = ("aggress", "agress", "sport", "fast", "quick", "speed", "hurr", "rush", "accelerat", "dynamic",
        "assertive", "decisive", "sharp", "snapp", "brisk", "rac", "zoom", "asap", "late", "urgent", "emergenc",
        "floor", "push", "hard", "risk", "bold", "swift", "pace", "step on", "move it", "energ", "lively", "punch",
        "thrill", "excit", "adrenalin", "timid", "sluggish", "snail", "crawl", "dawdl", "flat out")  # fmt: skip
SLOW = ("slow", "careful", "caution", "cautious", "gentl", "calm", "smooth", "soft", "comfort", "relax", "eas",
        "safe", "defensiv", "patient", "abrupt", "jerk", "scar", "sick", "nause", "queas", "dizz", "nervous",
        "anxious", "afraid", "fragil", "delicat", "sleep", "asleep", "nap", "baby", "pregnan", "ice", "icy",
        "fog", "rain", "snow", "slipp", "elderly", "grandm", "grandp", "spill", "terrif", "fright", "peace",
        "tone it down", "chill", "hurt", "injur", "surgery", "pain", "lazi", "lazy", "leisur")  # fmt: skip
NORMAL = ("normal", "regular", "standard", "usual", "default", "moderat", "balanc", "average", "typical",
          "ordinar", "middle", "medium", "in between", "routine", "as always", "everyday", "on time", "on schedule",
          "sensibl", "reasonabl", "steady", "cruis", "unremarkabl", "unexceptional")  # fmt: skip
NEGATORS = {"not", "don't", "dont", "no", "never", "less", "stop", "without", "avoid", "neither", "nor", "nothing",
            "cancel", "isn't", "aren't", "wasn't", "won't", "can't", "cannot", "nobody", "none"}  # fmt: skip
#: Words that start like a cue but name no speed or care ("hardly", "later", "east", "painting").
NOT_CUES = {"hardly", "hardware", "later", "lately", "latest", "latex", "rack", "racks", "racket", "rackets",
            "east", "eastern", "easter", "eastbound", "easily", "paint", "paints", "painting", "paintings",
            "painter", "napkin", "napkins", "scarf", "scarves", "software", "terrific", "icon", "icons"}  # fmt: skip
CUE_NAMES: tuple[str, ...] = ("fast", "slow", "normal", "not_fast", "not_slow", "not_normal", "too_fast", "too_slow")
#: "too <one of these>" is a complaint about speed that asks for the opposite ("too fast", "too timid").
FAST_LITERAL = ("fast", "quick", "aggress", "sharp", "sport", "hard", "rough", "rush", "hast")
SLOW_LITERAL = ("slow", "gentl", "careful", "cautious", "timid", "soft", "calm", "sluggish", "hesitant", "polite")
#: Words that end a negation's scope ("less caution, more speed"; "not fast but steady").
SCOPE_END = {"more", "but", "and", "just", "instead", "rather", "only", ",", ".", "!", "?", ";"}
#: "slow <one of these>" describes other traffic: a complaint about being held up.
OTHERS = {"traffic", "cars", "car", "drivers", "driver", "truck", "trucks", "lorry", "lorries", "van", "vans",
          "vehicles", "people", "guy", "guys", "ones", "bus", "buses", "caravan", "tractor"}  # fmt: skip

_TOKEN = re.compile(r"[a-z']+|[,.!?;]")


def _cues(tokens: list[str], text: str) -> tuple[list[tuple[int, str]], set[int]]:
    found: list[tuple[int, str]] = []
    for i, tok in enumerate(tokens):
        if tok in NOT_CUES:
            continue
        for name, stems in (("fast", FAST), ("slow", SLOW), ("normal", NORMAL)):
            if any(" " not in s and tok.startswith(s) for s in stems):
                found.append((i, name))
                break
    for name, stems in (("fast", FAST), ("slow", SLOW), ("normal", NORMAL)):
        for s in stems:
            if " " in s:
                for m in re.finditer(re.escape(s), text):
                    found.append((len(_TOKEN.findall(text[: m.start()])), name))
    negated: set[int] = set()
    for i, tok in enumerate(tokens):
        if tok in NEGATORS or tok.endswith("n't"):
            for j in range(i + 1, min(i + 4, len(tokens))):
                if tokens[j] in SCOPE_END:
                    break
                negated.add(j)
    return found, negated


def _rhetorical_any(tokens: list[str], i: int) -> bool:
    """Token ``i`` is the comparative of a rhetorical "any <comparative>" ("any slower", "any more
    carefully")."""
    prev = tokens[max(i - 2, 0) : i]
    return bool(prev) and (prev[-1] == "any" or prev == ["any", "more"])


def cue_features(texts: Sequence[str]) -> npt.NDArray[np.float64]:
    """(n, 8) counts: fast, slow, normal cues; the same negated; "too" + fast / slow cue."""
    out = np.zeros((len(texts), len(CUE_NAMES)))
    for row, raw in enumerate(texts):
        text = raw.lower()
        tokens = _TOKEN.findall(text)
        found, negated = _cues(tokens, text)
        question = text.rstrip().endswith("?")
        for i, name in found:
            tok = tokens[i] if i < len(tokens) else ""
            too = i > 0 and tokens[i - 1] == "too" and i not in negated
            # the sarcastic "could you go any slower?"; "can you go any faster?" is read as the request it
            # usually is, and "don't go any slower" is a negated request
            rhetorical = question and i not in negated and _rhetorical_any(tokens, i) and tok.startswith(SLOW_LITERAL)
            if too and tok.startswith(FAST_LITERAL):
                out[row, CUE_NAMES.index("too_fast")] += 1
            elif (
                rhetorical
                or (too and tok.startswith(SLOW_LITERAL))
                or (name == "slow" and i + 1 < len(tokens) and tokens[i + 1] in OTHERS)
            ):
                out[row, CUE_NAMES.index("too_slow")] += 1
            elif i in negated:
                out[row, CUE_NAMES.index(f"not_{name}")] += 1
            else:
                out[row, CUE_NAMES.index(name)] += 1
    return out
