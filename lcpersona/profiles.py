"""Passenger profiles: a passenger's current style and intensity, and the history of what they
said, kept in SQLite under the cache folder (``$LCPERSONA_CACHE/profiles.sqlite``).

How a turn moves the profile (:func:`apply_turn`; steps: small 0.1, normal 0.2, large 0.4):

- ``request``: sets the style and the interpreted intensity: the wording's X on the dial
  (:func:`lcpersona.interpret.model.levels.intensity_score`: "a tiny bit" 0.1, "a bit" 0.2, none 0.5,
  "much" 0.8, "extremely" 0.9, "as fast as possible" 1.0), else its level's (L1 0.2, L2 0.5, L3 0.8);
  a request the interpreter refuses as uncertain changes nothing;
- ``more`` / ``less``: intensity up / down within the style; below 0 an aggressive or
  conservative passenger moves to normal at 0.5, normal stays at 0; 1 is the top;
- ``livelier`` / ``calmer``: along the ladder of dynamism, conservative 1 -> 0, normal,
  aggressive 0 -> 1. Inside aggressive (conservative) livelier raises (lowers) the intensity;
  past a style's mild end the passenger moves to normal at 0.5; from normal, livelier goes to
  aggressive and calmer to conservative, at the intensity the step leaves after crossing
  normal's half-width of 0.2 (a small or normal step lands at 0, a large one at 0.2);
- ``keep``: nothing changes.

A new passenger starts as normal at 0.5. Every update runs in one ``BEGIN IMMEDIATE``
transaction, so two processes updating one passenger never lose a turn.
"""

from __future__ import annotations

import json
import os
import re
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lcpersona.errors import ProfileError
from lcpersona.intensity import LEVEL_INTENSITY
from lcpersona.params import Level, Style

__all__ = [
    "DEFAULT_STATE",
    "HistoryEntry",
    "Profile",
    "ProfileStore",
    "TurnResult",
    "apply_request",
    "apply_turn",
    "check_passenger",
    "take_turn",
]

DEFAULT_STATE: tuple[Style, float] = (Style.NORMAL, 0.5)
NORMAL_ENTRY = 0.5  # where a passenger lands in normal
NORMAL_HALF_WIDTH = 0.2  # a step out of normal first crosses this much
_ID = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.@-]{0,63}")  # whole string: fullmatch (a "$" admits a trailing newline)
SCHEMA_VERSION = 1


def check_passenger(passenger: str) -> str:
    """A passenger id: 1-64 letters, digits, ``_ . @ -`` (starting with a letter or digit)."""
    if not isinstance(passenger, str) or not _ID.fullmatch(passenger):
        raise ProfileError(
            f"Bad passenger id {passenger!r}; allowed: 1-64 letters, digits, '_', '.', '@' or '-', "
            "starting with a letter or digit."
        )
    return passenger


def _clip(x: float) -> float:
    return round(min(max(x, 0.0), 1.0), 6)


def apply_turn(style: Style, intensity: float, kind: str, delta: float, *, level: str = "") -> tuple[Style, float]:
    """The (style, intensity) after a turn of ``kind`` (see the module docstring); ``level`` is the
    interpreted level of a request, ``delta`` the step of a directional turn."""
    if kind == "request":
        raise ProfileError("A request sets the style itself: use apply_request.")
    if kind == "keep":
        return style, intensity
    if kind in ("more", "less"):
        x = intensity + (delta if kind == "more" else -delta)
        if x < 0.0 and style is not Style.NORMAL:
            return Style.NORMAL, NORMAL_ENTRY
        return style, _clip(x)
    if kind not in ("livelier", "calmer"):
        raise ProfileError(f"Unknown turn kind {kind!r}; allowed: request, calmer, livelier, keep, more, less.")
    up = kind == "livelier"
    if style is Style.NORMAL:
        return (Style.AGGRESSIVE if up else Style.CONSERVATIVE), _clip(delta - NORMAL_HALF_WIDTH)
    toward = (style is Style.AGGRESSIVE) == up  # further into the style, or back towards normal
    x = intensity + (delta if toward else -delta)
    if x < 0.0:
        return Style.NORMAL, NORMAL_ENTRY
    return style, _clip(x)


def apply_request(style: str, level: str, intensity: float | None = None) -> tuple[Style, float]:
    """The (style, intensity) a request sets: its interpreted ``intensity`` (clipped to [0, 1]), else
    its level's."""
    if intensity is None:
        return Style.parse(style), LEVEL_INTENSITY[Level.parse(level or "L2")]
    return Style.parse(style), _clip(float(intensity))


