"""Number checks for the public constructors, with the two error wordings lcpersona uses:

- ``check_range``: scikit-learn's, "The 'x' parameter of Owner must be a float in the range
  (0, inf). Got -1 instead." (parameter sets, configurations);
- ``check_finite``: "Owner.x must be a finite number. Got nan instead." (planning problems).

Booleans are not numbers; NaN and infinity are refused unless the range is open to infinity.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["check_finite", "check_range", "is_number", "shown", "to_float"]


def is_number(value: Any) -> bool:
    """An int or float that is not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_range(
    owner: str,
    name: str,
    value: Any,
    *,
    low: float,
    high: float,
    low_open: bool,
    high_open: bool,
    error: type[Exception],
) -> None:
    """Raise ``error`` unless ``value`` is a finite number in the interval from low to high."""
    ok = is_number(value) and math.isfinite(value)
    ok = ok and (value > low if low_open else value >= low) and (value < high if high_open else value <= high)
    if not ok:
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise error(
            f"The {name!r} parameter of {owner} must be a float in the range {interval}. Got {value!r} instead."
        )


def check_closed_ranges(
    owner: str, obj: object, ranges: tuple[tuple[str, float, float], ...], error: type[Exception]
) -> None:
    """:func:`check_range` on each attribute ``name`` of ``obj`` against the closed ``[low, high]``."""
    for name, low, high in ranges:
        check_range(owner, name, getattr(obj, name), low=low, high=high, low_open=False, high_open=False, error=error)


def check_finite(owner: str, obj: object, names: tuple[str, ...], error: type[Exception]) -> None:
    """Raise ``error`` for the first attribute of ``obj`` in ``names`` that is not a finite number."""
    for name in names:
        value = getattr(obj, name)
        if not (is_number(value) and math.isfinite(value)):
            raise error(f"{owner}.{name} must be a finite number. Got {value!r} instead.")


def shown(value: Any, limit: int = 40) -> str:
    """``repr(value)`` short enough for a one-line message: a 400-digit integer becomes
    "an integer of 400 digits", a long string its start and its length."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**18:
        return f"an integer of {len(str(abs(value)))} digits"
    text = repr(value)
    if len(text) <= limit:
        return text
    size = f"{len(value):,} characters" if isinstance(value, str) else f"{len(text):,} characters shown"
    return f"{text[: limit - 8]}... ({size})"


def to_float(raw: Any, *, strings: bool = False) -> float:
    """``raw`` as a float, or ``ValueError`` saying why not: booleans are not numbers, a string
    is a number only where the file format has no other kind (``strings=True``: CSV), and an
    integer too large for a float (hundreds of digits) is refused rather than overflowing."""
    if isinstance(raw, bool):
        raise ValueError("a boolean is not a number")
    if isinstance(raw, str) and not strings:
        raise ValueError("a quoted string is not a number, write it without quotes")
    if not isinstance(raw, (int, float, str)):
        raise ValueError(f"a {type(raw).__name__} is not a number")
    try:
        return float(raw)
    except OverflowError:
        raise ValueError("too large for a float") from None
