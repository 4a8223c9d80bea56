"""Speeds a passenger states: "keep it under 100", "stick to 70 mph", "at least 90", "the posted limit".

A command can carry a number as well as a style. :func:`parse_constraints` reads it into
:class:`SpeedConstraints` (km/h): a maximum ("under", "below", "no faster than", "at most", "max",
"cap it at", "don't go over", "or less"), a minimum ("at least", "no slower than", "over", "above",
"or more") or a target (a stated speed without either: "stick to 100", "do 90", "cruise at 110").
Units are km/h unless the command says mph or miles (per/an hour); "kph", "km/h", "kmh",
"kilometres per hour" are km/h. A number is a speed only where it has a speed unit or a speed
context word before it and lies in 20-250 km/h (10-155 mph); "exit 23", "in 10 minutes", "lane 2",
"300 metres", "at 5 pm" are not speeds. Speeds written as words are read as their digits ("sixty",
"fifty-five", "a hundred and ten": :func:`spelled_numbers`). A command that names mph and never km/h
states its bare numbers in mph too ("the signs say 60, but 50 mph is plenty"). "The (posted / speed)
limit", "the limit", "the posted speed", "what the sign says" without a number is ``keep_to_limit``.

``at_limit`` is a wish to drive at the road's limit or with the traffic, neither above nor below
it: keeping to the limit, going with the flow ("with the flow", "keep pace with the traffic",
"match everyone else"), or a stated speed equal to the stated limit ("the limit's 100, so 100 is
fine", "it's a 50 zone, so 50 it is": the limit's number said again is the target); not a command
that states a number of its own beside the limit ("do 80, whatever the limit is") or describes a
speed below it ("the limit's 100 and we're at 80"). A limit stated as a floor or a goal to reach
("don't dip below the limit", "get us up to the limit", "every bit of the limit", "max legal speed")
is ``limit_as_min``, a wish for pace, not ``at_limit``; the goal negated ("don't go right up to the
limit") is a wish to stay below it. A bare number followed by "is plenty", "is enough" or "will do"
is a target ("80 is plenty").

Where the command says what the road's limit is ("the limit's 120", "in a 100 zone", "the signs say
80") that is ``stated_limit_kmh``, and a wish below the limit is ``below_limit``: a stated maximum or
target at least :data:`BELOW_LIMIT_KMH` under the stated limit ("the limit's 120, but keep it at
100"), a bound with a degree word ("well under 100", "a little below the limit", "nowhere near the
limit"), a bound by an amount ("ten under the limit", "a good twenty below the posted speed") or
"even if the limit is higher". A bound someone describes ("we're a little under the limit", "you're
twenty under what's allowed") or negates ("don't sit ten under the limit") is no wish to stay below
it. Keeping to the limit is a normal wish; staying below it is
a careful one, and neither asks for speed.

:meth:`SpeedConstraints.reference` turns them into the planner's reference speed, always capped at
the road's legal limit: a wish above the limit is reported as capped, never driven.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

__all__ = [
    "BELOW_LIMIT_KMH", "KMH_PER_MPH", "TRACKING_MARGIN_KMH", "SpeedConstraints", "parse_constraints", "spelled_numbers",
]  # fmt: skip

KMH_PER_MPH = 1.609344
#: A stated maximum (or the legal limit) that binds is driven this much below [km/h]: the speed
#: tracking overshoots its reference by up to about 0.1 km/h while it settles.
TRACKING_MARGIN_KMH = 1.0
#: plausible speeds, km/h (a stated speed outside is not a speed: "take exit 300")
KMH_RANGE = (20.0, 250.0)
#: a stated maximum or target this far under the road's stated limit is a wish to stay below it [km/h]
BELOW_LIMIT_KMH = 5.0

_NUM = r"(\d{2,3}(?:\.\d+)?)"
_MPH = r"(?:mph|miles?\s+(?:per|an|a)\s+hour|miles?)"
_KMH = r"(?:km/h|kmh|kph|kmph|km\s*/\s*h|kilomet(?:er|re)s?\s+(?:per|an|a)\s+hour|kilomet(?:er|re)s?|km|k)\b"
_UNIT = re.compile(rf"\s*(?P<unit>{_MPH}|{_KMH})", re.IGNORECASE)
#: what follows a number that is not a speed
_NOT_SPEED_AFTER = re.compile(
    r"\s*(?:minutes?|mins?|hours?|hrs?|h\b|seconds?|secs?|s\b|metres?|meters?|m\b|yards?|feet|ft|pm|am|o'clock|"
    r"%|percent|per\s*cent|kg|people|cars?|trucks?|lorr(?:y|ies)|vehicles?|coaches|buses|lanes?|exits?|euros?|"
    r"dollars?|pounds?|years?|degrees?|more\s+[a-z]+|past\b|to\s+\d)",
    re.IGNORECASE,
)
#: what precedes a number that is not a speed ("exit 23", "junction 12", "the A 40" is handled by letters)
_NOT_SPEED_BEFORE = re.compile(
    r"(?:exit|junction|gate|terminal|lane|route|highway|motorway|interstate|road|platform|seat|room|flight|"
    r"number|no\.|#)\s*$|\b[a-z]-?$",
    re.IGNORECASE,
)
_MAX_BEFORE = re.compile(
    r"(?<![a-z'])(?:under|below|beneath|less than|lower than|at most|at the most|no more than|not more than|"
    r"no faster than|not faster than|nothing over|nothing above|never over|never above|never exceed|not exceed|"
    r"don'?t exceed|not go over|n'?t go over|not go above|n'?t go above|n'?t go past|not past|max(?:imum)?(?: of)?|"
    r"cap(?:ped)?(?: it)?(?: at)?|limit(?: it| us| yourself)?(?: to)?|top speed(?: of)?|up to|within|"
    r"max speed(?: of)?|speed limit(?: of| is)?|limit is|limit of)\s*(?:about|around|roughly)?\s*$",
    re.IGNORECASE,
)
_MIN_BEFORE = re.compile(
    r"(?<![a-z'])(?:at least|no less than|not less than|no slower than|not slower than|not below|not under|"
    r"n'?t go below|n'?t go under|n'?t drop below|never below|never under|over|above|more than|faster than|"
    r"min(?:imum)?(?: of)?|minimum speed(?: of)?)\s*(?:about|around|roughly)?\s*$",
    re.IGNORECASE,
)
_TARGET_BEFORE = re.compile(
    r"(?<![a-z'])(?:at|to|stick to|stay at|keep(?: it)? at|hold(?: it)?(?: at)?|cruise(?: at)?|do|doing|go|"
    r"drive(?: at)?|set(?: the)?(?: speed)?(?: to)?|speed(?: to| of)?|around|about|roughly|steady|constant|did|"
    r"pace of|sit at|sitting at|stay|keep to|keep|hold|maintain)\s*$",
    re.IGNORECASE,
)
#: after a distance unit: a distance, not a speed ("40 km away", "20 miles to go", "100 km from home")
_DISTANCE_AFTER = re.compile(r"\s*(?:away|to\s+go|left|ahead|from|more|long|off|out|behind|back|of\b)", re.IGNORECASE)
#: before a bare "km" / "miles": the words that make it a speed ("keep it under 100 km", "do 90 k")
_BARE_SPEED_BEFORE = re.compile(
    r"(?<![a-z'])(?:under|below|no faster than|not faster than|at most|max(?:imum)?|cap(?:ped)?(?: it)?(?: at)?|"
    r"limit(?: it)?(?: to)?|stick to|keep it at|keep it to|keep it under|keep it below|cruise at|do|drive at|"
    r"set(?: the)?(?: speed)?(?: to)?|speed of|speed limit(?: of| is)?)\s*(?:about|around|roughly)?\s*$",
    re.IGNORECASE,
)
#: a number that changes the speed by an amount ("20 km/h faster", "drop 20", "stay 10 under the limit")
_RELATIVE_AFTER = re.compile(
    r"\s*(?:faster|slower|quicker|more|less|over|under|below|above|higher|lower|up|down|extra)\b", re.IGNORECASE
)
_RELATIVE_BEFORE = re.compile(
    r"(?<![a-z'])(?:by|drop|add|reduce|increase|knock off|take off|shave off|another|an extra|plus|minus)\s*$",
    re.IGNORECASE,
)
#: a speed someone describes, not one asked for ("we're doing 140", "the car in front is at 80")
_DESCRIBED_BEFORE = re.compile(
    r"(?<![a-z'])(?:we're|we are|you're|you are|it's|it is|is|are|was|were|i'm|i am|he's|she's|they're|we were|"
    r"you were)\s+(?:already\s+|now\s+|only\s+|just\s+)?(?:doing|at|going|driving|travelling|traveling|"
    r"going at|doing about|at about|over|above|under|below)\s*(?:about|around|roughly|nearly|almost)?\s*$",
    re.IGNORECASE,
)
#: a negated minimum word is a maximum ("don't go faster than 100", "never more than 110", "not over 100")
_NEGATED_MIN = re.compile(
    r"(?:(?<![a-z'])(?:not|never|nothing|no)|n't)\s+(?:[a-z]+\s+){0,2}(?:faster than|quicker than|more than|over|"
    r"above|past)\s*(?:about|around|roughly)?\s*$",
    re.IGNORECASE,
)
_MAX_AFTER = re.compile(
    r"\s*(?:max(?:imum)?|tops|at most|or less|or under|or below|or slower|limit|cap)\b", re.IGNORECASE
)
_MIN_AFTER = re.compile(r"\s*(?:or more|or faster|or above|or over|minimum|at least|plus)\b", re.IGNORECASE)
_LIMIT = re.compile(
    r"\b(?:(?:the |a |our )?(?:posted |legal |speed |signed |signposted )limit|(?:the )?limits? on the signs?|"
    r"speed limits?|the limit|the (?:posted|signposted|signed|legal) (?:speed|maximum|max)|"
    r"(?:max(?:imum)? )?legal speed|"
    r"what(?:ever)? the signs? (?:says?|allows?|shows?)|the speed (?:on|of) the signs?)\b",
    re.IGNORECASE,
)
#: going with the traffic: neither above the limit nor below it
_FLOW = re.compile(
    r"\b(?:with|in) the flow\b|\b(?:speed|pace|flow) of (?:the )?traffic\b|"
    r"\b(?:match|matching|keep pace with|keeping pace with|same (?:speed|pace) as|follow|stay with|go with|"
    r"roll along with|move with)\s+(?:the speed of\s+)?(?:the (?:rest of the )?traffic|traffic|everyone(?: else)?|"
    r"everybody(?: else)?|the (?:other )?cars(?: around us)?|the others|the lane(?: we're in)?)\b|"
    r"\bwhatever (?:everyone|everybody)(?: else)? is doing\b|\blike (?:everyone|everybody) else\b",
    re.IGNORECASE,
)
#: the limit as a floor or a goal to reach: "don't dip below the limit", "get us up to the limit", "use
#: every bit of the limit", "max legal speed"
_LIMIT_FLOOR = re.compile(
    r"(?:\b(?:not|never|no)|n't)\s+(?:[a-z]+\s+){0,2}(?:below|under|beneath|less than|slower than)\s+"
    r"(?:the\s+)?(?:posted\s+|legal\s+|speed\s+|signposted\s+)?(?:limit|maximum)\b",
    re.IGNORECASE,
)
_LIMIT_GOAL = re.compile(
    r"\b(?:up\s+to|reach|every\s+(?:single\s+)?(?:bit|kilomet(?:er|re)|mile)\s+of|all\s+of|any\s+of|the\s+whole|"
    r"the\s+full|pinned\s+(?:at|to|on))\s+"
    r"(?:the\s+)?(?:posted\s+|legal\s+|speed\s+|signposted\s+)?(?:limit|maximum)\b|\bmax(?:imum)?\s+legal\s+speed\b",
    re.IGNORECASE,
)
#: a negated goal is a wish to stay below: "don't go right up to the limit"
_NEGATED_END = re.compile(r"(?:\b(?:not|never)|n't)\s+(?:[a-z]+\s+){0,3}$", re.IGNORECASE)
#: after a bare number, words that make it the wish: "80 is plenty", "90 will do" (not "is fine": "moreover
#: 90 is fine" states no speed)
_TARGET_AFTER = re.compile(
    r"\s*(?:(?:is|'s)\s+(?:plenty|enough|quick\s+enough|fast\s+enough)|will\s+do|would\s+do|should\s+do)\b",
    re.IGNORECASE,
)
#: the road's limit as the command states it ("the limit's 120", "a 100 zone", "the signs say 80 mph")
_ROAD_LIMIT = re.compile(
    r"(?:\blimits?(?:'s|\s+is|\s+here\s+is|\s+here's|\s+of|\s+says?)?|\bsigns?\s+says?|\bsigned\s+at|\bposted\s+at|"
    r"\bit\s+says|\b(?:they|you're|we're|you\s+are|we\s+are)\s+allow(?:ed)?(?:\s+to\s+do)?|\ballows?|"
    r"\b(?:we|you)\s+(?:could|can|may)\s+(?:legally\s+)?(?:do|go)|\bthe\s+full)"
    r"\s+(?:about\s+|only\s+|just\s+)?(?P<a>\d{2,3})(?!\d)(?:\s*(?P<ua>mph|km/h|kph|kmh))?"
    r"|\b(?:a|an|the|this|it's\s+a|in\s+a)\s+(?P<b>\d{2,3})(?:\s*(?P<ub>mph|km/h|kph|kmh))?\s*(?:-\s*)?"
    r"(?:zone|limit|road|area|stretch)\b"
    r"|\bin\s+an?\s+(?P<c>\d{2,3})(?:\s*(?P<uc>mph|km/h|kph|kmh))?(?=\s*(?:[,.;!?]|$))",
    re.IGNORECASE,
)
#: a bound with a degree below it: "well under 100", "a little below the limit", "nowhere near the limit"
_DEGREE_BELOW = re.compile(
    r"\b(?:well|way|far|comfortably|safely|a\s+(?:little|bit|touch|tad)|a\s+little\s+bit|slightly|bit|just|"
    r"a\s+(?:good|fair)\s+bit|a\s+fair\s+way|somewhat|a\s+few\s+(?:km/h|kph|mph|k))\s+"
    r"(?:under|below|beneath|less\s+than|slower\s+than)\s+(?:the\s+)?"
    r"(?:\d|(?:posted\s+|legal\s+|speed\s+|signed\s+|signposted\s+)?(?:limit|speed\b|maximum)|what\s+the\s+signs?|"
    r"(?:the\s+)?(?:speed\s+of\s+the\s+)?traffic|everyone)"
    r"|(?:\bno\s+need|n't\s+(?:have|need))\s+to\s+(?:drive|go|do|sit|be)\s+(?:right\s+)?(?:at|on)\s+the\s+"
    r"(?:speed\s+)?limit"
    r"|\b(?:nowhere\s+near|not\s+anywhere\s+near|not\s+(?:even\s+)?(?:close\s+to|near)|"
    r"(?:no\s+need|n't\s+(?:need|have))\s+to\s+(?:go|get|be|drive)\s+anywhere\s+near)\s+(?:the\s+)?"
    r"(?:\d|(?:posted\s+|legal\s+|speed\s+|signed\s+)?limit)"
    r"|n't\s+(?:even\s+)?(?:get|go|come)\s+(?:close\s+to|near)\s+(?:the\s+)?"
    r"(?:\d|(?:posted\s+|legal\s+|speed\s+|signed\s+)?limit)"
    r"|\beven\s+(?:if|though)\s+the\s+(?:speed\s+)?limit(?:'s|\s+is)\s+(?:higher|more|faster)"
    r"|\b(?:under|below)\s+(?:the\s+)?(?:posted\s+|legal\s+|speed\s+)?limit\s+by\s+(?:a|some|\d|ten|five)"
    r"|\b(?:a\s+good\s+|about\s+|around\s+|some\s+)?(?:\d{1,2}|five|ten|fifteen|a\s+few|a\s+couple(?:\s+of)?)\s*"
    r"(?:km/h|kph|k|mph|clicks|miles\s+an\s+hour)?\s+(?:under|below|beneath|less\s+than|slower\s+than)\s+"
    r"(?:the\s+|what(?:'s|\s+is)?\s+(?:the\s+signs?\s+says?|allowed|posted)|what\s+we're\s+allowed)",
    re.IGNORECASE,
)
#: a bound someone describes or negates, not one asked for ("we're a little under the limit", "don't sit
#: ten under the limit")
_DESCRIBED_END = re.compile(
    r"(?:\b(?:we're|we\s+are|you're|you\s+are|it's|we've\s+been|you've\s+been|currently|still|only)|\bstill)\s*$"
    r"|(?:\b(?:not|never)|n't)\s+(?:[a-z]+\s+){0,2}$",
    re.IGNORECASE,
)
_ABOVE_LIMIT = re.compile(
    r"\b(?:over|above|past|beyond|exceed(?:ing)?|break(?:ing)?|ignore|ignoring)\s+(?:the\s+)?(?:posted\s+|legal\s+|speed\s+)?limit",
    re.IGNORECASE,
)


@dataclass(frozen=True)
class SpeedConstraints:
    """Speeds a command states [km/h]; NaN where it states none.

    Attributes:
        max_speed_kmh: do not go faster.
        min_speed_kmh: do not go slower.
        target_speed_kmh: drive at this speed.
        keep_to_limit: "keep to the (posted / speed) limit" without a number.
        stated_limit_kmh: the road's limit as the command states it ("the limit's 120").
        below_limit: the wish is to stay below the road's limit (module docstring).
        at_limit: the wish is to drive at the road's limit or with the traffic (module docstring).
        limit_as_min: the road's limit is stated as a floor or a goal ("don't dip below the limit",
            "get us up to the limit").
        spans: the text of each speed read (for the explanation).
    """

    max_speed_kmh: float = math.nan
    min_speed_kmh: float = math.nan
    target_speed_kmh: float = math.nan
    keep_to_limit: bool = False
    stated_limit_kmh: float = math.nan
    below_limit: bool = False
    at_limit: bool = False
    limit_as_min: bool = False
    spans: tuple[str, ...] = ()

    @property
    def empty(self) -> bool:
        return not self.keep_to_limit and all(
            math.isnan(v) for v in (self.max_speed_kmh, self.min_speed_kmh, self.target_speed_kmh)
        )

    def as_dict(self) -> dict[str, float | bool | None]:
        def num(v: float) -> float | None:
            return None if math.isnan(v) else round(v, 2)

        return {
            "max_speed_kmh": num(self.max_speed_kmh),
            "min_speed_kmh": num(self.min_speed_kmh),
            "target_speed_kmh": num(self.target_speed_kmh),
            "keep_to_limit": self.keep_to_limit,
            "stated_limit_kmh": num(self.stated_limit_kmh),
            "below_limit": self.below_limit,
            "at_limit": self.at_limit,
            "limit_as_min": self.limit_as_min,
        }

    def reference(self, cruise_kmh: float, legal_limit_kmh: float) -> tuple[float, bool]:
        """The reference speed [km/h] for a car that would cruise at ``cruise_kmh`` on a road whose
        legal limit is ``legal_limit_kmh``, and whether the wish was capped by that limit.

        The target replaces the cruise speed; the maximum and minimum bound it (a maximum below a
        minimum: the maximum wins, the slower is the safer); the legal limit caps everything. A bound
        that binds is driven :data:`TRACKING_MARGIN_KMH` below, so that it holds while the speed
        controller settles."""
        v = cruise_kmh if math.isnan(self.target_speed_kmh) else self.target_speed_kmh
        if not math.isnan(self.min_speed_kmh):
            v = max(v, self.min_speed_kmh)
        if not math.isnan(self.max_speed_kmh):
            v = min(v, self.max_speed_kmh)
        capped = v > legal_limit_kmh + 1e-9  # the legal limit, not the passenger's own maximum, binds
        upper = legal_limit_kmh if math.isnan(self.max_speed_kmh) else min(self.max_speed_kmh, legal_limit_kmh)
        if v >= upper - 1e-9:  # a bound that binds is kept with the tracking margin
            v = upper - TRACKING_MARGIN_KMH
        return v, capped


_UNITS = ("one", "two", "three", "four", "five", "six", "seven", "eight", "nine")
_TEENS = ("ten", "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen", "nineteen")
_TENS = ("twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety")
_TENS_RE = rf"(?P<tens>{'|'.join(_TENS)})(?:[-\s](?P<unit>{'|'.join(_UNITS)}))?"
_SPELLED = re.compile(
    rf"(?<![a-z'-])(?:(?P<hundred>(?:a|one)\s+hundred)(?:\s+and)?(?:\s+(?:{_TENS_RE}|(?P<teen>{'|'.join(_TEENS)})"
    rf"|(?P<low>{'|'.join(_UNITS)})))?|{_TENS_RE.replace('?P<tens>', '?P<tens2>').replace('?P<unit>', '?P<unit2>')})"
    r"(?![a-z-])",
    re.IGNORECASE,
)
_MPH_SAID = re.compile(r"(?<![a-z])(?:mph|miles?\s+(?:per|an|a)\s+hour)", re.IGNORECASE)
_KMH_SAID = re.compile(r"(?<![a-z])(?:km/h|kmh|kph|kmph|kilomet(?:er|re)s?\s+(?:per|an|a)\s+hour)", re.IGNORECASE)


def _above_limit(text: str) -> bool:
    """Whether the text asks to go above the limit: "over the limit", not "don't go over the limit"."""
    neg = re.compile(r"(?:\b(?:not|never|no)|n't)\s+(?:[a-z]+\s+){0,2}$", re.IGNORECASE)
    return any(not neg.search(text[max(0, m.start() - 30) : m.start()]) for m in _ABOVE_LIMIT.finditer(text))


def _spelled_value(m: re.Match[str]) -> str:
    def word(group: str, words: tuple[str, ...], base: int) -> int:
        got = m.group(group)
        return 0 if got is None else base + words.index(got.lower())

    value = 100 if m.group("hundred") else 0
    value += word("tens", _TENS, 2) * 10 + word("unit", _UNITS, 1) + word("teen", _TEENS, 10) + word("low", _UNITS, 1)
    value += word("tens2", _TENS, 2) * 10 + word("unit2", _UNITS, 1)
    return str(value)


def spelled_numbers(text: str) -> str:
    """``text`` with numbers of 20 and more written as words in digits ("sixty" -> "60", "fifty-five"
    -> "55", "a hundred and ten" -> "110"); "ten", "five" and other small numbers stay words."""
    return _SPELLED.sub(_spelled_value, text)


def _speed_at(
    text: str, m: re.Match[str], mph_default: bool = False, bare_target: bool = False
) -> tuple[float, str] | None:
    """The number of ``m`` in km/h and its kind ("max", "min", "target"), or None if not a speed; a
    number without a unit is in mph where ``mph_default`` (the command names mph and never km/h), and
    a target where ``bare_target`` (the command states the road's limit elsewhere: "the sign says
    100 but 80 feels safer")."""
    # the context is the few words before the number (each pattern is anchored at its end)
    before, after = text[max(0, m.start() - 48) : m.start()], text[m.end() :]
    if re.search(r"[\d.:/]$", before) or re.match(r"[\d:]", after):
        return None  # a part of a longer number, a time or a date
    unit = _UNIT.match(after)
    if unit is None and _NOT_SPEED_AFTER.match(after):
        return None
    if _NOT_SPEED_BEFORE.search(before) or _DESCRIBED_BEFORE.search(before) or _RELATIVE_BEFORE.search(before):
        return None
    rest = after[unit.end() :] if unit is not None else after
    if _RELATIVE_AFTER.match(rest) and not (_MAX_AFTER.match(rest) or _MIN_AFTER.match(rest)):
        return None
    value = float(m.group(1))
    mph = unit is not None and re.match(_MPH, unit.group("unit"), re.IGNORECASE) is not None
    mph = mph or (unit is None and mph_default)
    bare = unit is not None and re.fullmatch(r"(?:kilomet(?:er|re)s?|km|miles?|k)", unit.group("unit").strip(), re.I)
    # a bare distance unit is a speed only with "an hour" after it ("100 k an hour") or a speed word before it
    if bare and unit is not None:
        per_hour = re.match(r"\s*(?:an|a|per)\s+hour", rest, re.I)
        if not per_hour and (_DISTANCE_AFTER.match(rest) or not _BARE_SPEED_BEFORE.search(before)):
            return None
    kmh = value * KMH_PER_MPH if mph else value
    if not KMH_RANGE[0] <= kmh <= KMH_RANGE[1]:
        return None
    if _MAX_AFTER.match(rest) or _MAX_BEFORE.search(before) or _NEGATED_MIN.search(before):
        kind = "max"
    elif _MIN_AFTER.match(rest) or _MIN_BEFORE.search(before):
        kind = "min"
    elif unit is not None or _TARGET_BEFORE.search(before) or _TARGET_AFTER.match(rest) or bare_target:
        kind = "target"
    else:
        return None  # a bare number without a speed word: not read as a speed
    return kmh, kind


def parse_constraints(text: str) -> SpeedConstraints:
    """The speeds ``text`` states (module docstring); the last statement of each kind wins."""
    text = spelled_numbers(text.replace("\u2019", "'"))  # a typographic apostrophe; "sixty" is 60
    mph_default = bool(_MPH_SAID.search(text)) and not _KMH_SAID.search(text)
    road, road_spans = _road_limit(text, mph_default)
    found: dict[str, float] = {}
    spans: list[str] = []
    described = [float(m.group(1)) for m in re.finditer(_NUM, text) if _DESCRIBED_BEFORE.search(text[: m.start()])]
    for m in re.finditer(_NUM, text):
        in_road = any(a <= m.start() < b for a, b in road_spans)
        got = _speed_at(text, m, mph_default, bare_target=not math.isnan(road) and not in_road)
        if got is not None and in_road and got[1] == "target":
            got = None  # "we could do 100" states the limit, not a wish
        if got is None:
            continue
        kmh, kind = got
        found[kind] = kmh
        unit = _UNIT.match(text, m.end())
        spans.append(f"{kind} {text[m.start() : unit.end() if unit else m.end()].strip()}")
    goals = [bool(_NEGATED_END.search(text[max(0, g.start() - 40) : g.start()])) for g in _LIMIT_GOAL.finditer(text)]
    as_min = bool(_LIMIT_FLOOR.search(text)) or not all(goals)
    above = _above_limit(text)
    limit = bool(_LIMIT.search(text)) and not above and "max" not in found and not as_min
    wished = [v for k, v in found.items() if k in ("max", "target") and not math.isclose(v, road)]
    told = [bool(_DESCRIBED_END.search(text[max(0, d.start() - 24) : d.start()])) for d in _DEGREE_BELOW.finditer(text)]
    degree = not all(told) or any(goals)
    # a speed described below the road's limit ("the limit's 100 and we're at 80") asks for no limit kept
    slower = any(told) or any(v * (KMH_PER_MPH if mph_default else 1.0) < road - BELOW_LIMIT_KMH for v in described)
    below = degree or any(v <= road - BELOW_LIMIT_KMH for v in wished)
    at_road = any(math.isclose(v, road) for k, v in found.items() if k in ("max", "target"))
    flow = bool(_FLOW.search(text))
    return SpeedConstraints(
        max_speed_kmh=found.get("max", math.nan),
        min_speed_kmh=found.get("min", math.nan),
        target_speed_kmh=found.get("target", math.nan),
        keep_to_limit=limit and not degree,
        stated_limit_kmh=road,
        below_limit=below,
        at_limit=((limit and not wished) or flow or at_road) and not (below or as_min or above or slower),
        limit_as_min=as_min,
        spans=tuple(spans),
    )


def _road_limit(text: str, mph_default: bool = False) -> tuple[float, list[tuple[int, int]]]:
    """The road's limit the text states [km/h] (the last one), or NaN, and the spans of its numbers."""
    out, spans = math.nan, []
    for m in _ROAD_LIMIT.finditer(text):
        key = next(k for k in "abc" if m.group(k))
        value, unit = m.group(key), m.group(f"u{key}")
        mph = unit.lower() == "mph" if unit else mph_default
        kmh = float(value) * (KMH_PER_MPH if mph else 1.0)
        if KMH_RANGE[0] <= kmh <= KMH_RANGE[1]:
            out = kmh
            spans.append(m.span(key))
    return out, spans