@dataclass(frozen=True)
class HistoryEntry:
    """One turn of a passenger: when, what was said, how it was read, the state before and after."""

    at: float
    text: str
    kind: str
    step: str
    interpretation: dict[str, Any]
    before: tuple[str, float]
    after: tuple[str, float]

    def as_dict(self) -> dict[str, Any]:
        return {
            "at": self.at, "text": self.text, "kind": self.kind, "step": self.step or None,
            "interpretation": self.interpretation,
            "before": {"style": self.before[0], "intensity": self.before[1]},
            "after": {"style": self.after[0], "intensity": self.after[1]},
        }  # fmt: skip


@dataclass(frozen=True)
class Profile:
    """A passenger's current style and intensity and their history (oldest first)."""

    passenger: str
    style: Style
    intensity: float
    history: list[HistoryEntry] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        return {
            "passenger": self.passenger,
            "style": self.style.value,
            "intensity": self.intensity,
            "turns": len(self.history),
            "history": [h.as_dict() for h in self.history],
        }


class ProfileStore:
    """The profiles database (``path``; default ``$LCPERSONA_CACHE/profiles.sqlite``)."""

    def __init__(self, path: str | Path | None = None) -> None:
        if path is None:
            from lcpersona.cache import default_cache_dir

            path = default_cache_dir() / "profiles.sqlite"
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ProfileError(
                f"{self.path.parent}: cannot create the profile folder ({exc.strerror or exc})."
            ) from None
        try:
            self._db = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.executescript(
                """
                CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
                CREATE TABLE IF NOT EXISTS profiles (
                    passenger TEXT PRIMARY KEY, style TEXT NOT NULL, intensity REAL NOT NULL,
                    updated_at REAL NOT NULL);
                CREATE TABLE IF NOT EXISTS history (
                    id INTEGER PRIMARY KEY AUTOINCREMENT, passenger TEXT NOT NULL, at REAL NOT NULL,
                    text TEXT NOT NULL, kind TEXT NOT NULL, step TEXT NOT NULL, interpretation TEXT NOT NULL,
                    style_before TEXT NOT NULL, intensity_before REAL NOT NULL,
                    style_after TEXT NOT NULL, intensity_after REAL NOT NULL);
                CREATE INDEX IF NOT EXISTS history_passenger ON history (passenger, id);
                """
            )
            row = self._db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
            if row is None:
                self._db.execute("INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
            elif row[0] != str(SCHEMA_VERSION):
                raise ProfileError(f"{self.path}: profile schema {row[0]}, this lcpersona reads {SCHEMA_VERSION}.")
        except sqlite3.DatabaseError as exc:
            raise ProfileError(f"{self.path}: not a profile database ({exc}).") from None

    def check_writable(self) -> None:
        """Raise :class:`ProfileError` now when a turn could not be stored (a read-only folder or
        file), before a caller spends a minute loading the interpreter."""
        for target in (self.path, self.path.parent):
            if target.exists() and not os.access(target, os.W_OK):
                raise ProfileError(f"{target}: the profile store is not writable; a turn cannot be recorded.")
        try:
            self._db.execute("BEGIN IMMEDIATE")
            self._db.execute("ROLLBACK")
        except sqlite3.DatabaseError as exc:
            raise ProfileError(f"{self.path}: cannot update the profiles ({exc}).") from None

    def close(self) -> None:
        self._db.close()

    def __enter__(self) -> ProfileStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        try:
            self._db.execute("BEGIN IMMEDIATE")
        except sqlite3.DatabaseError as exc:
            raise ProfileError(f"{self.path}: cannot update the profiles ({exc}).") from None
        try:
            yield self._db
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    def _state(self, db: sqlite3.Connection, passenger: str) -> tuple[Style, float] | None:
        row = db.execute("SELECT style, intensity FROM profiles WHERE passenger = ?", (passenger,)).fetchone()
        return (Style.parse(row[0]), float(row[1])) if row else None

    def get(self, passenger: str) -> Profile | None:
        """The profile, or None for a passenger never seen."""
        check_passenger(passenger)
        state = self._state(self._db, passenger)
        if state is None:
            return None
        rows = self._db.execute(
            "SELECT at, text, kind, step, interpretation, style_before, intensity_before, style_after, "
            "intensity_after FROM history WHERE passenger = ? ORDER BY id",
            (passenger,),
        ).fetchall()
        history = [
            HistoryEntry(r[0], r[1], r[2], r[3], json.loads(r[4]), (r[5], float(r[6])), (r[7], float(r[8])))
            for r in rows
        ]
        return Profile(passenger, state[0], state[1], history)

    def state(self, passenger: str) -> tuple[Style, float]:
        """The current (style, intensity); :data:`DEFAULT_STATE` for a new passenger."""
        check_passenger(passenger)
        return self._state(self._db, passenger) or DEFAULT_STATE

    def record(
        self, passenger: str, text: str, kind: str, *, step: str = "", delta: float = 0.0, style: str = "",
        level: str = "", intensity: float | None = None, interpretation: dict[str, Any] | None = None,
    ) -> HistoryEntry:  # fmt: skip
        """Apply one turn to the passenger's profile and append it to the history, atomically."""
        check_passenger(passenger)
        with self._transaction() as db:
            before = self._state(db, passenger) or DEFAULT_STATE
            if kind == "request":
                after = apply_request(style, level, intensity)
            else:
                after = apply_turn(before[0], before[1], kind, delta)
            now = time.time()
            db.execute(
                "INSERT INTO profiles VALUES (?, ?, ?, ?) ON CONFLICT(passenger) DO UPDATE SET "
                "style = excluded.style, intensity = excluded.intensity, updated_at = excluded.updated_at",
                (passenger, after[0].value, after[1], now),
            )
            info = interpretation or {}
            db.execute(
                "INSERT INTO history (passenger, at, text, kind, step, interpretation, style_before, "
                "intensity_before, style_after, intensity_after) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (passenger, now, text, kind, step, json.dumps(info), before[0].value, before[1], after[0].value,
                 after[1]),
            )  # fmt: skip
        return HistoryEntry(now, text, kind, step, info, (before[0].value, before[1]), (after[0].value, after[1]))

    def reset(self, passenger: str) -> bool:
        """Forget the passenger (profile and history); False when there was nothing to forget."""
        check_passenger(passenger)
        with self._transaction() as db:
            n = db.execute("DELETE FROM profiles WHERE passenger = ?", (passenger,)).rowcount
            db.execute("DELETE FROM history WHERE passenger = ?", (passenger,))
        return bool(n)


