"""The recorded CommonRoad scenario the tests read from the shared folder beside the checkout
(``../shared/scenarios``; never copied into the project)."""

from __future__ import annotations

from pathlib import Path

NAME = "DEU_A9-3_1_T-1.xml"


def find_shared_scenario(name: str = NAME) -> Path | None:
    """``shared/scenarios/NAME`` in the nearest folder above the checkout that has it."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "shared" / "scenarios" / name
        if candidate.is_file():
            return candidate
    return None
