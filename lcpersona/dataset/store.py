"""Durable sample store: one SQLite file, one row per finished sample, committed at once.

A sweep killed at any moment (Ctrl-C or kill -9) loses at most the samples that were running;
every committed row survives (WAL journal), and a resumed sweep skips the ids it finds.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sqlite3
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd

from lcpersona.errors import DatasetError
from lcpersona.files import describe_os_error
from lcpersona.params import PARAM_NAMES
from lcpersona.sim.kpi import KPI_NAMES

__all__ = ["SampleStore", "describe_design"]

COLUMNS: tuple[str, ...] = (
    "id", *PARAM_NAMES, "seed", "version", "valid", "reason", "n_lane_changes", *KPI_NAMES, "wall_s",
    "per_scenario",
)  # fmt: skip


def describe_design(meta: dict[str, Any]) -> str:
    """'--design space-filling --n 465 --seed 0' from a store's metadata: the options that made it."""
    kind = str(meta.get("kind", "?")).replace("_", "-").replace("full-", "")
    desc = meta.get("description") or {}
    parts = [f"--design {kind}"]
    if kind == "space-filling":
        parts.append(f"--n {meta.get('n', '?')}")
    elif kind == "factorial" and isinstance(desc, dict) and desc.get("subset"):
        parts.append(f"--factors {','.join(desc['subset'])}")
    if isinstance(desc, dict) and desc.get("file"):
        parts.append(f"--design-file {desc['file']}")
    parts.append(f"--seed {meta.get('seed', '?')}")
    if meta.get("vehicle", "kinematic") != "kinematic":
        parts.append(f"--vehicle {meta['vehicle']}")
    if meta.get("scenarios") and list(meta["scenarios"]) != ["three_vehicle"]:
        parts.append(f"--scenarios {','.join(meta['scenarios'])}")
    return " ".join(parts) + f" ({meta.get('n', '?')} samples)"


class SampleStore:
    """The SQLite store of one sweep (``samples.sqlite`` in the sweep's output folder)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock_fd: int | None = None
        existed = self.path.exists()
        try:
            self._open()
        except BaseException:
            if not existed:  # a store this call began (a full disk): gone again, not a 4 KB stub
                with contextlib.suppress(Exception):
                    self._db.close()
                self.remove_files()
            raise

    def _open(self) -> None:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            # switching to WAL takes a lock the busy timeout does not wait for: retry while another
            # process opens the same store
            deadline = time.monotonic() + 30.0
            while True:
                try:
                    self._db.execute("PRAGMA journal_mode=WAL")
                    break
                except sqlite3.OperationalError as exc:
                    if "locked" not in str(exc) or time.monotonic() > deadline:
                        raise
                    time.sleep(0.02)
            self._db.execute("PRAGMA synchronous=FULL")
            cols = ", ".join(
                ["id INTEGER PRIMARY KEY"]
                + [f"{c} REAL" for c in PARAM_NAMES]
                + ["seed INTEGER", "version TEXT", "valid INTEGER", "reason TEXT", "n_lane_changes INTEGER"]
                + [f"{c} REAL" for c in KPI_NAMES]
                + ["wall_s REAL", "per_scenario TEXT"]
            )
            with self._tx():
                self._db.execute(f"CREATE TABLE IF NOT EXISTS samples ({cols})")
                self._db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
                have = {r[1] for r in self._db.execute("PRAGMA table_info(samples)")}
                if "per_scenario" not in have:  # a store made before the scenario suite
                    self._db.execute("ALTER TABLE samples ADD COLUMN per_scenario TEXT")
        except sqlite3.DatabaseError as exc:
            raise DatasetError(f"{self.path}: not a usable sample store ({exc}).") from None
        except OSError as exc:
            raise DatasetError(f"{self.path}: cannot open the sample store ({describe_os_error(exc)}).") from None

    @contextlib.contextmanager
    def _tx(self) -> Iterator[None]:
        """One write transaction, taken before the first read (``BEGIN IMMEDIATE``)."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    def close(self) -> None:
        self._release()
        self._db.close()

    @property
    def claimed(self) -> bool:
        """Whether this process holds the folder's lock (:meth:`claim` succeeded)."""
        return self._lock_fd is not None

    def remove_files(self) -> None:
        """Delete the (closed) store's files: the database, its WAL files and the lock."""
        for suffix in ("", "-wal", "-shm", ".lock"):
            with contextlib.suppress(FileNotFoundError):
                self.path.with_name(self.path.name + suffix).unlink()

    def __enter__(self) -> SampleStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ meta
    def meta(self) -> dict[str, Any]:
        return {k: json.loads(v) for k, v in self._db.execute("SELECT key, value FROM meta")}

    def _lock(self) -> None:
        """Hold ``samples.sqlite.lock`` for as long as this sweep runs: a second sweep on the
        folder is refused while the first one is alive (the lock dies with its process)."""
        lock_path = self.path.with_name(self.path.name + ".lock")
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise DatasetError(
                f"{self.path.parent} is in use by another running sweep (pid {holder}); "
                "wait for it or use another --out."
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._lock_fd = fd

    def _release(self) -> None:
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
                os.close(self._lock_fd)
            self._lock_fd = None

    def claim(self, meta: dict[str, Any], *, resume: bool) -> None:
        """Bind the store to a sweep, in one transaction and under the folder's lock. A store of
        another sweep, a store in use by a running sweep, or a non-empty store without ``resume``
        is refused (nothing is overwritten)."""
        self._lock()
        try:
            with self._tx():
                have = self.meta()
                n_done = self.count()
                if have and have.get("design_hash") != meta["design_hash"]:
                    raise DatasetError(
                        f"{self.path.parent} holds another sweep ({describe_design(have)}, {n_done} samples stored); "
                        f"this one is {describe_design(meta)}. Use a new --out, or the original options to resume it."
                    )
                if n_done and not resume:
                    raise DatasetError(
                        f"{self.path.parent} already holds {n_done} samples of this sweep; pass --resume to finish it."
                    )
                for k, v in meta.items():
                    self._db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (k, json.dumps(v)))
        except BaseException:
            self._release()
            raise

    # --------------------------------------------------------------- samples
    def done_ids(self) -> set[int]:
        return {int(r[0]) for r in self._db.execute("SELECT id FROM samples")}

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM samples").fetchone()[0])

    def add(self, row: dict[str, Any]) -> None:
        """Insert one finished sample and commit (an id written twice keeps one row)."""
        values = [row.get(c) for c in COLUMNS]
        placeholders = ", ".join("?" for _ in COLUMNS)
        with self._tx():
            self._db.execute(f"INSERT OR REPLACE INTO samples ({', '.join(COLUMNS)}) VALUES ({placeholders})", values)

    def frame(self) -> pd.DataFrame:
        """All samples, ordered by id."""
        df = pd.read_sql_query("SELECT * FROM samples ORDER BY id", self._db)
        df["valid"] = df["valid"].astype(bool)
        return df
