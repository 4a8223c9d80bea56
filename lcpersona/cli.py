"""The ``lcpersona`` command line (thin: parse -> library -> print)."""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import typer

from lcpersona.errors import LcPersonaError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Personalised highway lane changes.",
)

F = TypeVar("F", bound=Callable[..., Any])


def command(fn: F) -> F:
    """Register ``fn`` as a command; library errors become one line on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except LcPersonaError as exc:
            typer.echo(f"Error: {exc}", err=True)
            raise typer.Exit(code=2) from None

    app.command()(wrapper)
    return fn


@command
def presets(
    table: Annotated[str | None, typer.Option(help="A style table file (.json or .csv); default: the paper's.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the table as JSON.")] = False,
) -> None:
    """Print a style table (the paper's 9 presets by default)."""
    from lcpersona.demo import format_table
    from lcpersona.params import PAPER_TABLE, StyleTable

    t = StyleTable.load(table) if table else PAPER_TABLE
    typer.echo(t.to_json() if as_json else format_table(t))


@command
def plan(
    style: Annotated[str, typer.Option(help="aggressive, normal or conservative.")] = "normal",
    level: Annotated[str, typer.Option(help="L1, L2 or L3.")] = "L2",
    speed: Annotated[float, typer.Option(min=1.0, max=60.0, help="Ego speed [m/s].")] = 35.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Plan one lane change (speed QP + path QP) for a preset and print it."""
    from lcpersona.demo import plan_lane_change
    from lcpersona.params import PAPER_TABLE, Level, Style

    st, lv = Style.parse(style), Level.parse(level)
    res = plan_lane_change(PAPER_TABLE[(st, lv)], style=st, level=lv, speed=speed)
    summary = {
        "style": st.value,
        "level": lv.value,
        "speed_status": res.speed_status,
        "path_status": res.path_status,
        "v_end": round(float(res.v[-1]), 3),
        "a_min": round(float(res.a.min()), 3),
        "station_within_0.1m": round(res.station_within(0.1), 2),
        "speed_ms": round(res.speed_ms, 3),
        "path_ms": round(res.path_ms, 3),
    }
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(_format_plan(res))


def _format_plan(res: object) -> str:
    from lcpersona.demo import PlannedLaneChange

    assert isinstance(res, PlannedLaneChange)
    lines = [
        f"Planned lane change: {res.style.value} {res.level.value}  "
        f"(speed QP {res.speed_status} in {res.speed_ms:.2f} ms, path QP {res.path_status} in {res.path_ms:.2f} ms)",
        "  speed profile   t [s]:  " + "  ".join(f"{t:5.1f}" for t in res.t[::10]),
        "                  v [m/s]:" + "  ".join(f"{v:5.1f}" for v in res.v[::10]),
        "                a [m/s2]: " + "  ".join(f"{a:5.2f}" for a in res.a[::10]),
        "  path            s [m]:  " + "  ".join(f"{s:5.0f}" for s in res.s[::40]),
        "                  l [m]:  " + "  ".join(f"{v:5.2f}" for v in res.l[::40]),
        f"  reaches the target-lane centre (|l| < 0.1 m) after {res.station_within(0.1):.1f} m",
    ]
    return "\n".join(lines)


@command
def demo() -> None:
    """The README demo: the paper's presets and one planned lane change per style."""
    from lcpersona.demo import format_table, plan_lane_change
    from lcpersona.params import PAPER_TABLE, Level, Style

    typer.echo("The paper's parameter presets (Table 'Representative Parameter Mapping'):")
    typer.echo(format_table(PAPER_TABLE))
    typer.echo("")
    for st in Style:
        res = plan_lane_change(PAPER_TABLE[(st, Level.L2)], style=st, level=Level.L2)
        typer.echo(_format_plan(res))
        typer.echo("")


def main() -> None:
    """Console-script entry point."""
    app()


if __name__ == "__main__":
    main()
