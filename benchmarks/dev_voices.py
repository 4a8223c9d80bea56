"""The embedded classifier on a development set under ``benchmarks/dev/``: accuracy per family, the
risky errors (a normal or conservative command answered aggressive) and each miss.

``voices`` (57 commands) was written by the author of the third template pass, after the templates
and before any classifier output on it; ``weak`` (120: limits 40, reversal 30, negation 30,
manoeuvre 20) by the fourth pass's author before any change of that pass. Both are tuned on (their
misses are printed), so neither is an evaluation set.

    python benchmarks/dev_voices.py [--set voices|weak] [--json]
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from pathlib import Path

from lcpersona.interpret.model.classifier import EmbeddedClassifier

DEV = Path(__file__).resolve().parent / "dev"
SETS = ("voices", "weak")


def load(name: str = "voices") -> list[tuple[str, str, str]]:
    """(style, family, text) per line of the development set ``name`` (``#`` lines are comments)."""
    rows = []
    for line in (DEV / f"{name}.tsv").read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            style, family, text = line.split("\t")
            rows.append((style, family, text))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--set", choices=SETS, default="voices", help="the development set (default: voices)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = load(args.set)
    got = EmbeddedClassifier().classify_batch([t for _, _, t in rows])
    right, total = Counter(), Counter()
    misses = []
    for (style, family, text), r in zip(rows, got, strict=True):
        total[family] += 1
        right[family] += r.style == style
        if r.style != style:
            misses.append({"text": text, "label": style, "answer": r.style, "confidence": round(r.confidence, 2)})
    risky = sum(m["answer"] == "aggressive" for m in misses)
    res = {
        "accuracy": round(100 * sum(right.values()) / len(rows), 1),
        "n": len(rows),
        "risky_errors": risky,
        "non_aggressive": sum(s != "aggressive" for s, _, _ in rows),
        "families": {f: f"{right[f]}/{total[f]}" for f in sorted(total)},
        "misses": misses,
    }
    if args.json:
        print(json.dumps(res))
        return
    print(f"dev set: {res['accuracy']} % of {res['n']}, risky {risky} of {res['non_aggressive']}, {res['families']}")
    for m in misses:
        print(f"  {m['label']:>12} -> {m['answer']:<12} {m['confidence']:.2f}  {m['text']}")


if __name__ == "__main__":
    main()