@dataclass(frozen=True)
class TurnResult:
    """One turn of a passenger, taken: how it was read, and the profile entry it made."""

    turn: Any  # lcpersona.interpret.feedback.Turn
    interpretation: Any  # lcpersona.interpret.model.classifier.Interpretation | None (a request only)
    entry: HistoryEntry
    uncertain_reason: str = ""  # the text could not be read (lcpersona.interpret.rules.abstain): nothing changed

    @property
    def style(self) -> Style:
        return Style.parse(self.entry.after[0])

    @property
    def intensity(self) -> float:
        return self.entry.after[1]

    def as_dict(self) -> dict[str, Any]:
        return {
            "turn": self.turn.as_dict(),
            "uncertain": bool(self.uncertain_reason) or bool(getattr(self.interpretation, "uncertain", False)),
            "reason": self.uncertain_reason or getattr(self.interpretation, "reason", "") or None,
            "before": {"style": self.entry.before[0], "intensity": self.entry.before[1]},
            "after": {"style": self.entry.after[0], "intensity": self.entry.after[1]},
        }


def _classify(interpreter: Any, text: str, current: str) -> Any:
    """``interpreter``'s reading of ``text``; one that takes the passenger's ``current`` style
    (:func:`lcpersona.interpret.model.decision.decide`) never escalates from it on an uncertain answer."""
    import inspect

    batch = getattr(interpreter, "classify_batch", None)
    if batch is not None and "current" in inspect.signature(batch).parameters:
        return batch([text], current=current)[0]
    return interpreter.classify(text)


def take_turn(store: ProfileStore, passenger: str, text: str, *, interpreter: Any, recognizer: Any) -> TurnResult:
    """Read ``text`` as a turn of ``passenger`` (request or feedback, :mod:`lcpersona.interpret.feedback`),
    interpret a request with ``interpreter`` (any backend with ``classify``), and record it."""
    from lcpersona.interpret.feedback import Turn
    from lcpersona.interpret.rules.abstain import check_text

    check_passenger(passenger)
    reason = check_text(text)
    if reason:  # nothing to act on: the profile stays as it is, the turn is kept with the reason
        turn = Turn(text, "keep", "", 0.0)
        entry = store.record(passenger, text, "keep", interpretation={"uncertain": True, "reason": reason})
        return TurnResult(turn, None, entry, reason)
    turn = recognizer.recognise(text)
    interpretation = None
    if turn.kind == "request":
        interpretation = _classify(interpreter, text, store.state(passenger)[0].value)
        if getattr(interpretation, "uncertain", False):  # not a readable driving request: nothing changes
            entry = store.record(passenger, text, "keep", interpretation={**interpretation.as_dict(),
                                                                          "turn": turn.as_dict()})  # fmt: skip
            return TurnResult(turn, interpretation, entry, interpretation.reason)
        entry = store.record(
            passenger, text, "request", style=interpretation.style, level=interpretation.level,
            intensity=getattr(interpretation, "intensity", None),
            interpretation={**interpretation.as_dict(), "turn": turn.as_dict()},
        )  # fmt: skip
    else:
        entry = store.record(
            passenger, text, turn.kind, step=turn.step, delta=turn.delta, interpretation={"turn": turn.as_dict()}
        )
    return TurnResult(turn, interpretation, entry)
