"""Risk-asymmetric decisions: reading "calm" as "aggressive" is the error that matters.

The classifier's calibrated probabilities p (over aggressive, normal, conservative) become a style
by minimising the expected cost ``p @ COST``: the style j with the least sum_i p_i COST[i, j]. In
:data:`COST` (rows: the passenger's meaning, columns: the answer) reading a normal or conservative
request as aggressive costs :data:`RISKY_COST`; reading aggressive as conservative costs 2 (the car
is slower and gentler than asked, with every margin kept); any other error costs 1. So
"aggressive" is answered only when p(aggressive) is clearly above the others: with RISKY_COST 2
and the rest split evenly, p(aggressive) must exceed 0.6.

RISKY_COST was chosen on the grouped cross-validation of the RAG set (out-of-fold probabilities,
calibrated), never on an evaluation set, by a stated rule: the largest cost whose accuracy stays
within 1 point of the best. Measured (1633 commands, temperature 1.08): cost 1 gives 82.2 % with
16.9 % of the non-aggressive commands answered aggressive, 1.5 gives 82.7 % / 11.7 % (the best
accuracy), 2 gives 82.3 % / 7.9 %, 2.5 gives 80.6 % / 5.9 %, 3 gives 78.6 % / 5.1 %, 4 gives
77.3 % / 3.1 %. A higher cost buys fewer risky answers with aggressive recall (90.2 % at cost 1,
78.7 % at 2, 60.9 % at 4): docs/interpretation.md. Re-measured on 2455 commands (temperature
1.127, ``python benchmarks/decision_cost.py``, with the restraint rule below): cost 1 87.7 % / 7.8 %,
1.5 87.8 % / 5.3 % (the best), 2 87.1 % / 3.8 %, 2.5 86.1 % / 2.9 %, 3 84.9 % / 2.7 %, 4 84.1 % /
2.2 %; the rule still chooses 2 (aggressive recall 83.8 %). On the fourth pass's 2731 commands
(temperature 1.017): 1 91.0 % / 6.6 %, 1.5 91.5 % / 4.0 % (the best), 2 90.9 % / 2.9 %, 2.5 90.4 % /
2.3 %, 3 89.7 % / 1.8 %, 4 88.8 % / 1.5 %; the rule chooses 2 (aggressive recall 86.8 %).

An uncertain answer never escalates: :func:`decide` with the passenger's ``current`` style keeps
it when the decided style is riskier (aggressive over normal over conservative) and the answer's
probability is below :data:`ESCALATE_CONFIDENCE`.

Aggressive needs a request for pace. A command whose wording holds a sign of restraint (a manoeuvre
with no other cue, time to spare, a negated overtaking action, a wish below the road's limit) and
no sign of pace (a fast cue, a negated slow one, a complaint of slowness, negated time to spare) is
never answered aggressive (:func:`without_pace`; ``decide(..., pace=False)``): "take the next exit",
"we left early, so hang back", "we don't need to get past him". Measured on the grouped
cross-validation (out-of-fold probabilities, 1633 commands): 85.9 -> 86.0 % at the decision,
non-aggressive answered aggressive 5.2 -> 4.3 %, aggressive recall 80.4 -> 80.0 %; on 2455
commands (``benchmarks/decision_cost.py``, 260 commands restrained): 87.5 -> 87.1 %, 4.0 -> 3.8 %,
85.0 -> 83.8 %; on 2731 (355 restrained): 91.0 -> 90.9 %, 3.0 -> 2.9 %, 87.2 -> 86.8 %. Adding a
stated maximum or a wish at the limit to the signs of restraint buys no fewer risky answers there
(2.9 % with either), so neither is one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

__all__ = [
    "COST", "ESCALATE_CONFIDENCE", "PACE_CUES", "RESTRAINT_CUES", "RISKY_COST", "RISK_ORDER", "decide", "expected_cost",
    "is_risky_error", "without_pace",
]  # fmt: skip

#: the styles from least to most risky
RISK_ORDER: tuple[str, ...] = ("conservative", "normal", "aggressive")
RISKY_COST = 2.0
_CLASSES = ("aggressive", "normal", "conservative")
#: COST[i, j]: the passenger meant _CLASSES[i], the answer is _CLASSES[j]
COST = np.array([
    [0.0, 1.0, 2.0],
    [RISKY_COST, 0.0, 1.0],
    [RISKY_COST, 1.0, 0.0],
])  # fmt: skip
#: below this probability, an answer riskier than the passenger's current style keeps the current one
ESCALATE_CONFIDENCE = 0.6
#: cue counts (:data:`lcpersona.interpret.model.features.CUE_NAMES`) that are a sign of restraint
RESTRAINT_CUES = ("manoeuvre_only", "spare", "not_overtake", "below_limit")
#: cue counts that are a sign of pace
PACE_CUES = ("fast", "not_slow", "too_slow", "not_spare")


def expected_cost(p: npt.ArrayLike, classes: Sequence[str] = _CLASSES) -> npt.NDArray[np.float64]:
    """Expected cost of each answer (in ``classes`` order) for probabilities ``p`` in that order."""
    order = [_CLASSES.index(c) for c in classes]
    cost = COST[np.ix_(order, order)]
    return np.asarray(np.asarray(p, dtype=float) @ cost, dtype=np.float64)


def without_pace(cues: Mapping[str, float], restraint: Sequence[str] = RESTRAINT_CUES) -> bool:
    """Whether a command's cue counts (by name) hold a sign of restraint (one of ``restraint``) and
    none of pace (module docstring)."""
    return any(cues[n] > 0 for n in restraint) and not any(cues[n] > 0 for n in PACE_CUES)


def decide(
    p: npt.ArrayLike, classes: Sequence[str] = _CLASSES, *, current: str | None = None, pace: bool = True
) -> str:
    """The style of least expected cost; with ``current``, never a riskier one on an uncertain answer;
    with ``pace=False`` (:func:`without_pace`), never aggressive."""
    probs = np.asarray(p, dtype=float)
    cost = expected_cost(probs, classes)
    if not pace:
        cost[list(classes).index("aggressive")] = np.inf
    style = classes[int(np.argmin(cost))]
    riskier = current is not None and RISK_ORDER.index(style) > RISK_ORDER.index(current)
    if riskier and float(probs[list(classes).index(style)]) < ESCALATE_CONFIDENCE:
        return str(current)
    return style


def is_risky_error(truth: str, answer: str) -> bool:
    """A non-aggressive request answered aggressive."""
    return truth != "aggressive" and answer == "aggressive"
