"""Which parameter set a command drives: a row of a style table, the intensity dial at X, or a
parameter file (the three exclude each other). ``drive`` and ``export apollo`` choose through
:func:`select_params` and report the :class:`Selection`."""

from __future__ import annotations

from dataclasses import dataclass

from lcpersona.errors import ParameterError
from lcpersona.intensity import IntensityDial, parse_intensity
from lcpersona.params import Level, Style, StyleParams

__all__ = ["Selection", "select_params"]


@dataclass(frozen=True)
class Selection:
    """A parameter set and where it came from (what ``drive`` and ``export`` report)."""

    params: StyleParams
    style: Style
    level: Level | None
    intensity: float | None
    table: str | None
    dial: str | None

    @property
    def label(self) -> str:
        """``"aggressive L2 (table paper)"`` or ``"aggressive X=0.7 (dial derived)"``."""
        if self.intensity is not None:
            return f"{self.style.value} X={self.intensity:g} (dial {self.dial})"
        if self.table is None:
            return f"{self.style.value} (parameter file)"
        return f"{self.style.value} {self.level.value if self.level else ''} (table {self.table})"


def select_params(
    style: Style | str,
    *,
    level: Level | str | None = None,
    intensity: float | None = None,
    table: str | None = None,
    dial: str = "derived",
    params_file: str | None = None,
) -> Selection:
    """One parameter set: a row of a style table (``table``: paper (default), derived or a file),
    the intensity dial at ``intensity``, or a parameter file; the three exclude each other."""
    from lcpersona.params import PAPER_TABLE, StyleTable

    st = Style.parse(style)
    if intensity is not None:
        for name, value in (("--level", level), ("--table", table), ("--params", params_file)):
            if value is not None:
                raise ParameterError(
                    f"--intensity and {name} exclude each other: the intensity dial (--dial) gives the parameters."
                )
        x = parse_intensity(intensity)
        return Selection(IntensityDial.load(dial).params(st, x), st, None, x, None, dial)
    lv = Level.parse(level or "L2")
    if params_file is not None:
        if table is not None:
            raise ParameterError("--params and --table exclude each other: a parameter file is one parameter set.")
        return Selection(StyleParams.load(params_file), st, lv, None, None, None)
    tab = StyleTable.load(table) if table else PAPER_TABLE
    return Selection(tab[st, lv], st, lv, None, table or "paper", None)
