"""lcpersona: personalised highway lane changes from natural-language commands."""

from lcpersona.errors import LcPersonaError
from lcpersona.params import PAPER_TABLE, SWEEP_RANGES, Level, Style, StyleParams, StyleTable

__version__ = "0.1.0"

__all__ = [
    "PAPER_TABLE",
    "SWEEP_RANGES",
    "LcPersonaError",
    "Level",
    "Style",
    "StyleParams",
    "StyleTable",
    "__version__",
]
