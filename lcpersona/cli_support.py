"""The command line's plumbing: one-line errors and exit codes, option validators, and printing
an application outcome. The commands themselves are in :mod:`lcpersona.cli`."""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

import typer

from lcpersona.errors import LcPersonaError

if TYPE_CHECKING:
    from lcpersona.app.outcome import Outcome

__all__ = ["emit", "fail", "guarded", "number_in", "shipped_scenario_names"]

F = TypeVar("F", bound=Callable[..., Any])


def fail(message: str) -> typer.Exit:
    """Print ``Error: message`` as one line on stderr; the exit (code 2) to raise."""
    from lcpersona.files import mask_secrets

    typer.echo(f"Error: {' '.join(mask_secrets(message).split())}", err=True)
    return typer.Exit(code=2)


def guarded(fn: F) -> F:
    """``fn`` with every error a user can cause turned into one line on stderr and exit code 2:
    library errors, and (as a safety net) file-system errors, undecodable text and exhaustion; an
    interrupted batch says what it kept and exits with 130."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from lcpersona.app.outcome import Interrupted
        from lcpersona.files import describe_os_error, forget_created, remove_empty_created

        try:
            try:
                return fn(*args, **kwargs)
            except BaseException:
                remove_empty_created()  # a failed command leaves no empty output folder behind
                raise
            finally:
                forget_created()
        except Interrupted as exc:
            typer.echo(f"Interrupted: {exc}", err=True)
            raise typer.Exit(code=130) from None
        except LcPersonaError as exc:
            raise fail(str(exc)) from None
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            raise fail(f"{where}{describe_os_error(exc)}.") from None
        except UnicodeError as exc:
            raise fail(f"input is not UTF-8 text ({exc}).") from None
        except MemoryError:
            raise fail("out of memory; use a smaller design, horizon or input.") from None

    return wrapper  # type: ignore[return-value]


def number_in(low: float | None = None, high: float | None = None) -> Callable[[float | None], float | None]:
    """Option callback for a float in [low, high]: NaN and infinity are refused as what they are
    (a range check alone would call NaN "greater than the maximum"), then the range."""
    allowed = f"a finite number in [{_g(low, '-inf')}, {_g(high, 'inf')}]"

    def check(value: float | None) -> float | None:
        if value is None:
            return value
        if not math.isfinite(value):
            raise typer.BadParameter(f"{value!r} is not a finite number; allowed: {allowed}.")
        if (low is not None and value < low) or (high is not None and value > high):
            raise typer.BadParameter(f"{value:g} is out of range; allowed: {allowed}.")
        return value

    return check


def _g(x: float | None, none: str) -> str:
    return none if x is None else f"{x:g}"


def emit(outcome: Outcome, as_json: bool, value: Any = None) -> None:
    """Print an outcome (``value`` instead of its object with ``--json``, where a command prints a
    list), its warnings on stderr, and exit with its code."""
    if as_json:
        typer.echo(json.dumps(outcome.as_dict() if value is None else value))
    elif outcome.lines():
        typer.echo("\n".join(outcome.lines()))
    for line in outcome.warnings:
        typer.echo(line, err=True)
    if outcome.exit_code:
        raise typer.Exit(code=outcome.exit_code)


def shipped_scenario_names() -> list[str]:
    """The names of the scenarios in the package (``lcpersona/data/scenarios/*.yaml``), for the help:
    read without importing the simulator (``lcpersona.sim.scenario.shipped_scenarios`` says the same)."""
    from importlib import resources

    folder = resources.files("lcpersona") / "data" / "scenarios"
    return sorted(ref.name[: -len(".yaml")] for ref in folder.iterdir() if ref.name.endswith(".yaml"))
