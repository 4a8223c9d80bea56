"""Choosing RISKY_COST on the grouped cross-validation of the RAG set, never on an evaluation set.

The supervised classifier's out-of-fold probabilities (MiniLM fine-tuned per fold, as
``benchmarks/rag_cv.py``), temperature-scaled, are decided as the classifier decides them
(:func:`lcpersona.interpret.model.decision.decide`, with each command's pace/restraint cues) at
each candidate cost of reading a non-aggressive request as aggressive. Printed per cost: accuracy,
the share of non-aggressive commands answered aggressive (``risky``), aggressive recall. The stated
rule (lcpersona.interpret.model.decision's docstring): the largest cost whose accuracy stays within
1 point of the best.

At the shipped cost it also compares sets of restraint cues (``decision.RESTRAINT_CUES``, the signs of
restraint that rule out an aggressive answer without a sign of pace): the shipped set and the set
with each candidate added (a stated bound at or below the road's limit: ``stated_max``, ``at_limit``).
The stated rule for them: the set with the fewest risky answers whose accuracy stays within 0.5
points of the shipped set's; on a tie, the smaller set.

    python benchmarks/decision_cost.py [--json]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from lcpersona.interpret.model import decision
from lcpersona.interpret.model.calibration import temperature_scale
from lcpersona.interpret.model.crossval import grouped_cv
from lcpersona.interpret.model.features import CUE_NAMES, cue_features
from lcpersona.interpret.retrieval.dataset import load_rag_dataset
from lcpersona.interpret.retrieval.embedder import default_embedder
from lcpersona.interpret.rules.clauses import standing_texts

COSTS = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0)


#: restraint cues that could join decision.RESTRAINT_CUES (module docstring)
CANDIDATES = ("stated_max", "at_limit")


def restraint_sets() -> list[tuple[str, ...]]:
    """The shipped restraint cues, and the shipped ones with each non-empty subset of the candidates."""
    base = tuple(c for c in decision.RESTRAINT_CUES if c not in CANDIDATES)
    subsets = [(), *((c,) for c in CANDIDATES), CANDIDATES]
    return list(dict.fromkeys([tuple(decision.RESTRAINT_CUES), *(base + extra for extra in subsets)]))


def paced(cues: np.ndarray, restraint: tuple[str, ...] = decision.RESTRAINT_CUES) -> list[bool]:
    """Per command: may it be answered aggressive under the restraint cues ``restraint``?"""
    return [not decision.without_pace(dict(zip(CUE_NAMES, row, strict=True)), restraint) for row in cues]


def decide_all(p: np.ndarray, classes: list[str], pace: list[bool], risky_cost: float) -> list[str]:
    saved = decision.COST.copy()
    try:
        decision.COST[1:, 0] = risky_cost  # normal / conservative read as aggressive
        return [decision.decide(row, classes, pace=ok) for row, ok in zip(p, pace, strict=True)]
    finally:
        decision.COST[:] = saved


def score(answers: list[str], truth: list[str]) -> dict[str, float]:
    """Accuracy, non-aggressive answered aggressive, aggressive recall [%]."""
    ok = np.array([a == t for a, t in zip(answers, truth, strict=True)])
    calm = np.array([t != "aggressive" for t in truth])
    risky = np.array([decision.is_risky_error(t, a) for t, a in zip(truth, answers, strict=True)])
    return {
        "accuracy": round(100 * float(ok.mean()), 1),
        "risky_of_non_aggressive": round(100 * float(risky[calm].mean()), 1),
        "aggressive_recall": round(100 * float(ok[~calm].mean()), 1),
    }


def run() -> dict[str, Any]:
    items = load_rag_dataset()
    vectors = default_embedder().encode([c.text for c in items])
    cv = grouped_cv(items, vectors, tune=True)
    p = temperature_scale(cv.probabilities, cv.temperature)
    cues = cue_features(standing_texts([c.text for c in items]))
    pace = paced(cues)
    truth = [cv.classes[k] for k in cv.labels]
    rows = [{"cost": cost, **score(decide_all(p, cv.classes, pace, cost), truth)} for cost in COSTS]
    best = max(r["accuracy"] for r in rows)
    chosen = max(r["cost"] for r in rows if r["accuracy"] >= best - 1.0)
    # the restraint rule (decision.without_pace) switched off at the shipped cost: what it buys
    no_rule = score(decide_all(p, cv.classes, [True] * len(pace), float(decision.RISKY_COST)), truth)
    sets = []
    for restraint in restraint_sets():
        ok = paced(cues, restraint)
        got = score(decide_all(p, cv.classes, ok, float(decision.RISKY_COST)), truth)
        sets.append({"restraint": list(restraint), "restrained": ok.count(False), **got})
    ref = next(r for r in sets if r["restraint"] == list(decision.RESTRAINT_CUES))
    fit = [r for r in sets if r["accuracy"] >= ref["accuracy"] - 0.5]
    pick = min(fit, key=lambda r: (r["risky_of_non_aggressive"], len(r["restraint"])))
    return {
        "n": len(items), "temperature": round(cv.temperature, 4), "rows": rows, "chosen": chosen,
        "shipped": float(decision.RISKY_COST), "without_restraint_rule": no_rule, "restrained": pace.count(False),
        "restraint_sets": sets, "restraint_chosen": pick["restraint"],
    }  # fmt: skip


def text(res: dict[str, Any]) -> str:
    lines = [f"{res['n']} commands, temperature {res['temperature']}"]
    lines += [
        f"cost {r['cost']:>4}: accuracy {r['accuracy']:5.1f} %  risky {r['risky_of_non_aggressive']:4.1f} %  "
        f"aggressive recall {r['aggressive_recall']:5.1f} %"
        for r in res["rows"]
    ]
    lines.append(f"chosen by the rule: {res['chosen']} (shipped: {res['shipped']})")
    lines.append(
        f"at the shipped cost without the restraint rule ({res['restrained']} commands it restrains): "
        f"{res['without_restraint_rule']}"
    )
    lines += [
        f"restraint {'+'.join(r['restraint'])} ({r['restrained']} restrained): accuracy {r['accuracy']:5.1f} %  "
        f"risky {r['risky_of_non_aggressive']:4.1f} %  aggressive recall {r['aggressive_recall']:5.1f} %"
        for r in res["restraint_sets"]
    ]
    shipped = list(decision.RESTRAINT_CUES)
    lines.append(f"restraint cues chosen by the rule: {res['restraint_chosen']} (shipped: {shipped})")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--json", action="store_true")
    as_json = ap.parse_args().json
    res = run()
    print(json.dumps(res) if as_json else text(res))


if __name__ == "__main__":
    main()
