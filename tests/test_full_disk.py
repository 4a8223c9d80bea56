"""A full disk: every output is either complete or absent, and the error is one line.

Where the test can mount a small tmpfs (root on Linux) the disk is really full; elsewhere ENOSPC
is injected at the write call (the fsync of the temporary file)."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

from lcpersona.cli import run
from lcpersona.dataset.design import space_filling
from lcpersona.dataset.report import write_outputs
from lcpersona.dataset.store import SampleStore
from lcpersona.dataset.sweep import run_design
from lcpersona.errors import DatasetError, OutputError


@contextlib.contextmanager
def small_disk(path: Path, size: str, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A folder on a ``size`` tmpfs, or (where mounting is not allowed) a folder whose writes fail
    with ENOSPC once ``size`` bytes are written."""
    path.mkdir()
    mounted = False
    if os.geteuid() == 0:
        res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                             capture_output=True, check=False)  # fmt: skip
        mounted = res.returncode == 0
    if not mounted:
        limit = int(size.rstrip("k")) * 1024
        real_fsync = os.fsync

        def fsync(fd: int) -> None:
            if os.fstat(fd).st_size > limit:
                raise OSError(errno.ENOSPC, "No space left on device")
            real_fsync(fd)

        monkeypatch.setattr(os, "fsync", fsync)
    try:
        yield path
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(path)], check=False)


def _complete_or_absent(folder: Path) -> None:
    if not folder.exists():  # a failed command removes the output folder it created while still empty
        return
    names = {p.name for p in folder.iterdir()}
    assert not [n for n in names if n.endswith(".tmp")], names
    if "trace.csv" in names:
        text = (folder / "trace.csv").read_text()
        assert text.endswith("\n") and len(pd.read_csv(folder / "trace.csv")) > 100
    if "figure.png" in names:
        assert (folder / "figure.png").read_bytes()[-8:-4] == b"IEND"
    if "summary.json" in names:
        json.loads((folder / "summary.json").read_text())


def test_drive_on_a_full_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    with small_disk(tmp_path / "disk", "64k", monkeypatch) as disk:
        out = disk / "run"
        code = run(["drive", "--style", "aggressive", "--level", "L3", "--out", str(out)])
        _, err = capsys.readouterr()
        assert code == 2
        assert err.strip().splitlines() == [f"Error: {out / 'trace.csv'}: cannot write (no space left on device)."]
        _complete_or_absent(out)
        assert not (out / "summary.json").exists()  # the summary is written last: the run is not complete
        assert not out.exists()  # its first file failed: the folder the drive created is gone again


def test_classify_batch_output_on_a_full_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    commands = tmp_path / "c.txt"
    commands.write_text("\n".join(f"please drive a bit faster, request {i}" for i in range(300)) + "\n")
    with small_disk(tmp_path / "disk", "16k", monkeypatch) as disk:
        out = disk / "out.jsonl"
        out.write_text('{"old": true}\n')
        code = run(["classify", "--input", str(commands), "--output", str(out)])
        _, err = capsys.readouterr()
        assert code == 2
        assert err.strip() == f"Error: {out}: cannot write (no space left on device)."
        assert out.read_text() == '{"old": true}\n'  # the old file is untouched
        assert sorted(p.name for p in disk.iterdir()) == ["out.jsonl"]


def test_sweep_outputs_on_a_full_disk_are_complete_or_absent(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    run_design(space_filling(12, seed=3), tmp_path / "sweep", workers=2, scenarios=("three_vehicle",))
    with SampleStore(tmp_path / "sweep" / "samples.sqlite") as s:
        frame = s.frame()
    analysis = None  # 12 samples are too few for the clustering; the tables are tested elsewhere
    calls = {"n": 0}
    real_fsync = os.fsync

    def fsync(fd: int) -> None:  # the 3rd output finds the disk full
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    out = tmp_path / "out"
    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OutputError, match=r"cannot write \(no space left on device\)"):
        write_outputs(frame, analysis, out)
    monkeypatch.undo()
    names = {p.name for p in out.iterdir()}
    assert not [n for n in names if ".tmp" in n]
    assert names == {"samples.csv", "samples.parquet"}  # two complete outputs, no summary, nothing torn
    assert len(pd.read_csv(out / "samples.csv")) == 12 and len(pd.read_parquet(out / "samples.parquet")) == 12
    summary = write_outputs(frame, analysis, out)  # with space again: everything, summary last
    assert json.loads((out / "summary.json").read_text()) == json.loads(json.dumps(summary))


