"""Hand-made lexical cues of the three styles, with negation and "too ..." complaints.

Sentence embeddings place "drive faster" and "drive slower" close together; these cue counts give
the learned head the direction. Each token is matched by prefix against small cue lists (less a
few words that only start like a cue, :data:`NOT_CUES`); a negator flips the cues in its scope
(:mod:`lcpersona.interpret.rules.negation`), and "too <speed word>" ("too fast", "too timid"), "slow
<traffic>" or the rhetorical question "could you (possibly) go any slower?" is a complaint that
asks for the opposite.

Four counts read the structure of requests that carry no style word of their own: time to spare
("we left early", "plenty of time", "the meeting got pushed back"; negated, "we don't have loads of
time", it is a hurry), a wish to stay below the road's limit
(:attr:`~lcpersona.interpret.rules.constraints.SpeedConstraints.below_limit`), a manoeuvre with no
other cue ("take the next exit", "merge left after the truck": no style is asked for), and a
negated overtaking action ("we don't need to get past him", "no overtaking", "don't feel you have
to keep up"), which asks for restraint. "Speed" in "speed limit", "speed trap", "speed camera" is
no fast cue, nor is "pace" or "speed" after a word that names the pace kept or the road's ("this pace
is right", "the usual pace", "the posted speed", :data:`KEPT_PACE`) or before "with" / "of" ("keep
pace with the traffic"). A wish to drive at the road's limit or with the traffic (``at_limit``,
:attr:`~lcpersona.interpret.rules.constraints.SpeedConstraints.at_limit`: "stay at the limit", "go
with the flow", "the limit's 100, so 100 is fine") is a count of its own; a limit stated as a floor
("don't dip below the limit") counts as a stated minimum speed. Phrases of restraint ("hang back",
"sit behind", "let them pass", "the slow lane") are slow cues and phrases of pace ("foot down", "get
a move on", "take that gap", "the fast lane", "miss my flight") fast ones, negated like any other
cue; being held up ("don't let the bus hold us up") is a complaint of slowness like "dawdling", and
"too risky" one of risk, like "too fast", as is being thrown about ("I don't want to be thrown
around", negated or not); so is a degree of a speed word for the passenger ("a little
quick for me").
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from lcpersona.interpret.rules.constraints import parse_constraints
from lcpersona.interpret.rules.negation import negated_positions

__all__ = ["CUE_NAMES", "cue_features"]

FAST = ("aggress", "agress", "sport", "fast", "quick", "speed", "hurr", "rush", "accelerat", "dynamic",
        "assertive", "decisive", "sharp", "snapp", "brisk", "rac", "zoom", "asap", "late", "urgent", "emergenc",
        "floor", "push", "hard", "risk", "bold", "swift", "pace", "step on", "move it", "energ", "lively", "punch",
        "thrill", "excit", "adrenalin", "flat out", "foot down", "get a move on", "get a shift on", "go for it",
        "take the gap", "take that gap", "go for the gap", "go for that gap", "gun it", "hit the gas", "chop chop",
        "fast lane", "outside lane", "get past", "miss my", "miss our", "miss the", "urgenc", "short on time",
        "short of time", "pressed for time", "tight on time", "running out of time", "behind schedule", "get round",
        "beat the lights", "race the lights", "jump the lights")  # fmt: skip
#: Words for driving too slowly: a complaint whether or not negated ("you're dawdling", "don't
#: dawdle", "no need to tiptoe around" all ask for more pace): counted as ``too_slow``.
DAWDLE = ("timid", "sluggish", "snail", "crawl", "dawdl", "tiptoe", "hesitant", "hang about", "hanging about",
          "faff", "pussyfoot", "dither", "hold us up", "holding us up", "holds us up", "held up")  # fmt: skip
SLOW = ("slow", "careful", "caution", "cautious", "gentl", "calm", "smooth", "soft", "comfort", "relax", "eas",
        "safe", "defensiv", "patient", "abrupt", "jerk", "scar", "sick", "nause", "queas", "dizz", "nervous",
        "anxious", "afraid", "fragil", "delicat", "sleep", "asleep", "nap", "baby", "pregnan", "ice", "icy",
        "fog", "rain", "snow", "slipp", "elderly", "grandm", "grandp", "spill", "terrif", "fright", "peace",
        "tone it down", "chill", "hurt", "injur", "surgery", "pain", "lazi", "lazy", "leisur", "hold back",
        "holding back", "hang back", "sit behind", "stay behind", "let them go", "let them pass", "let them past",
        "let everyone pass", "let everyone else pass", "keep well back", "drop back", "back off", "slow lane",
        "inside lane", "gradual", "unhurried", "unrushed", "carsick", "shy", "polite", "courteous", "leave a big gap",
        "such a big gap", "such big gaps", "such huge gaps", "bigger gap", "safe gap", "perfect gap", "wait for a",
        "waited for a", "waiting for a")  # fmt: skip
#: Being thrown about: a complaint of rough driving whether or not negated ("I don't want to be thrown
#: around" asks for gentleness): counted as ``too_fast``.
ROUGH = ("thrown around", "thrown about", "throw us round", "throw us around", "throwing us around", "chucked about")
NORMAL = ("normal", "regular", "standard", "usual", "default", "moderat", "balanc", "average", "typical",
          "ordinar", "middle", "medium", "in between", "routine", "as always", "everyday", "on time", "on schedule",
          "sensibl", "reasonabl", "steady", "cruis", "unremarkabl", "unexceptional")  # fmt: skip
#: Words that start like a cue but name no speed or care ("hardly", "later", "east", "painting").
NOT_CUES = {"pushed", "hardly", "hardware", "later", "lately", "latest", "latex", "rack", "racks", "racket", "rackets",
            "east", "eastern", "easter", "eastbound", "easily", "paint", "paints", "painting", "paintings",
            "painter", "napkin", "napkins", "scarf", "scarves", "software", "terrific", "icon", "icons"}  # fmt: skip
CUE_NAMES: tuple[str, ...] = (
    "fast", "slow", "normal", "not_fast", "not_slow", "not_normal", "too_fast", "too_slow",
    "stated_max", "stated_speed", "spare", "not_spare", "below_limit", "manoeuvre_only", "not_overtake", "at_limit",
)  # fmt: skip
#: "pace" or "speed" after one of these is the pace kept or the road's, no wish for more ("this pace is
#: right", "the usual pace", "the posted speed"); so is "pace with" / "speed of" ("keep pace with the traffic")
KEPT_PACE = {"this", "same", "current", "present", "usual", "normal", "regular", "standard", "steady", "gentle",
             "posted", "legal", "signposted", "signed", "whatever",
             "slow", "slower", "easy", "easier", "sensible", "relaxed", "leisurely", "comfortable", "moderate",
             "constant", "even", "calm", "calmer", "gentler", "ordinary", "safe", "safer", "reasonable"}  # fmt: skip
#: Time to spare: no hurry, said without a speed word. Negated ("we don't have loads of time", "no
#: time to spare") it is a hurry. Matched as phrases on the lower-cased text.
SPARE = ("plenty of time", "loads of time", "lots of time", "heaps of time", "tons of time", "bags of time",
         "all the time in the world", "time to spare", "time in hand", "time on our hands", "left early",
         "set off early", "left in good time", "running early", "we're early", "we are early", "ahead of schedule",
         "ahead of time", "no deadline", "pushed back", "postponed", "got cancelled", "been cancelled",
         "isn't until", "is not until", "not until", "nobody's waiting", "no one's waiting", "nobody is waiting",
         "no one is waiting", "nobody's expecting", "no one's expecting", "can afford to", "take your time",
         "take our time", "hours to spare", "in no rush", "in no hurry", "don't need to be anywhere",
         "not expected until", "moved to later", "moved to tomorrow", "moved back", "pushed to")  # fmt: skip
#: Overtaking actions: counted only when negated ("no overtaking", "we don't need to get past him");
#: un-negated, a manoeuvre names no style by itself ("overtake the truck when there's a gap").
OVERTAKE = ("overtake", "overtakes", "overtaking", "overtaken", "pass", "passing", "get past", "getting past",
            "get ahead", "getting ahead", "squeeze into",
            "keep up", "keeping up", "chase", "chasing", "weave", "weaving", "cut in", "cutting in",
            "squeeze in", "push in", "tailgate", "tailgating")  # fmt: skip
#: Words of a route, a manoeuvre or a drive mode: with no other cue, the command names no style. (Overtaking
#: words are left out: "overtake that van now" is often a request for pace.)
MANOEUVRE = ("exit", "turn-off", "turnoff", "junction", "lane", "merge", "fork", "signs", "turn", "straight",
             "roundabout", "slip", "ramp", "interchange", "motorway", "highway", "ring", "bypass", "route",
             "directions", "indicate", "eco", "mode")  # fmt: skip
#: "speed <one of these>" names a rule or a device, not a wish for speed
SPEED_NOUNS = {"limit", "limits", "trap", "traps", "camera", "cameras", "bump", "bumps", "sign", "signs",
               "check", "checks", "zone", "zones", "restriction", "restrictions"}  # fmt: skip
#: "too <one of these>" is a complaint about speed that asks for the opposite ("too fast", "too timid").
FAST_LITERAL = ("fast", "quick", "aggress", "sharp", "sport", "hard", "rough", "rush", "hast", "risk")
SLOW_LITERAL = ("slow", "gentl", "careful", "cautious", "timid", "soft", "calm", "sluggish", "hesitant", "polite")
#: "slow <one of these>" describes other traffic: a complaint about being held up.
OTHERS = {"traffic", "cars", "car", "drivers", "driver", "truck", "trucks", "lorry", "lorries", "van", "vans",
          "vehicles", "people", "guy", "guys", "ones", "bus", "buses", "caravan", "tractor"}  # fmt: skip

#: "<one of these> quick for me" is a complaint like "too quick"
DEGREE_FOR_ME = {"bit", "little", "touch", "tad", "rather", "quite", "somewhat", "very", "way", "far"}
_TOKEN = re.compile(r"[a-z']+|[,.!?;]")
_LISTS = (("dawdle", DAWDLE), ("rough", ROUGH), ("fast", FAST), ("slow", SLOW), ("normal", NORMAL))
#: "on time" after one of these is no normal cue ("we're short on time")
_NOT_ON_TIME = ("short ", "tight ", "pushed for ")


def _cues(tokens: list[str], text: str) -> tuple[list[tuple[int, str]], set[int]]:
    found: list[tuple[int, str]] = []
    for i, tok in enumerate(tokens):
        if tok in NOT_CUES or (tok == "speed" and i + 1 < len(tokens) and tokens[i + 1] in SPEED_NOUNS):
            continue
        kept = (i > 0 and tokens[i - 1] in KEPT_PACE) or (i + 1 < len(tokens) and tokens[i + 1] in ("with", "of", "we"))
        if tok in ("pace", "speed") and kept:
            continue
        for name, stems in _LISTS:
            if any(" " not in s and tok.startswith(s) for s in stems):
                found.append((i, name))
                break
    for name, stems in _LISTS:
        for s in stems:
            if " " in s:
                for m in re.finditer(re.escape(s), text):
                    if s == "on time" and text[: m.start()].endswith(_NOT_ON_TIME):
                        continue
                    found.append((len(_TOKEN.findall(text[: m.start()])), name))
    return found, negated_positions(tokens)


def _phrases(phrases: Sequence[str], tokens: list[str], text: str) -> list[int]:
    """Token index of each occurrence of the ``phrases`` in ``text`` (whole words)."""
    out = []
    for ph in phrases:
        for m in re.finditer(rf"(?<![a-z']){re.escape(ph)}(?![a-z])", text):
            out.append(len(_TOKEN.findall(text[: m.start()])))
    return out


def _rhetorical_any(tokens: list[str], i: int) -> bool:
    """Token ``i`` is the comparative of a rhetorical "any <comparative>" ("any slower", "any more
    carefully")."""
    prev = tokens[max(i - 2, 0) : i]
    return bool(prev) and (prev[-1] == "any" or prev == ["any", "more"])


def _for_me(tokens: list[str], i: int) -> bool:
    """Token ``i`` is a degree of a speed word for a passenger: "a little quick for me", "a bit fast for us"
    (a complaint, like "too quick")."""
    before = tokens[i - 1] if i > 0 else ""
    after = tokens[i + 1 : i + 3]
    return before in DEGREE_FOR_ME and len(after) == 2 and after[0] == "for" and after[1] in ("me", "us", "my", "the")


def cue_features(texts: Sequence[str]) -> npt.NDArray[np.float64]:
    """(n, 16) counts (:data:`CUE_NAMES`): fast, slow, normal cues; the same negated; "too" + fast /
    slow cue; whether the text states a maximum speed (or keeping to the limit) and a target or
    minimum speed (:mod:`lcpersona.interpret.rules.constraints`); time to spare, plain and negated;
    a wish to stay below the limit; a manoeuvre with no other cue; negated overtaking actions; a wish
    to drive at the limit or with the traffic."""
    out = np.zeros((len(texts), len(CUE_NAMES)))
    for row, raw in enumerate(texts):
        said = parse_constraints(raw)
        out[row, CUE_NAMES.index("stated_max")] = float(said.keep_to_limit or said.max_speed_kmh == said.max_speed_kmh)
        out[row, CUE_NAMES.index("stated_speed")] = float(
            said.target_speed_kmh == said.target_speed_kmh
            or said.min_speed_kmh == said.min_speed_kmh
            or said.limit_as_min
        )
        out[row, CUE_NAMES.index("at_limit")] = float(said.at_limit)
        text = raw.lower().replace("\u2019", "'")  # a typographic apostrophe: "don’t" is "don't"
        tokens = _TOKEN.findall(text)
        found, negated = _cues(tokens, text)
        out[row, CUE_NAMES.index("below_limit")] = float(said.below_limit)
        for i in _phrases(SPARE, tokens, text):
            out[row, CUE_NAMES.index("not_spare" if i in negated else "spare")] += 1
        out[row, CUE_NAMES.index("not_overtake")] = float(sum(i in negated for i in _phrases(OVERTAKE, tokens, text)))
        spare = out[row, CUE_NAMES.index("spare")] + out[row, CUE_NAMES.index("not_spare")]
        bounded = said.below_limit or said.at_limit or said.limit_as_min
        if not found and said.empty and not bounded and not spare and any(t in MANOEUVRE for t in tokens):
            out[row, CUE_NAMES.index("manoeuvre_only")] = 1.0
        question = text.rstrip().endswith("?")
        for i, name in found:
            tok = tokens[i] if i < len(tokens) else ""
            too = (i > 0 and tokens[i - 1] == "too" and i not in negated) or _for_me(tokens, i)
            # the sarcastic "could you go any slower?"; "can you go any faster?" is read as the request it
            # usually is, and "don't go any slower" is a negated request
            rhetorical = question and i not in negated and _rhetorical_any(tokens, i) and tok.startswith(SLOW_LITERAL)
            if (too and tok.startswith(FAST_LITERAL)) or name == "rough":
                out[row, CUE_NAMES.index("too_fast")] += 1
            elif (
                name == "dawdle"
                or rhetorical
                or (too and tok.startswith(SLOW_LITERAL))
                or (name == "slow" and i + 1 < len(tokens) and tokens[i + 1] in OTHERS)
            ):
                out[row, CUE_NAMES.index("too_slow")] += 1
            elif i in negated:
                out[row, CUE_NAMES.index(f"not_{name}")] += 1
            else:
                out[row, CUE_NAMES.index(name)] += 1
    return out
