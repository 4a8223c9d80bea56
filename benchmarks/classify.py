"""Command-interpretation benchmark (embedded default): warm single-command latency, batch
throughput, and the cold start of ``lcpersona classify "text"`` as a new process (median of 3,
caches present: the fine-tuned model, the index, the fitted heads, the optimised ONNX graphs), with
its peak memory. An in-domain command needs the fine-tuned MiniLM only; an off-domain one also the
frozen MiniLM of the domain check, which the CLI's single command loads after releasing the tuned
one (``low_memory``; its cold start is measured too, and with the sentence-transformers frozen
model, ``LCPERSONA_EMBEDDER=torch``, side by side). ``frozen_check_share`` is
the share of the 240 evaluation commands that needed the frozen check.

    python benchmarks/classify.py [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from lcpersona.interpret.model.classifier import EmbeddedClassifier
from lcpersona.interpret.retrieval.dataset import EVAL_SETS, load_eval_set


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
    best, _ = clf.index.search(clf.embedder.encode(texts), 1)
    share = float((best[:, 0] < clf.domain_sure).mean())
    cold, rss = [], []
    for _ in range(3):
        wall, peak = cold_start({})
        cold.append(wall)
        rss.append(peak)
    off_wall, off_rss = cold_start({}, OFF_DOMAIN, "normal")
    torch_wall, torch_rss = cold_start({"LCPERSONA_EMBEDDER": "torch"}, OFF_DOMAIN, "normal")
    cold_s = statistics.median(cold)
    return {
        "warm_ms_median": round(statistics.median(singles), 3),
        "warm_ms_p95": round(sorted(singles)[94], 3),
        "batch_per_s": round(rate, 1),
        "cold_start_s": round(cold_s, 3),
        "peak_rss_mb": round(max(rss), 1),
        "cold_start_offdomain_s": round(off_wall, 3),
        "peak_rss_offdomain_mb": round(off_rss, 1),
        "cold_start_torch_offdomain_s": round(torch_wall, 3),
        "peak_rss_torch_offdomain_mb": round(torch_rss, 1),
        "frozen_check_share": round(share, 3),
        "cold_vs_target": round(cold_s / 2.0, 3),
        "rss_vs_target": round(max(rss) / 300.0, 3),
        "rss_offdomain_vs_target": round(off_rss / 300.0, 3),
        "warm_vs_target": round(statistics.median(singles) / 10.0, 3),
        "torch_vs_onnx_cold_offdomain": round(torch_wall / off_wall, 2),
        "classifier_init_s": round(init_s, 2),
    }


OFF_DOMAIN = "The capital of France is Paris."
_PROBE = (
    "import sys\n"
    "from lcpersona.cli import run\n"
    "code = run(['classify', sys.argv[1], '--json'])\n"
    "hwm = [line.split()[1] for line in open('/proc/self/status') if line.startswith('VmHWM')]\n"
    "print('VmHWM', hwm[0] if hwm else 'nan', file=sys.stderr)\n"
    "sys.exit(code)\n"
)


def cold_start(
    env: dict[str, str], text: str = "I'm late for my flight", style: str = "aggressive"
) -> tuple[float, float]:
    """Wall time [s] and peak RSS [MB] (the process's own high-water mark, /proc VmHWM) of one
    ``lcpersona classify TEXT`` process; a first run fills the caches of the embedder."""
    cmd = [sys.executable, "-c", _PROBE, text]
    full = {**os.environ, **env}
    subprocess.run(cmd, env=full, capture_output=True, check=True)
    t1 = time.perf_counter()
    res = subprocess.run(cmd, env=full, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t1
    assert json.loads(res.stdout)["style"] == style
    kb = float(res.stderr.strip().splitlines()[-1].split()[1])
    return wall, kb / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    res = run()
    print(json.dumps(res) if args.json else "\n".join(f"{k:>20}: {v}" for k, v in res.items()))


if __name__ == "__main__":
    main()