def test_apollo_export_on_a_full_disk_changes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from lcpersona.interop.apollo import export_apollo
    from lcpersona.params import PAPER_TABLE

    with small_disk(tmp_path / "disk", "8k", monkeypatch) as disk:
        (disk / "filler").write_bytes(b"x" * 5000)
        with pytest.raises(OutputError, match=r"cannot write the Apollo export \(no space left on device\); "
                                              r"nothing was changed\."):  # fmt: skip
            export_apollo(PAPER_TABLE[("normal", "L2")], disk / "apollo")
        assert [p.name for p in (disk / "apollo").iterdir()] == []  # no partial set, no staging folder


def test_classify_with_the_cache_on_a_full_disk_warns_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The docs promise that an unwritable cache only costs a rebuild: a full disk included."""
    import sys

    with small_disk(tmp_path / "disk", "64k", monkeypatch) as disk:
        env = {**os.environ, "LCPERSONA_CACHE": str(disk / "cache")}  # the shared model files stay
        res = subprocess.run([sys.executable, "-m", "lcpersona", "classify", "--json", "take it easy, no rush"],
                             capture_output=True, text=True, env=env, timeout=900, check=False)  # fmt: skip
        assert res.returncode == 0, res.stderr[-2000:]
        assert json.loads(res.stdout)["style"] == "conservative"
        warnings = [ln for ln in res.stderr.splitlines() if "not writable" in ln or "not cached" in ln]
        assert len(warnings) == 1 and "Traceback" not in res.stderr, res.stderr[-2000:]
        assert not [p for p in disk.rglob("*.tmp")]


def test_a_sweep_whose_store_cannot_be_created_leaves_no_store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A 12 KB disk cannot hold an empty SQLite store with its WAL: no 4 KB samples.sqlite is left."""
    if os.geteuid() != 0:  # SQLite writes through its own file calls: only a real small disk fills up
        monkeypatch.setattr(SampleStore, "_open", _raise_enospc)
    with small_disk(tmp_path / "disk", "12k", monkeypatch) as disk:
        with pytest.raises(DatasetError, match=r"samples.sqlite: (not a usable sample store|cannot open)"):
            run_design(space_filling(1, seed=0), disk / "sw", workers=1, scenarios=("three_vehicle",))
        assert [p.name for p in (disk / "sw").iterdir()] == []


def _raise_enospc(self: SampleStore) -> None:
    self.path.write_bytes(b"\0" * 4096)  # what SQLite had written when the disk filled up
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_passenger_turn_on_a_read_only_cache_fails_before_any_model_loads(tmp_path: Path) -> None:
    """It used to spend 138 s rebuilding the index before its error."""
    import sys
    import time

    cache = tmp_path / "cache"
    cache.mkdir()
    mounted = False
    if os.geteuid() == 0:  # root writes through permissions: a read-only mount is the real thing
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(cache)],
                                 capture_output=True, check=False).returncode == 0  # fmt: skip
    try:
        (cache / "profiles.sqlite").write_bytes(b"")
        if mounted:
            subprocess.run(["mount", "-o", "remount,ro", str(cache)], check=True)
        else:
            cache.chmod(0o555)
            (cache / "profiles.sqlite").chmod(0o444)
        env = {**os.environ, "LCPERSONA_CACHE": str(cache)}
        t0 = time.monotonic()
        res = subprocess.run([sys.executable, "-m", "lcpersona", "classify", "--passenger", "ann", "hurry up"],
                             capture_output=True, text=True, env=env, timeout=300, check=False)  # fmt: skip
        took = time.monotonic() - t0
    finally:
        if mounted:
            subprocess.run(["umount", "-l", str(cache)], check=False)
        else:
            cache.chmod(0o755)
    assert res.returncode == 2, res.stderr[-1000:]
    assert res.stderr.strip().startswith("Error: ") and res.stderr.count("\n") == 1, res.stderr[-1000:]
    assert "profile" in res.stderr and "Traceback" not in res.stderr
    assert took < 10.0  # no index, no model (about 20 s here): the import of lcpersona and one SQLite open
