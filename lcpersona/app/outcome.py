"""What every application call returns, and how a long call reports an interruption.

An :class:`Outcome` is what the CLI prints and the HTTP service would send: one JSON-able object
(:meth:`Outcome.as_dict`), the same result as text for a terminal (:meth:`Outcome.lines`), warnings
for stderr, and the exit code (0, or 1 when part of the work is missing). The application layer never
prints; it raises :class:`~lcpersona.errors.LcPersonaError` for bad input and :class:`Interrupted`
when Ctrl-C stopped a batch (with what was kept and how to resume)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TypeVar

__all__ = ["Interrupted", "Outcome", "folder", "names"]

T = TypeVar("T")


class Interrupted(Exception):  # noqa: N818 - not an error: the user stopped the work
    """Ctrl-C stopped a batch; the message says what was kept (the CLI exits with 130)."""


@dataclass
class Outcome:
    """A finished call: ``data`` (the ``--json`` object), ``text`` (the terminal lines), warnings for
    stderr and the exit code."""

    data: dict[str, Any] = field(default_factory=dict)
    text: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    exit_code: int = 0

    def as_dict(self) -> dict[str, Any]:
        """The result as one JSON-able object."""
        return self.data

    def lines(self) -> list[str]:
        """The result as text."""
        return self.text


def folder(path: str | Any) -> str:
    """A folder as a message names it: with one trailing slash (``run/``, not ``run//``)."""
    return str(path).rstrip("/") + "/"


def names(value: str | Sequence[str] | None, parse: Callable[[str], T], everything: tuple[T, ...]) -> tuple[T, ...]:
    """A comma-separated subset (None: all), each parsed (one-line error on a bad name), in order,
    without repeats."""
    if value is None:
        return everything
    items = value.split(",") if isinstance(value, str) else list(value)
    picked = tuple(parse(x.strip()) for x in items if x.strip())
    return tuple(dict.fromkeys(picked)) or everything
