"""Command-interpretation benchmark (embedded default): warm single-command latency, batch
throughput, and the cold start of ``lcpersona classify "text"`` as a new process.

    python benchmarks/classify.py [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

from lcpersona.rag.classifier import EmbeddedClassifier
from lcpersona.rag.dataset import EVAL_SETS, load_eval_set


def run() -> dict[str, float]:
    t0 = time.perf_counter()
    clf = EmbeddedClassifier()
    init_s = time.perf_counter() - t0
    texts = [c.text for s in EVAL_SETS for c in load_eval_set(s)]  # 240 commands
    clf.classify(texts[0])  # warm
    singles = []
    for t in texts[:100]:
        t1 = time.perf_counter()
        clf.classify(t)
        singles.append((time.perf_counter() - t1) * 1e3)
    batch = texts * 3  # 720 commands
    t1 = time.perf_counter()
    clf.classify_batch(batch)
    rate = len(batch) / (time.perf_counter() - t1)
    t1 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "lcpersona", "classify", "I'm late for my flight", "--json"],
                         capture_output=True, text=True, check=True)  # fmt: skip
    cold = time.perf_counter() - t1
    assert json.loads(res.stdout)["style"] == "aggressive"
    return {
        "single_ms_median": round(statistics.median(singles), 3),
        "single_ms_p95": round(sorted(singles)[94], 3),
        "batch_per_s": round(rate, 1),
        "cold_start_s": round(cold, 2),
        "classifier_init_s": round(init_s, 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = run()
    print(json.dumps(res) if args.json else "\n".join(f"{k:>20}: {v}" for k, v in res.items()))


if __name__ == "__main__":
    main()
