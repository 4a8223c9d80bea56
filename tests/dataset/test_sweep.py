"""Sweeps for real: worker processes, SIGKILL + resume, Dask on a local cluster, the CLI."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from lcpersona.dataset.design import space_filling
from lcpersona.dataset.store import SampleStore
from lcpersona.dataset.sweep import run_design
from lcpersona.errors import DatasetError

N = 10
SEED = 7
PAPER = ("three_vehicle",)  # the reliability tests run on the paper's scenario alone (4x faster)


def frame(out: Path) -> pd.DataFrame:
    with SampleStore(out / "samples.sqlite") as s:
        return s.frame().drop(columns=["wall_s"])


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("ref")
    stats = run_design(space_filling(N, seed=SEED), out, workers=2, scenarios=PAPER)
    assert stats.computed == N
    return frame(out)


def test_sweep_stores_every_sample_once(reference: pd.DataFrame) -> None:
    assert list(reference["id"]) == list(range(N))
    assert reference["valid"].sum() >= N // 2
    valid = reference[reference["valid"]]
    assert (valid["T_lc"] > 1.0).all() and (valid["n_lane_changes"] >= 2).all()


def test_sigkill_then_resume_finishes_without_loss_or_duplicates(tmp_path: Path, reference: pd.DataFrame) -> None:
    cmd = [sys.executable, "-m", "lcpersona", "sweep", "--n", str(N), "--seed", str(SEED), "--workers", "2",
           "--out", str(tmp_path), "--scenarios", "paper"]  # fmt: skip
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    db = tmp_path / "samples.sqlite"
    deadline = time.time() + 120
    done = 0
    while time.time() < deadline:
        if db.exists():
            with SampleStore(db) as s:
                done = s.count()
            if done >= 3:
                break
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert 3 <= done < N, done
    with SampleStore(db) as s:
        kept = s.count()
    assert kept < N
    res = subprocess.run([*cmd, "--resume", "--json"], capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["total"] == N and out["skipped"] == kept and out["computed"] == N - kept
    pd.testing.assert_frame_equal(frame(tmp_path), reference)


def test_dask_local_cluster_gives_identical_results(tmp_path: Path, reference: pd.DataFrame) -> None:
    pytest.importorskip("distributed")
    stats = run_design(space_filling(N, seed=SEED), tmp_path, workers=2, executor="dask", scenarios=PAPER)
    assert stats.computed == N
    pd.testing.assert_frame_equal(frame(tmp_path), reference)


def test_store_refuses_to_mix_sweeps(tmp_path: Path) -> None:
    run_design(space_filling(2, seed=1), tmp_path, workers=1, scenarios=PAPER)
    with pytest.raises(DatasetError, match="already holds 2 samples of this sweep; pass --resume"):
        run_design(space_filling(2, seed=1), tmp_path, workers=1, scenarios=PAPER)
    with pytest.raises(DatasetError, match="holds another sweep"):
        run_design(space_filling(2, seed=2), tmp_path, workers=1, resume=True, scenarios=PAPER)
    with SampleStore(tmp_path / "samples.sqlite") as s:
        assert s.count() == 2


def test_cli_bad_design_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "d.csv"
    bad.write_text("w_s\n1\n")
    res = subprocess.run(
        [sys.executable, "-m", "lcpersona", "sweep", "--design", "file", "--design-file", str(bad),
         "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert res.returncode == 2
    assert res.stderr.strip().startswith(f"Error: {bad}: missing column(s) w_v")
    assert res.stderr.strip().count("\n") == 0


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for_workers(proc: subprocess.Popen[str], n: int, timeout: float = 60.0) -> list[int]:
    deadline = time.time() + timeout
    while time.time() < deadline:
        # the pool's workers are the children that are not the resource tracker
        kids = [c for c in _children(proc.pid) if "resource_tracker" not in Path(f"/proc/{c}/cmdline").read_text()]
        if len(kids) >= n:
            return kids
        time.sleep(0.05)
    raise AssertionError(f"the sweep started no {n} workers in {timeout} s")


def test_sigint_to_a_worker_stores_nothing_wrong_and_stdout_stays_json(tmp_path: Path, reference: pd.DataFrame) -> None:
    cmd = [sys.executable, "-m", "lcpersona", "sweep", "--n", str(N), "--seed", str(SEED), "--workers", "2",
           "--out", str(tmp_path), "--json", "--scenarios", "paper"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    workers = _wait_for_workers(proc, 2)
    sent = 0
    while proc.poll() is None and sent < 400:  # SIGINT to one worker, over and over, while it solves QPs
        try:
            os.kill(workers[0], signal.SIGINT)
            sent += 1
        except ProcessLookupError:
            break
        time.sleep(0.02)
    stdout, stderr = proc.communicate(timeout=300)
    assert sent >= 20
    assert proc.returncode == 0, stderr
    summary = json.loads(stdout)  # stdout carries only the JSON
    assert summary["computed"] == N and summary["pending"] == 0
    assert "interrupted" not in stdout.lower()
    res = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stderr
    again = json.loads(res.stdout)
    assert again["skipped"] == N and again["computed"] == 0
    pd.testing.assert_frame_equal(frame(tmp_path), reference)


def test_killing_the_parent_takes_its_workers_along(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "lcpersona", "sweep", "--n", "40", "--workers", "2", "--out", str(tmp_path)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, text=True)
    workers = _wait_for_workers(proc, 2)
    os.kill(proc.pid, signal.SIGKILL)  # the parent alone, not its process group
    proc.wait(timeout=30)
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers)


def _claim(out: str, seed: int, barrier: object, results: object) -> None:
    from lcpersona.dataset.design import design_hash

    d = space_filling(2, seed=seed)
    store = SampleStore(Path(out) / "samples.sqlite")
    meta = {"design_hash": design_hash(d), "kind": d.kind, "seed": seed, "n": len(d), "description": {}}
    barrier.wait(timeout=30)  # type: ignore[attr-defined]
    try:
        store.claim(meta, resume=True)
        results.put((seed, "won"))  # type: ignore[attr-defined]
        time.sleep(1.0)  # hold the folder while the other tries
    except DatasetError as exc:
        results.put((seed, str(exc)))  # type: ignore[attr-defined]
    finally:
        store.close()


def test_two_concurrent_claims_of_one_folder_exactly_one_wins(tmp_path: Path) -> None:
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    for trial in range(3):
        out = tmp_path / f"t{trial}"
        out.mkdir()
        barrier, results = ctx.Barrier(2), ctx.Queue()
        procs = [ctx.Process(target=_claim, args=(str(out), seed, barrier, results)) for seed in (0, 1)]
        for p in procs:
            p.start()
        got = dict(results.get(timeout=60) for _ in procs)
        for p in procs:
            p.join(timeout=60)
        winners = [s for s, r in got.items() if r == "won"]
        assert len(winners) == 1, got
        loser = 1 - winners[0]
        assert "in use by another running sweep" in got[loser] or "holds another sweep" in got[loser]
        with SampleStore(out / "samples.sqlite") as s:
            assert s.meta()["seed"] == winners[0]
        # once the winner is gone, the loser's design is still refused, by the options that made the store
        with pytest.raises(DatasetError) as info:
            run_design(space_filling(2, seed=loser), out, workers=1, resume=True, scenarios=PAPER)
        assert f"--design space-filling --n 2 --seed {winners[0]} (2 samples)" in str(info.value)
        assert f"this one is --design space-filling --n 2 --seed {loser}" in str(info.value)


def test_a_suite_sweep_keeps_every_scenarios_kpis_and_clusters_on_their_means(tmp_path: Path) -> None:
    from lcpersona.sim.suite import SUITE

    stats = run_design(space_filling(2, seed=SEED), tmp_path, workers=2)  # the default: the whole suite
    assert stats.computed == 2
    with SampleStore(tmp_path / "samples.sqlite") as s:
        df = s.frame()
        assert s.meta()["scenarios"] == list(SUITE)
    assert df["valid"].any()  # so the checks below run on at least one sample
    for _, row in df.iterrows():
        per = json.loads(row["per_scenario"])
        assert list(per) == list(SUITE)
        if row["valid"]:
            assert all(p["valid"] and p["n_lane_changes"] >= 1 for p in per.values())
            for k in ("T_lc", "max_abs_ay", "E_ay"):
                assert row[k] == pytest.approx(sum(p[k] for p in per.values()) / len(SUITE), rel=1e-12)
            assert row["n_lane_changes"] == sum(p["n_lane_changes"] for p in per.values())
