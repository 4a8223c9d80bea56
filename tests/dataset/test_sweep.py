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
from lcpersona.dataset.runner import run_design
from lcpersona.dataset.store import SampleStore
from lcpersona.errors import DatasetError

N = 10
SEED = 7


def frame(out: Path) -> pd.DataFrame:
    with SampleStore(out / "samples.sqlite") as s:
        return s.frame().drop(columns=["wall_s"])


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    out = tmp_path_factory.mktemp("ref")
    stats = run_design(space_filling(N, seed=SEED), out, workers=2)
    assert stats.computed == N
    return frame(out)


def test_sweep_stores_every_sample_once(reference: pd.DataFrame) -> None:
    assert list(reference["id"]) == list(range(N))
    assert reference["valid"].sum() >= N // 2
    valid = reference[reference["valid"]]
    assert (valid["T_lc"] > 1.0).all() and (valid["n_lane_changes"] >= 2).all()


def test_sigkill_then_resume_finishes_without_loss_or_duplicates(tmp_path: Path, reference: pd.DataFrame) -> None:
    cmd = [sys.executable, "-m", "lcpersona", "sweep", "--n", str(N), "--seed", str(SEED), "--workers", "2",
           "--out", str(tmp_path)]  # fmt: skip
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
    stats = run_design(space_filling(N, seed=SEED), tmp_path, workers=2, executor="dask")
    assert stats.computed == N
    pd.testing.assert_frame_equal(frame(tmp_path), reference)


def test_store_refuses_to_mix_sweeps(tmp_path: Path) -> None:
    run_design(space_filling(2, seed=1), tmp_path, workers=1)
    with pytest.raises(DatasetError, match="already holds 2 samples of this sweep; pass --resume"):
        run_design(space_filling(2, seed=1), tmp_path, workers=1)
    with pytest.raises(DatasetError, match="holds another sweep"):
        run_design(space_filling(2, seed=2), tmp_path, workers=1, resume=True)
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
