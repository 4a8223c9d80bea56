"""HTTP service latency: ``lcpersona serve`` in a subprocess (a temporary cache for its profiles and
heads, the shared fine-tuned model), warmed up, then 200 sequential ``POST /v1/classify`` from one
client on loopback; the median and p90 round trip [ms] and the median's share of the 15 ms budget
of one interpretation.

    python benchmarks/serve.py [--json] [--n 200]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time

import httpx

BUDGET_MS = 15.0
TEXTS = ["I'm late for my flight", "My baby is asleep in the back", "just drive normally", "Go a bit faster please"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def run(n: int = 200) -> dict[str, float]:
    from lcpersona.cache import default_cache_dir

    port = _free_port()
    url = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory(prefix="lcpersona-serve-bench-") as cache:
        env = {**os.environ, "LCPERSONA_CACHE": cache}
        env.setdefault("LCPERSONA_MODELS", str(default_cache_dir()))
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "lcpersona", "serve", "--port", str(port)], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        try:
            with httpx.Client(base_url=url, timeout=60) as client:
                while True:
                    if proc.poll() is not None:
                        raise SystemExit(f"the server exited with {proc.returncode}")
                    try:
                        if client.get("/healthz").status_code == 200:
                            break
                    except httpx.TransportError:
                        time.sleep(0.2)
                start_s = time.perf_counter() - t0
                for t in TEXTS * 5:  # warm up
                    client.post("/v1/classify", json={"text": t}).raise_for_status()
                ms = []
                for i in range(n):
                    t1 = time.perf_counter()
                    client.post("/v1/classify", json={"text": TEXTS[i % len(TEXTS)]}).raise_for_status()
                    ms.append((time.perf_counter() - t1) * 1e3)
        finally:
            proc.terminate()
            proc.wait(timeout=30)
    median = statistics.median(ms)
    p90 = statistics.quantiles(ms, n=10)[-1]
    return {
        "requests": n,
        "start_s": round(start_s, 2),
        "median_ms": round(median, 3),
        "p90_ms": round(p90, 3),
        "median_over_budget": round(median / BUDGET_MS, 3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="Print one JSON object.")
    ap.add_argument("--n", type=int, default=200, help="Timed requests (default 200).")
    args = ap.parse_args()
    res = run(args.n)
    if args.json:
        print(json.dumps(res))
        return
    print(f"{res['requests']} sequential POST /v1/classify (server up in {res['start_s']} s):")
    print(f"  median {res['median_ms']:.2f} ms, p90 {res['p90_ms']:.2f} ms")
    print(f"  median / {BUDGET_MS:g} ms budget = {res['median_over_budget']:.2f}")


if __name__ == "__main__":
    main()
