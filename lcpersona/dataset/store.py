"""Durable sample store: one SQLite file, one row per finished sample, committed at once.

A sweep killed at any moment (Ctrl-C or kill -9) loses at most the samples that were running;
every committed row survives (WAL journal), and a resumed sweep skips the ids it finds.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Any

import pandas as pd

from lcpersona.errors import DatasetError
from lcpersona.params import PARAM_NAMES
from lcpersona.sim.kpi import KPI_NAMES

__all__ = ["SampleStore"]

COLUMNS: tuple[str, ...] = (
    "id", *PARAM_NAMES, "seed", "version", "valid", "reason", "n_lane_changes", *KPI_NAMES, "wall_s",
)  # fmt: skip


class SampleStore:
    """The SQLite store of one sweep (``samples.sqlite`` in the sweep's output folder)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._db = sqlite3.connect(self.path, timeout=30.0)
        self._db.execute("PRAGMA journal_mode=WAL")
        self._db.execute("PRAGMA synchronous=FULL")
        cols = ", ".join(
            ["id INTEGER PRIMARY KEY"]
            + [f"{c} REAL" for c in PARAM_NAMES]
            + ["seed INTEGER", "version TEXT", "valid INTEGER", "reason TEXT", "n_lane_changes INTEGER"]
            + [f"{c} REAL" for c in KPI_NAMES]
            + ["wall_s REAL"]
        )
        self._db.execute(f"CREATE TABLE IF NOT EXISTS samples ({cols})")
        self._db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        self._db.commit()

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> SampleStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ meta
    def meta(self) -> dict[str, Any]:
        return {k: json.loads(v) for k, v in self._db.execute("SELECT key, value FROM meta")}

    def claim(self, meta: dict[str, Any], *, resume: bool) -> None:
        """Bind the store to a sweep. A store of another sweep, or a non-empty store without
        ``resume``, is refused (nothing is overwritten)."""
        have = self.meta()
        n_done = self.count()
        if have and have.get("design_hash") != meta["design_hash"]:
            raise DatasetError(
                f"{self.path} holds another sweep (design {have.get('design_hash')}, {n_done} samples); "
                "use a new --out, or the same design and seed to resume it."
            )
        if n_done and not resume:
            raise DatasetError(f"{self.path} already holds {n_done} samples of this sweep; pass --resume to finish it.")
        with self._db:
            for k, v in meta.items():
                self._db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (k, json.dumps(v)))

    # --------------------------------------------------------------- samples
    def done_ids(self) -> set[int]:
        return {int(r[0]) for r in self._db.execute("SELECT id FROM samples")}

    def count(self) -> int:
        return int(self._db.execute("SELECT COUNT(*) FROM samples").fetchone()[0])

    def add(self, row: dict[str, Any]) -> None:
        """Insert one finished sample and commit (an id written twice keeps one row)."""
        values = [row.get(c) for c in COLUMNS]
        placeholders = ", ".join("?" for _ in COLUMNS)
        with self._db:
            self._db.execute(f"INSERT OR REPLACE INTO samples ({', '.join(COLUMNS)}) VALUES ({placeholders})", values)

    def frame(self) -> pd.DataFrame:
        """All samples, ordered by id."""
        df = pd.read_sql_query("SELECT * FROM samples ORDER BY id", self._db)
        df["valid"] = df["valid"].astype(bool)
        return df
