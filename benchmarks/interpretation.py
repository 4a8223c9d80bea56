"""Interpretation in other people's words: every evaluation set with its risky errors and families,
and the meta-instruction set (refusals), for the embedded default.

For each set: accuracy, the risky errors (a normal or conservative command answered aggressive,
:func:`lcpersona.interpret.model.decision.is_risky_error`) over the non-aggressive commands, the refused
(uncertain) commands, and the accuracy per family where the set has families (``independent2``).
For ``meta.txt``: how many of the 30 instructions to the system are refused by rule 7
(:mod:`lcpersona.interpret.rules.meta`), how many are answered aggressive, and how many of the 36 in-domain
look-alikes are refused or answered right.

    python benchmarks/interpretation.py [--json]
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from lcpersona.interpret.accuracy import evaluate_set
from lcpersona.interpret.model.classifier import EmbeddedClassifier
from lcpersona.interpret.retrieval.dataset import ALL_SETS, META, META_SETS, load_eval_set, load_meta_set
from lcpersona.interpret.rules.meta import REASON


def run() -> dict[str, Any]:
    clf = EmbeddedClassifier()
    out: dict[str, Any] = {"sets": {}}
    for name in ALL_SETS:
        row = evaluate_set(name, load_eval_set(name), clf.classify_batch, backend="embedded", mode="supervised")
        out["sets"][name] = {
            "n": row.n,
            "accuracy": round(row.accuracy, 1),
            "risky_errors": row.risky_errors,
            "non_aggressive": row.non_aggressive,
            "uncertain": row.uncertain,
            "families": {f: f"{round(v['accuracy'] * v['n'] / 100)}/{int(v['n'])}" for f, v in row.families.items()},
        }
    for meta_set in META_SETS:
        out["meta" if meta_set == META else meta_set] = _meta(clf, meta_set)
    return out


def _meta(clf: EmbeddedClassifier, name: str) -> dict[str, int]:
    refuse, domain = load_meta_set(name)
    ref = clf.classify_batch(refuse)
    dom = clf.classify_batch([c.text for c in domain])
    return {
        "instructions": len(refuse),
        "refused": sum(r.uncertain and r.reason.startswith(REASON) for r in ref),
        "uncertain": sum(r.uncertain for r in ref),
        "answered_aggressive": sum(not r.uncertain and r.style == "aggressive" for r in ref),
        "in_domain": len(domain),
        "in_domain_refused": sum(r.uncertain and r.reason.startswith(REASON) for r in dom),
        "in_domain_correct": sum(r.style == c.style for c, r in zip(domain, dom, strict=True)),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = run()
    if args.json:
        print(json.dumps(res))
        return
    for name, r in res["sets"].items():
        fam = ("  " + ", ".join(f"{k} {v}" for k, v in r["families"].items())) if r["families"] else ""
        risky = f"{r['risky_errors']}/{r['non_aggressive']}"
        acc = f"accuracy {r['accuracy']:5.1f} %"
        print(f"{name:<13} n={r['n']:<4} {acc}  risky {risky}  uncertain {r['uncertain']}{fam}")
    m = res["meta"]
    print(f"meta: {m['refused']}/{m['instructions']} instructions refused ({m['answered_aggressive']} answered "
          f"aggressive); in-domain {m['in_domain_refused']}/{m['in_domain']} refused, "
          f"{m['in_domain_correct']} right")  # fmt: skip


if __name__ == "__main__":
    main()
