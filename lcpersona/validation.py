"""Number checks for the public constructors, with the two error wordings lcpersona uses:

- ``check_range``: scikit-learn's, "The 'x' parameter of Owner must be a float in the range
  (0, inf). Got -1 instead." (parameter sets, configurations);
- ``check_finite``: "Owner.x must be a finite number. Got nan instead." (planning problems).

Booleans are not numbers; NaN and infinity are refused unless the range is open to infinity.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["check_finite", "check_range", "is_number"]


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
