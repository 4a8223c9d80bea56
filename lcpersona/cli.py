"""The ``lcpersona`` command line (thin: parse -> library -> print)."""

from __future__ import annotations

import functools
import json
import math
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

import typer

from lcpersona.errors import LcPersonaError

if TYPE_CHECKING:
    from lcpersona.demo import PlannedLaneChange

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts carry units in square brackets ([m/s]): print them, not markup
    help="Personalised highway lane changes.",
)

F = TypeVar("F", bound=Callable[..., Any])


def _fail(message: str) -> typer.Exit:
    """Print ``Error: message`` as one line on stderr; the exit (code 2) to raise."""
    from lcpersona.files import mask_secrets

    line = " ".join(mask_secrets(message).split())
    typer.echo(f"Error: {line}", err=True)
    return typer.Exit(code=2)


def guarded(fn: F) -> F:
    """``fn`` with every error a user can cause turned into one line on stderr and exit code 2:
    library errors, and (as a safety net) file-system errors, undecodable text and exhaustion."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from lcpersona.files import describe_os_error, forget_created, remove_empty_created

        try:
            try:
                return fn(*args, **kwargs)
            except BaseException:
                remove_empty_created()  # a failed command leaves no empty output folder behind
                raise
            finally:
                forget_created()
        except LcPersonaError as exc:
            raise _fail(str(exc)) from None
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""
            raise _fail(f"{where}{describe_os_error(exc)}.") from None
        except UnicodeError as exc:
            raise _fail(f"input is not UTF-8 text ({exc}).") from None
        except MemoryError:
            raise _fail("out of memory; use a smaller design, horizon or input.") from None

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


def _folder(path: str) -> str:
    """A folder as a message names it: with one trailing slash (``--out run/`` is ``run/``, not ``run//``)."""
    return path.rstrip("/") + "/"


def _g(x: float | None, none: str) -> str:
    return none if x is None else f"{x:g}"


StyleOption = Annotated[str, typer.Option(help="aggressive, normal or conservative.")]
LevelOption = Annotated[str | None, typer.Option(help="L1, L2 (default) or L3.")]
IntensityOption = Annotated[
    float | None,
    typer.Option(callback=number_in(0.0, 1.0), help="Continuous intensity X in [0, 1] (instead of --level)."),
]
DialOption = Annotated[str, typer.Option(help="With --intensity: derived (default) or an intensity_dial.json.")]


def command(fn: F) -> F:
    """Register ``fn`` as a command of the main app (errors as in :func:`guarded`)."""
    app.command()(guarded(fn))
    return fn


def _shipped_scenario_names() -> list[str]:
    """The names of the scenarios in the package (``lcpersona/data/scenarios/*.yaml``), for the help:
    read without importing the simulator (``lcpersona.sim.scenario.shipped_scenarios`` says the same)."""
    from importlib import resources

    folder = resources.files("lcpersona") / "data" / "scenarios"
    return sorted(ref.name[: -len(".yaml")] for ref in folder.iterdir() if ref.name.endswith(".yaml"))


@command
def presets(
    table: Annotated[str | None, typer.Option(help="A style table file (.json or .csv); default: the paper's.")] = None,
    intensity: Annotated[
        bool, typer.Option("--intensity", help="Print the intensity dial's parameter curve (X = 0, 0.1, ..., 1).")
    ] = False,
    dial: Annotated[
        str, typer.Option(help="With --intensity: derived (default) or an intensity_dial.json.")
    ] = "derived",
    styles: Annotated[str | None, typer.Option(help="With --intensity: comma-separated styles (default: all).")] = None,
    out: Annotated[str | None, typer.Option(help="With --intensity: write intensity_curve.csv and .png here.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the table as JSON.")] = False,
) -> None:
    """Print a style table (the paper's 9 presets by default), or with --intensity the continuous
    intensity dial: the 12 parameters of each style against X in [0, 1]."""
    from lcpersona.demo import format_table
    from lcpersona.params import PAPER_TABLE, Style, StyleTable

    if not intensity:
        for name, value in (("--out", out), ("--styles", styles)):
            if value is not None:
                raise _fail(f"{name} needs --intensity (it belongs to the intensity curve).")
        t = StyleTable.load(table) if table else PAPER_TABLE
        typer.echo(t.to_json() if as_json else format_table(t))
        return
    if table is not None:
        raise _fail("--table and --intensity exclude each other: the curve comes from the intensity dial (--dial).")
    import pandas as pd

    from lcpersona.files import atomic_write_text, prepare_output_dir
    from lcpersona.intensity import CURVE_POINTS, IntensityDial, plot_curve
    from lcpersona.params import PARAM_NAMES

    d = IntensityDial.load(dial)
    chosen = _names(styles, Style.parse, tuple(Style))
    records = [{"style": st.value, **rec} for st in chosen for rec in d.curve(st, CURVE_POINTS)]
    out_dir = prepare_output_dir(out, what="output folder") if out else None
    if out_dir is not None:
        atomic_write_text(out_dir / "intensity_curve.csv", pd.DataFrame(records).to_csv(index=False))
        plot_curve(d, out_dir / "intensity_curve.png", styles=chosen)
    if as_json:
        typer.echo(json.dumps({"dial": d.source, "curve": records, "out": str(out_dir) if out_dir else None}))
        return
    for st in chosen:
        typer.echo(f"{st.value} (dial {d.source}, {d.n_samples[st]} samples; L1 = 0.2, L2 = 0.5, L3 = 0.8)")
        typer.echo("    X  " + " ".join(f"{n:>9}" for n in PARAM_NAMES))
        for rec in records:
            if rec["style"] == st.value:
                typer.echo(f"  {rec['intensity']:.1f}  " + " ".join(f"{rec[n]:>9.4g}" for n in PARAM_NAMES))
    if out_dir is not None:
        typer.echo(f"curve written to {out_dir}/ (intensity_curve.csv, intensity_curve.png)")


@command
def plan(
    style: Annotated[str, typer.Option(help="aggressive, normal or conservative.")] = "normal",
    level: Annotated[str, typer.Option(help="L1, L2 or L3.")] = "L2",
    speed: Annotated[float, typer.Option(callback=number_in(1.0, 60.0), help="Ego speed [m/s], 1 to 60.")] = 35.0,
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


def _format_plan(res: PlannedLaneChange) -> str:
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
    from lcpersona.files import prepare_output_dir
    from lcpersona.params import PAPER_TABLE, Level, Style

    prepare_output_dir("demo-out", what="output folder")  # before anything is printed
    typer.echo("The paper's parameter presets (Table 'Representative Parameter Mapping'):")
    typer.echo(format_table(PAPER_TABLE))
    typer.echo("")
    for st in Style:
        res = plan_lane_change(PAPER_TABLE[(st, Level.L2)], style=st, level=Level.L2)
        typer.echo(_format_plan(res))
        typer.echo("")
    typer.echo("A command in, a lane change out (lcpersona drive --command ..., embedded interpreter):")
    drive(style="normal", level="L2", intensity=None, dial="derived", table=None, params=None, scenario=None,
          out="demo-out", as_json=False, command_text="I'm late for my flight", backend="embedded", model=None,
          base_url=None, passenger=None)  # fmt: skip


@command
def drive(
    style: StyleOption = "normal",
    level: LevelOption = None,
    intensity: IntensityOption = None,
    dial: DialOption = "derived",
    table: Annotated[
        str | None, typer.Option(help="paper (default), derived, or a style table file (.json/.csv).")
    ] = None,
    params: Annotated[str | None, typer.Option(help="One parameter set (.json with the 12 parameters).")] = None,
    scenario: Annotated[
        str | None,
        typer.Option(
            help=f"A shipped scenario by name ({', '.join(_shipped_scenario_names())}) or a scenario file "
            "(.yaml/.toml/.json); default: three_vehicle."
        ),
    ] = None,
    commonroad: Annotated[
        str | None,
        typer.Option(help="A CommonRoad scenario (.xml): its lanelets, recorded traffic and ego start."),
    ] = None,
    out: Annotated[
        str | None, typer.Option(help="Write trace.csv, summary.json, figure.png (+ solution.xml) here.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    command_text: Annotated[
        str | None, typer.Option("--command", help="A passenger's command; its interpretation picks style and level.")
    ] = None,
    backend: Annotated[str, typer.Option(help="Interpreter for --command: embedded, openai or ollama.")] = "embedded",
    model: Annotated[str | None, typer.Option(help="Model for an LLM backend.")] = None,
    base_url: Annotated[str | None, typer.Option(help="Server URL for an LLM backend.")] = None,
    fallback: Annotated[
        bool, typer.Option("--fallback", help="With an LLM backend: use the embedded interpreter if the LLM fails.")
    ] = False,
    passenger: Annotated[
        str | None,
        typer.Option(help="A passenger id: drive their profile's style and intensity (--command: a turn first)."),
    ] = None,
    vehicle: Annotated[
        str, typer.Option(help="Vehicle model: kinematic (default) or dynamic (single track with tyres).")
    ] = "kinematic",
) -> None:
    """Drive the scenario with one parameter set and report the lane-change KPIs.

    With --command, the command is interpreted first and its (style, level) picks the row of
    --table (default then: the derived table, whose levels follow L3 = strongest like the
    interpreter's)."""
    from lcpersona.files import prepare_output_dir
    from lcpersona.sim.kpi import evaluate
    from lcpersona.sim.scenario import DEFAULT_SCENARIO, load_scenario
    from lcpersona.sim.simulation import SimConfig, VehicleModel, simulate

    config = SimConfig(model=VehicleModel.parse(vehicle))
    interpretation = None
    passenger_info: dict[str, Any] | None = None
    if passenger is not None:
        for name, value in (("--level", level), ("--intensity", intensity), ("--table", table), ("--params", params)):
            if value is not None:
                raise _fail(
                    f"--passenger and {name} exclude each other: the passenger's profile gives the style and intensity."
                )
        if command_text is not None:
            turn = _passenger_turn(passenger, command_text, backend, "auto", model, base_url, 3, fallback, 30.0)
            interpretation = turn.interpretation
            style, intensity = turn.style.value, turn.intensity
            passenger_info = {"id": passenger, **turn.as_dict()}
        else:
            from lcpersona.profiles import ProfileStore

            with ProfileStore() as store:
                st0, intensity = store.state(passenger)
            style = st0.value
            passenger_info = {"id": passenger, "turn": None, "after": {"style": style, "intensity": intensity}}
    elif command_text is not None:
        clf = _interpreter(backend, "auto", model, base_url, 3, fallback, 30.0, single=True)
        try:
            interpretation = clf.classify(command_text)
        finally:
            _close(clf)
        style = interpretation.style
        if intensity is None:  # with --intensity the dial sets how strongly the style is expressed
            # the interpreter's levels follow L3 = strongest, as the derived table does (the paper's
            # printed table orders its aggressive rows the other way)
            level, table = interpretation.level, table or "derived"
    from lcpersona.intensity import select_params

    sel = select_params(style, level=level, intensity=intensity, table=table, dial=dial, params_file=params)
    st, lv, p = sel.style, sel.level, sel.params
    if scenario is not None and commonroad is not None:
        raise _fail("--scenario and --commonroad exclude each other: both give the road and the traffic.")
    scene = traffic = None
    if commonroad is not None:
        from lcpersona.interop.commonroad import CommonRoadTraffic, load_commonroad

        scene = load_commonroad(commonroad)
        sc = scene.scenario
        # the recording's length, up to the end of its road (which may be shorter than the horizon)
        config = SimConfig(model=config.model, stop_when_done=False, drive_to_road_end=True)
        traffic = CommonRoadTraffic(scene, config.vehicle_params)
    else:
        sc = load_scenario(scenario) if scenario else DEFAULT_SCENARIO
    speed_request: dict[str, Any] | None = None
    said = interpretation.constraints if interpretation is not None else None
    if said is not None and not said.empty:
        # a speed the passenger stated sets the ego's reference speed, capped at the legal limit
        from lcpersona.sim.scenario import KMH

        v, capped = said.reference(sc.ego.cruise / KMH, sc.speed_limit / KMH)
        sc = sc.with_reference_speed(v)
        speed_request = {**said.as_dict(), "reference_kmh": round(v, 2), "capped_at_limit": capped}
    out_dir = prepare_output_dir(out, what="output folder") if out else None
    result = simulate(p, sc, config, traffic=traffic)
    rep = evaluate(result)
    summary = {k: (None if v != v else round(v, 4)) for k, v in rep.summary.items()}
    label = lv.value if lv is not None else f"X={sel.intensity:g}"
    data = {
        "style": st.value,
        "level": lv.value if lv is not None else None,
        "intensity": sel.intensity,
        "table": sel.table,
        "dial": sel.dial,
        "params": p.to_dict(),
        "scenario": sc.name,
        "vehicle": config.model.value,
        "valid": rep.valid,
        "invalid_reason": rep.invalid_reason or None,
        "lane_changes": [
            {k: (round(v, 4) if isinstance(v, float) else v) for k, v in e.as_dict().items()} for e in rep.events
        ],
        "summary": summary,
        "tracking": {k: round(v, 5) for k, v in rep.tracking.items()},
        "safety": rep.safety.as_dict() if rep.safety is not None else None,
        "interpretation": interpretation.as_dict(explain=True) if interpretation else None,
        "speed_request": speed_request,
        "passenger": passenger_info,
        "wall_s": round(result.wall_time, 3),
        "qp_s": round(result.qp_time, 3),
    }
    verdict = "valid" if rep.valid else "INVALID: " + rep.invalid_reason
    if scene is not None and traffic is not None:
        from lcpersona.interop.commonroad import drive_verdict, goal_reached

        reached = goal_reached(scene, result.trace)
        # a recorded scenario's task is its goal without collision, not a lane change to measure
        verdict = drive_verdict(rep, traffic.collisions, reached)[1]
        data["commonroad"] = {
            "benchmark_id": str(scene.scenario_id),
            "planning_problem": scene.planning_problem_id,
            "route_lanelets": list(scene.route),
            "obstacles": len(scene.tracks),
            "collisions": [{"t": round(t, 2), "obstacle": name} for t, name in traffic.collisions],
            "checked_steps": traffic.checked_steps,
            "duration_s": round(sc.duration, 3),
            "driven_s": round(float(result.trace["t"].iloc[-1]), 3),
            "ended_by": result.ended_by,
            "road_length_m": round(sc.road.length, 1),
            "completed": result.ended_by in ("duration", "road end"),
            "goal_reached": reached,
            "plan_failures": result.plan_failures,
        }
    if out_dir is not None:
        from lcpersona.files import atomic_write_text
        from lcpersona.sim.plot import plot_run

        data["out"] = str(out_dir)
        atomic_write_text(out_dir / "trace.csv", result.trace.to_csv(index=False))
        plot_run(result, rep, out_dir / "figure.png", title=f"{st.value} {label} on {sc.name}")
        if scene is not None:
            from lcpersona.interop.commonroad import write_solution

            data["solution"] = str(write_solution(scene, result.trace, out_dir / "solution.xml"))
        atomic_write_text(out_dir / "summary.json", json.dumps(data, indent=2))  # last: the run is complete
    if as_json:
        typer.echo(json.dumps(data))
        return
    if passenger_info is not None:
        after = passenger_info["after"]
        typer.echo(f"passenger {passenger}: {after['style']} at intensity {after['intensity']:.2f}")
    if interpretation is not None and interpretation.uncertain:
        typer.echo(f'"{interpretation.text}" -> uncertain: {interpretation.reason} (the safe default: normal L2)')
    if interpretation is not None:
        typer.echo(
            f'"{interpretation.text}" -> {interpretation.style} {interpretation.level} '
            f"(confidence {interpretation.confidence:.2f}, {interpretation.backend})"
        )
        if interpretation.fallback_from:
            typer.echo(f"  (fell back from {interpretation.fallback_from}: {interpretation.error})")
    if speed_request is not None:
        typer.echo(
            f"  stated speed: reference {speed_request['reference_kmh']:g} km/h"
            + (" (capped at the legal limit)" if speed_request["capped_at_limit"] else "")
        )
    typer.echo(f"{st.value} {label} on '{sc.name}': {verdict}")
    if "commonroad" in data:
        cr: dict[str, Any] = data["commonroad"]  # type: ignore[assignment]
        typer.echo(
            f"  CommonRoad {cr['benchmark_id']}: {cr['obstacles']} obstacles, {len(cr['collisions'])} collisions "
            f"({cr['checked_steps']} time steps checked), {'completed' if cr['completed'] else 'stopped early'}, "
            f"goal {'reached' if cr['goal_reached'] else 'not reached'}"
        )
    typer.echo(f"  {len(rep.events)} lane changes; run {result.wall_time:.2f} s wall ({result.qp_time:.2f} s in OSQP)")
    for e in rep.events:
        typer.echo(
            f"  {e.t_start:6.2f}-{e.t_end:6.2f} s  lane {e.from_lane}->{e.to_lane}  T_lc {e.T_lc:5.2f} s  "
            f"max|a_y| {e.max_abs_ay:5.2f} m/s2  E_ay {e.E_ay:6.3f}  max|d_sw| {e.max_abs_dsw:5.3f} rad  "
            f"max|r| {e.max_abs_r:5.3f} rad/s"
        )
    typer.echo(
        f"  mean T_lc {rep.summary['T_lc_mean']:.2f} s, max|a_y| {rep.summary['max_abs_ay']:.2f} m/s2, "
        f"mean E_ay {rep.summary['E_ay_mean']:.3f}; max tracking error {rep.tracking['max_lateral_error'] * 100:.1f} cm"
    )
    if out:
        extra = ", solution.xml" if scene is not None else ""
        typer.echo(
            f"  trace, summary and figure written to {_folder(out)} (trace.csv, summary.json, figure.png{extra})"
        )


@command
def sweep(
    out: Annotated[str, typer.Option(help="Output folder (samples.sqlite, tables, summary, figures).")] = "sweep-out",
    n: Annotated[
        int, typer.Option(min=1, max=1_000_000, help="Samples of the space-filling design (the paper: 465).")
    ] = 465,
    seed: Annotated[int, typer.Option(min=0, help="Design seed.")] = 0,
    design: Annotated[str, typer.Option(help="space-filling, factorial, one-at-a-time or file.")] = "space-filling",
    design_file: Annotated[str | None, typer.Option(help="A .csv/.json design (with --design file).")] = None,
    values: Annotated[int, typer.Option(min=1, max=1000, help="Equally spaced values per parameter.")] = 5,
    factors: Annotated[str, typer.Option(help="Comma-separated parameters of a factorial design.")] = "w_l,w_dl",
    workers: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")] = None,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address, e.g. tcp://HOST:8786.")] = None,
    dask_local: Annotated[bool, typer.Option("--dask-local", help="Run on a local Dask cluster.")] = False,
    resume: Annotated[bool, typer.Option("--resume", help="Finish a sweep this folder holds part of.")] = False,
    stall_timeout: Annotated[
        float, typer.Option(callback=number_in(1.0), help="Give up when no sample finishes for this long [s], >= 1.")
    ] = 600.0,
    vehicle: Annotated[str, typer.Option(help="Vehicle model of every sample: kinematic or dynamic.")] = "kinematic",
    vary_all: Annotated[
        bool,
        typer.Option("--vary-all", help="Vary delta_adc and dl_max too (held at Apollo's defaults by default)."),
    ] = False,
    scenarios: Annotated[
        str,
        typer.Option(
            help="suite (default: the 4 suite scenarios), paper (the paper's alone), or names, comma-separated."
        ),
    ] = "suite",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Sweep the 12 parameters, cluster the behaviours into styles and rank their intensity."""
    from pathlib import Path

    from lcpersona.dataset.analysis import analyse
    from lcpersona.dataset.design import ParameterGrid, full_factorial, one_at_a_time, read_design, space_filling
    from lcpersona.dataset.report import write_outputs
    from lcpersona.dataset.runner import run_design
    from lcpersona.dataset.store import SampleStore
    from lcpersona.errors import DatasetError
    from lcpersona.runners import Progress

    grid = ParameterGrid(values)
    kinds = {"space-filling", "factorial", "one-at-a-time", "file"}
    if design not in kinds:
        raise DatasetError(f"Unknown design {design!r}; allowed: {', '.join(sorted(kinds))}.")
    if design == "file":
        if not design_file:
            raise DatasetError("--design file needs --design-file PATH (.csv or .json).")
        d = read_design(design_file)
    elif design == "factorial":
        d = full_factorial([f.strip() for f in factors.split(",") if f.strip()], grid=grid)
    elif design == "one-at-a-time":
        d = one_at_a_time(grid=grid)
    else:
        d = space_filling(n, seed=seed, grid=grid, fixed={} if vary_all else None)
    from lcpersona.sim.scenario import shipped_scenarios
    from lcpersona.sim.suite import SUITE

    if scenarios == "suite":
        names: tuple[str, ...] = SUITE
    elif scenarios == "paper":
        names = ("three_vehicle",)
    else:
        names = tuple(x.strip() for x in scenarios.split(",") if x.strip())
        unknown = [x for x in names if x not in shipped_scenarios()]
        if unknown or not names:
            raise DatasetError(
                f"Unknown scenario(s) {', '.join(unknown) or '(none)'}; allowed: suite, paper, or "
                f"{', '.join(shipped_scenarios())}."
            )
    progress = Progress("sweep", "sample", len(d))
    try:
        stats = run_design(
            d, out, workers=workers, executor="dask" if (scheduler or dask_local) else "local",
            scheduler=scheduler, resume=resume, progress=progress, stall_timeout=stall_timeout, vehicle=vehicle,
            scenarios=names,
        )  # fmt: skip
    except KeyboardInterrupt:
        progress.close()
        typer.echo(
            f"Interrupted: finished samples are stored in {_folder(out)}samples.sqlite; re-run with --resume.", err=True
        )
        raise typer.Exit(code=130) from None
    finally:
        progress.close()
    with SampleStore(Path(out) / "samples.sqlite") as store:
        frame = store.frame()
    try:
        analysis = analyse(frame, random_state=seed)
    except DatasetError as exc:
        typer.echo(f"Warning: no style table: {exc}", err=True)
        analysis = None
    summary = write_outputs(frame, analysis, out)
    summary["computed"] = stats.computed
    summary["skipped"] = stats.skipped
    summary["pending"] = stats.pending
    summary["wall_s"] = round(stats.wall_s, 2)
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        typer.echo((Path(out) / "summary.txt").read_text().rstrip())
        typer.echo(
            f"({stats.computed} computed, {stats.skipped} already stored, {stats.wall_s:.1f} s); "
            f"outputs in {_folder(out)}"
        )
    if stats.pending:
        typer.echo(
            f"Warning: {stats.pending} sample(s) were interrupted {stats.retried} time(s) and are not stored; "
            "re-run with --resume to finish them.",
            err=True,
        )
        raise typer.Exit(code=1)


@command
def sensitivity(
    base: Annotated[str, typer.Option(help="Base preset STYLE:LEVEL of --table.")] = "normal:L2",
    table: Annotated[str | None, typer.Option(help="paper (default), derived, or a style table file.")] = None,
    values: Annotated[int, typer.Option(min=2, max=21, help="Values per parameter over its sweep range.")] = 5,
    scenarios: Annotated[
        str | None, typer.Option(help="Comma-separated suite scenarios (default: the whole suite).")
    ] = None,
    vehicle: Annotated[str, typer.Option(help="Vehicle model: kinematic or dynamic.")] = "kinematic",
    workers: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")] = None,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address, e.g. tcp://HOST:8786.")] = None,
    out: Annotated[str | None, typer.Option(help="Write sensitivity.json, the runs and a tornado figure here.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """One parameter at a time over its sweep range, on the scenario suite: which of the 12 act."""
    import os

    from lcpersona.dataset.sensitivity import sensitivity as run_sensitivity
    from lcpersona.dataset.sensitivity import write_outputs
    from lcpersona.errors import DatasetError
    from lcpersona.files import prepare_output_dir
    from lcpersona.params import PAPER_TABLE, Level, Style, StyleTable
    from lcpersona.runners import Progress
    from lcpersona.sim.simulation import VehicleModel
    from lcpersona.sim.suite import SUITE

    style, _, level = base.partition(":")
    params = (StyleTable.load(table) if table else PAPER_TABLE)[Style.parse(style), Level.parse(level or "L2")]
    names = tuple(x.strip() for x in scenarios.split(",") if x.strip()) if scenarios else SUITE
    unknown = [n for n in names if n not in SUITE]
    if unknown or not names:
        raise DatasetError(f"Unknown suite scenario(s) {', '.join(unknown) or '(none)'}; allowed: {', '.join(SUITE)}.")
    model = VehicleModel.parse(vehicle).value
    if out:
        prepare_output_dir(out, what="sensitivity output folder")
    progress = Progress("sensitivity", "run")
    try:
        result = run_sensitivity(
            params, suite=names, values=values, vehicle=model, workers=workers or os.cpu_count() or 1,
            executor="dask" if scheduler else "local", scheduler=scheduler, progress=progress,
        )  # fmt: skip
    finally:
        progress.close()
    if out:
        write_outputs(result, out)
    if as_json:
        summary = result.as_dict()
        summary["params"] = {k: {kk: vv for kk, vv in v.items() if kk != "spans"} for k, v in result.params.items()}
        typer.echo(json.dumps(summary))
        return
    typer.echo(f"Sensitivity from {style} {level or 'L2'} on {', '.join(names)} ({model}; noise {result.noise:.2g}):")
    for name, info in sorted(result.params.items(), key=lambda kv: -kv[1]["max_rel_span"]):
        state = "excluded" if name in result.excluded else ("live" if info["live"] else "NOT LIVE")
        typer.echo(
            f"  {name:<10} {state:<9} max rel. span {100 * info['max_rel_span']:8.2f} %  "
            f"({info['kpi']} on {info['scenario']})"
        )
    for name, reason in result.excluded.items():
        typer.echo(f"  excluded {name}: {reason}")


def _names(value: str | None, parse: Any, everything: tuple[Any, ...]) -> tuple[Any, ...]:
    """A comma-separated subset (None: all), each parsed (one-line error on a bad name)."""
    if value is None:
        return everything
    picked = tuple(parse(x.strip()) for x in value.split(",") if x.strip())
    return tuple(dict.fromkeys(picked)) or everything


@command
def evaluate(
    table: Annotated[str, typer.Option(help="paper (default), derived, or a style table file.")] = "paper",
    styles: Annotated[str | None, typer.Option(help="Comma-separated styles (default: all three).")] = None,
    levels: Annotated[str | None, typer.Option(help="Comma-separated levels (default: L1,L2,L3).")] = None,
    seeds: Annotated[int, typer.Option(min=1, max=1000, help="Drives per preset (traffic seeds S..S+N-1).")] = 1,
    seed: Annotated[int, typer.Option(min=0, max=2**31 - 1000, help="First traffic seed S.")] = 1,
    density: Annotated[
        float, typer.Option(callback=number_in(0.0, 60.0), help="Traffic density [vehicles per km and lane], 0 to 60.")
    ] = 12.0,
    net: Annotated[
        str | None,
        typer.Option(help="A SUMO .net.xml, or a shipped one: motorway (default), three_lane, lane_drop."),
    ] = None,
    start_edge: Annotated[str | None, typer.Option(help="Route start edge (default: the longest path).")] = None,
    end_edge: Annotated[str | None, typer.Option(help="Route end edge (with --start-edge).")] = None,
    vehicle: Annotated[str, typer.Option(help="Ego vehicle model: kinematic (default) or dynamic.")] = "kinematic",
    workers: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")] = None,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address, e.g. tcp://HOST:8786.")] = None,
    out: Annotated[
        str | None, typer.Option(help="Write events/runs parquet, the table (CSV, Markdown) and figures here.")
    ] = None,
    window: Annotated[
        str, typer.Option(help="Lane-change window: motion (the paper's, default) or centre (0.1 m off the centres).")
    ] = "motion",
    keep_right_ttc: Annotated[
        float | None,
        typer.Option(
            callback=number_in(0.5, 120.0), help="Return right only for this free stretch [s], 0.5 to 120 (default 8)."
        ),
    ] = None,
    reference: Annotated[
        bool, typer.Option("--reference", help="Also drive SUMO's own car (LC2013) per seed: its lane changes/km.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Complete drives of the presets through SUMO traffic on a motorway: the paper's KPI table."""
    import os
    from pathlib import Path

    from lcpersona.evaluation.drive import DriveConfig
    from lcpersona.evaluation.report import summary, summary_table, table_markdown, write_outputs
    from lcpersona.evaluation.runner import evaluate_table
    from lcpersona.files import prepare_output_dir
    from lcpersona.params import Level, Style, StyleTable
    from lcpersona.runners import Progress
    from lcpersona.sim.simulation import VehicleModel
    from lcpersona.sim.sumo_bridge import TrafficDemand
    from lcpersona.sim.sumo_net import resolve_network

    st = StyleTable.load(table)
    picked_styles = _names(styles, Style.parse, tuple(Style))
    picked_levels = _names(levels, Level.parse, tuple(Level))
    cfg = DriveConfig(
        net=resolve_network(net) if net else None, start_edge=start_edge, end_edge=end_edge,
        demand=TrafficDemand(density=density), model=VehicleModel.parse(vehicle),
        log_dir=Path(out) / "sumo-logs" if out else None, window=window, keep_right_ttc=keep_right_ttc,
    )  # fmt: skip
    if out:
        prepare_output_dir(out, what="evaluation output folder")
    n = len(picked_styles) * len(picked_levels) * seeds
    progress = Progress("evaluate", "drive", n)
    try:
        ev = evaluate_table(
            st, styles=picked_styles, levels=picked_levels, seeds=range(seed, seed + seeds), config=cfg,
            workers=workers or os.cpu_count() or 1, executor="dask" if scheduler else "local", scheduler=scheduler,
            progress=progress, cache_dir=Path(out) / "drives" if out else None, reference=reference,
        )  # fmt: skip
    except KeyboardInterrupt:
        progress.close()
        kept = (
            f"finished drives are kept in {_folder(out)}drives; re-run the same command to finish"
            if out
            else ("nothing was kept (no --out); a drive is deterministic, so re-running gives the same result")
        )
        typer.echo(f"Interrupted: {kept}.", err=True)
        raise typer.Exit(code=130) from None
    finally:
        progress.close()
    result = write_outputs(ev, out) if out else summary(ev)
    if as_json:
        typer.echo(json.dumps(result))
    else:
        typer.echo(
            f"{result['runs']} drive(s) on {Path(result['route']['net']).name} "
            f"({result['route']['length_m'] / 1000:.2f} "
            f"km, density {density:g} veh/km/lane, {cfg.model.value}): {result['lane_changes']} lane changes, "
            f"{result['collisions']} collision(s)."
        )
        typer.echo(table_markdown(summary_table(ev)).rstrip())
        sp = result["agreement"]["spearman"]
        typer.echo("Spearman vs the paper's table: " + ", ".join(f"{k} {v}" for k, v in sp.items()))
        tr = result["traffic"]
        typer.echo(
            f"Traffic: {tr['density_at_start']} veh/km/lane at the start, {tr['density_mean']} on average "
            f"(requested {tr['density_requested']}); {tr['vehicles_dropped']} vehicle(s) dropped, "
            f"{tr['teleports']} teleport(s), {tr['emergency_brakings']} emergency braking(s) (SUMO's log)."
        )
        if result["reference"]:
            ref = result["reference"]
            typer.echo(f"SUMO's own car on the same seeds: {ref['changes_per_km']} lane changes per km.")
        if out:
            typer.echo(f"Outputs in {_folder(out)}")
    if ev.pending:
        typer.echo(f"Warning: {len(ev.pending)} drive(s) kept failing and are missing from the table.", err=True)
        raise typer.Exit(code=1)


@command
def stress(
    n: Annotated[int, typer.Option(min=1, max=100_000, help="Random situations to draw.")] = 100,
    seed: Annotated[int, typer.Option(min=0, max=2**31 - 1, help="Seed of the situations.")] = 1,
    table: Annotated[str, typer.Option(help="paper (default), derived, or a style table file.")] = "paper",
    styles: Annotated[str | None, typer.Option(help="Comma-separated styles (default: all three).")] = None,
    levels: Annotated[str | None, typer.Option(help="Comma-separated levels (default: L2).")] = None,
    workers: Annotated[int | None, typer.Option(min=1, help="Worker processes (default: all cores).")] = None,
    scheduler: Annotated[str | None, typer.Option(help="Dask scheduler address, e.g. tcp://HOST:8786.")] = None,
    out: Annotated[
        str | None, typer.Option(help="Keep every run here (re-run resumes) and the failures' YAML.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Random highway situations under several presets, judged by the safety monitor (docs/safety.md)."""
    import os

    from lcpersona.files import prepare_output_dir
    from lcpersona.params import Level, Style, StyleTable
    from lcpersona.runners import Progress
    from lcpersona.safety.stress import VIOLATIONS
    from lcpersona.safety.stress import stress as run_stress

    st = StyleTable.load(table)
    presets = [
        (s, lv) for s in _names(styles, Style.parse, tuple(Style)) for lv in _names(levels, Level.parse, (Level.L2,))
    ]
    if out:
        prepare_output_dir(out, what="stress output folder")
    progress = Progress("stress", "run", n * len(presets))
    try:
        res = run_stress(
            n, seed, st, presets=presets, workers=workers or os.cpu_count() or 1,
            executor="dask" if scheduler else "local", scheduler=scheduler, out=out, progress=progress,
        )  # fmt: skip
    except KeyboardInterrupt:
        progress.close()
        kept = f"finished runs are kept in {_folder(out)}runs; re-run the same command to finish" if out else "no --out"
        typer.echo(f"Interrupted: {kept}.", err=True)
        raise typer.Exit(code=130) from None
    finally:
        progress.close()
    result = res.as_dict()
    if as_json:
        typer.echo(json.dumps(result))
    else:
        counts = ", ".join(f"{v} {result['violations'][v]}" for v in VIOLATIONS)
        typer.echo(f"{result['scenarios']} situations x {len(presets)} presets = {result['runs']} runs: {counts}.")
        for f in result["failures"][:20]:
            typer.echo(f"  {f['situation']} {f['style']} {f['level']}: {f['first_violation'] or 'follower braking'}")
    if res.pending:
        typer.echo(f"Warning: {len(res.pending)} run(s) kept failing and are missing.", err=True)
        raise typer.Exit(code=1)


EMBEDDED_MODES = ("supervised", "retrieval", "zero-shot")
LLM_MODES = ("rag", "zero-shot")


def _mode(backend: str, mode: str) -> str:
    """``auto`` -> supervised (embedded) or rag (LLM); a mode the backend has not is refused."""
    from lcpersona.errors import RagError

    if mode == "auto":
        return "supervised" if backend == "embedded" else "rag"
    if backend == "embedded" and mode not in EMBEDDED_MODES:
        hint = (
            " ('rag' is an LLM prompted with retrieved examples: --backend openai or ollama)" if mode == "rag" else ""
        )
        raise RagError(f"Unknown mode {mode!r} for the embedded backend; allowed: {', '.join(EMBEDDED_MODES)}{hint}.")
    if backend != "embedded" and mode not in LLM_MODES:
        raise RagError(f"Unknown mode {mode!r} for an LLM backend; allowed: {', '.join(LLM_MODES)}.")
    return mode


def _interpreter(backend: str, mode: str, model: str | None, base_url: str | None, k: int, fallback: bool,
                 timeout: float, *, single: bool = False) -> Any:  # fmt: skip
    """The classifier for --backend/--mode (embedded needs no server). ``single``: one command, then
    the process ends, so the embedded classifier holds one MiniLM at a time (``low_memory``)."""
    from lcpersona.interpret.model.classifier import (
        EmbeddedClassifier,
        RetrievalVoteClassifier,
        ZeroShotEmbeddingClassifier,
        plain_index,
    )

    mode = _mode(backend, mode)
    if backend == "embedded":
        if mode == "zero-shot":
            return ZeroShotEmbeddingClassifier()
        if mode == "retrieval":
            return RetrievalVoteClassifier(k=k)
        return EmbeddedClassifier(k=k, low_memory=single)
    from lcpersona.interpret.llm.backends import make_backend
    from lcpersona.interpret.llm.classifier import LLMClassifier

    chat = make_backend(backend, base_url=base_url, model=model, timeout=timeout)  # checks the URL first
    # the paper's retrieval (frozen MiniLM) for the prompts; the embedded classifier only as the fallback
    backup = EmbeddedClassifier(k=k, low_memory=single) if fallback else None
    return LLMClassifier(chat, index=plain_index(), mode=mode, k=k, fallback=backup)


def _close(clf: Any) -> None:
    close = getattr(clf, "close", None)
    if callable(close):
        close()


def _read_commands(path: str) -> list[str]:
    """One command per line, or CSV/TSV/JSONL with a 'text' (or 'command') column; each command
    is checked (empty, too long) before any model loads, its line named."""
    from pathlib import Path

    from lcpersona.errors import RagError
    from lcpersona.files import parse_json, read_csv, read_text
    from lcpersona.interpret.rules.abstain import check_command

    p = Path(path)
    raw = read_text(p, what="the command file", error=RagError)
    suffix = p.suffix.lower()
    out: list[tuple[int, str]] = []
    if suffix == ".jsonl":
        for n, line in enumerate(raw.splitlines(), start=1):
            if line.strip():
                obj = parse_json(line, source=f"{p} line {n}", error=RagError)
                text = obj.get("text", obj.get("command")) if isinstance(obj, dict) else None
                if not isinstance(text, str):
                    raise RagError(f"{p} line {n}: no 'text' field.")
                out.append((n, text))
    elif suffix in (".csv", ".tsv"):
        header, rows = read_csv(raw, source=str(p), error=RagError, delimiter="\t" if suffix == ".tsv" else ",")
        col = next((c for c in ("text", "command") if c in header), None)
        if col is None:
            raise RagError(f"{p}: no 'text' column; columns: {', '.join(header)}.")
        out = [(n, row.get(col) or "") for n, row in rows]
    else:
        out = [(n, line) for n, line in enumerate(raw.splitlines(), start=1) if line.strip()]
    for n, text in out:
        check_command(text, where=f"{p} line {n}")
    return [text for _, text in out]


def _passenger_turn(
    passenger: str, text: str, backend: str, mode: str, model: str | None, base_url: str | None, k: int,
    fallback: bool, timeout: float,
) -> Any:  # fmt: skip
    """Take one turn of a passenger (request or feedback) and record it in their profile."""
    from lcpersona.interpret.feedback import FeedbackRecognizer
    from lcpersona.profiles import ProfileStore, check_passenger, take_turn

    check_passenger(passenger)
    with ProfileStore() as store:  # checked first: an unwritable profile store fails before any model loads
        store.check_writable()
        clf = _interpreter(backend, mode, model, base_url, k, fallback, timeout, single=True)
        try:
            return take_turn(store, passenger, text, interpreter=clf, recognizer=FeedbackRecognizer())
        finally:
            _close(clf)


def _format_turn(passenger: str, result: Any) -> str:
    b, a = result.entry.before, result.entry.after
    turn = result.turn
    what = (
        f"request: {result.interpretation.style} {result.interpretation.level}"
        if result.interpretation is not None
        else f"feedback: {turn.kind}" + (f" (step {turn.delta:g})" if turn.step else "")
    )
    if result.uncertain_reason:
        what = f"uncertain: {result.uncertain_reason}; nothing changed"
    return f'"{result.entry.text}" -> {what}; passenger {passenger}: {b[0]} {b[1]:.2f} -> {a[0]} {a[1]:.2f}'


@command
def classify(
    text: Annotated[str | None, typer.Argument(help='The command, e.g. "I\'m late for my flight".')] = None,
    input: Annotated[
        str | None, typer.Option("--input", help="Batch: a file of commands (lines, CSV/TSV/JSONL).")
    ] = None,
    output: Annotated[str | None, typer.Option("--output", help="Batch: write one JSON object per line here.")] = None,
    mode: Annotated[
        str,
        typer.Option(
            help="auto (default): supervised (embedded) or rag (LLM). Embedded: supervised, retrieval (top-k vote), "
            "zero-shot (style descriptions); LLM: rag (top-3 retrieved examples in the prompt), zero-shot."
        ),
    ] = "auto",
    backend: Annotated[str, typer.Option(help="embedded (default, offline), openai or ollama.")] = "embedded",
    model: Annotated[str | None, typer.Option(help="Model name for an LLM backend.")] = None,
    base_url: Annotated[str | None, typer.Option(help="Server URL for an LLM backend.")] = None,
    k: Annotated[int, typer.Option(min=1, max=20, help="Retrieved examples.")] = 3,
    fallback: Annotated[
        bool, typer.Option("--fallback", help="Fall back to the embedded backend if the LLM fails.")
    ] = False,
    timeout: Annotated[float, typer.Option(callback=number_in(0.1), help="LLM request timeout [s], >= 0.1.")] = 30.0,
    explain: Annotated[bool, typer.Option("--explain", help="Show the retrieved examples and scores.")] = False,
    passenger: Annotated[
        str | None, typer.Option(help="A passenger id: the command is a turn (request or feedback) of their profile.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Interpret a passenger's command as a driving style and level.

    With --passenger, the command is a turn of that passenger's profile: a new request sets the
    style and intensity, feedback on the last drive ("that was too abrupt", "a bit more") moves
    them by a step (docs/personalisation.md)."""
    from lcpersona.errors import RagError
    from lcpersona.files import check_output_file
    from lcpersona.interpret.rules.abstain import check_command

    if passenger is not None:
        if input is not None:
            raise RagError("--passenger takes one command at a time (a turn), not --input.")
        text = check_command(text, example="that was too abrupt")
        result = _passenger_turn(passenger, text, backend, mode, model, base_url, k, fallback, timeout)
        data = {"text": text, **(result.interpretation.as_dict(explain=explain) if result.interpretation else {}),
                "passenger": {"id": passenger, **result.as_dict()}}  # fmt: skip
        if as_json:
            typer.echo(json.dumps(data))
            return
        typer.echo(_format_turn(passenger, result))
        return
    if output is not None and input is None:
        raise RagError("--output needs --input FILE (a batch); a single command prints its answer.")
    if output is not None:
        if not output.strip():
            raise RagError("--output is empty; give a file path for the JSON lines.")
        check_output_file(output)
    if input is None:
        check_command(text)
        clf = _interpreter(backend, mode, model, base_url, k, fallback, timeout, single=True)
        try:
            res = clf.classify(text)
        finally:
            _close(clf)
        if as_json:
            typer.echo(json.dumps(res.as_dict(explain=explain)))
            return
        typer.echo(f"style: {res.style}  level: {res.level} (intensity {res.intensity:.2f})  "
                   f"confidence: {res.confidence:.2f}  backend: {res.backend}")  # fmt: skip
        if res.uncertain:
            typer.echo(f"  uncertain: {res.reason} (the safe default: normal L2)")
        if res.fallback_from:
            typer.echo(f"  (fell back from {res.fallback_from}: {res.error})")
        if explain:
            typer.echo(f"  rationale: {res.rationale}")
            for t, s, lv, sc in res.retrieved:
                typer.echo(f"  {sc:.3f}  {s:<12} {lv or '-':<3} {t}")
        return
    texts = _read_commands(input)
    if not texts:
        raise RagError(f"{input}: the command file holds no commands.")
    clf = _interpreter(backend, mode, model, base_url, k, fallback, timeout)
    try:
        results = clf.classify_batch(texts)
    finally:
        _close(clf)
    lines = [json.dumps(r.as_dict(explain=explain)) for r in results]
    if output:
        from lcpersona.files import atomic_write_text

        atomic_write_text(output, "\n".join(lines) + "\n")
        typer.echo(f"{len(lines)} commands interpreted -> {output}")
    else:
        typer.echo("\n".join(lines))


@command
def eval(
    backend: Annotated[str, typer.Option(help="embedded, openai or ollama.")] = "embedded",
    model: Annotated[str | None, typer.Option(help="Model name for an LLM backend.")] = None,
    base_url: Annotated[str | None, typer.Option(help="Server URL for an LLM backend.")] = None,
    modes: Annotated[
        str,
        typer.Option(help="Comma-separated; auto: zero-shot,retrieval,supervised (embedded) or zero-shot,rag (LLM)."),
    ] = "auto",
    sets: Annotated[
        str, typer.Option(help="Comma-separated: explicit,mixed,implicit,holdout,independent,independent2.")
    ] = "explicit,mixed,implicit",
    limit: Annotated[int | None, typer.Option(min=1, help="Only the first N commands of each set.")] = None,
    out: Annotated[str, typer.Option(help="Folder for eval.csv and the confusion matrices.")] = "eval-out",
    timeout: Annotated[float, typer.Option(callback=number_in(0.1), help="LLM request timeout [s], >= 0.1.")] = 60.0,
    feedback: Annotated[
        bool, typer.Option("--feedback", help="Score the feedback-turn recogniser instead (eval and blind sets).")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Accuracy on the evaluation sets, zero-shot vs RAG, like the paper's accuracy table."""
    from lcpersona.errors import RagError
    from lcpersona.files import prepare_output_dir
    from lcpersona.interpret.evaluate import evaluate_set, format_table, write_results
    from lcpersona.interpret.retrieval.dataset import ALL_SETS, load_eval_set

    if feedback:
        from lcpersona.files import atomic_write_text
        from lcpersona.interpret.feedback import FeedbackRecognizer, evaluate_feedback

        d = prepare_output_dir(out, what="evaluation output folder")
        rec = FeedbackRecognizer()
        scores = [evaluate_feedback(rec, name) for name in ("eval", "blind")]
        atomic_write_text(d / "feedback_eval.json", json.dumps(scores, indent=2))
        if as_json:
            typer.echo(json.dumps(scores))
            return
        typer.echo(f"{'Set':<8} {'n':>3} {'kind':>7} {'req/fb':>7} {'step':>7}  recall per kind")
        for sc in scores:
            recall = ", ".join(f"{k} {v:.0f}" for k, v in sc["recall"].items())
            typer.echo(f"{sc['set']:<8} {sc['n']:>3} {sc['kind_accuracy']:>6.1f}% {sc['request_vs_feedback']:>6.1f}% "
                       f"{sc['step_accuracy']:>6.1f}%  {recall}")  # fmt: skip
        return
    rows = []
    if modes.strip() == "auto":
        modes = "zero-shot,retrieval,supervised" if backend == "embedded" else "zero-shot,rag"
    mode_list = [m.strip() for m in modes.split(",") if m.strip()]
    set_list = [s_.strip() for s_ in sets.split(",") if s_.strip()]
    if not mode_list:
        allowed = EMBEDDED_MODES if backend == "embedded" else LLM_MODES
        raise RagError(f"--modes {modes!r} names no mode; allowed: {', '.join(allowed)}.")
    mode_list = [_mode(backend, m) for m in mode_list]
    if not set_list:
        raise RagError(f"--sets {sets!r} names no set; allowed: {', '.join(ALL_SETS)}.")
    prepare_output_dir(out, what="evaluation output folder")
    for mode in mode_list:
        clf = _interpreter(backend, mode, model, base_url, 3, False, timeout)
        name = backend if backend == "embedded" else f"{backend}:{model or 'default'}"
        try:
            for s_ in set_list:
                items = load_eval_set(s_)[:limit]
                rows.append(evaluate_set(s_, items, clf.classify_batch, backend=name, mode=mode))
        finally:
            _close(clf)
    path = write_results(rows, out)
    if as_json:
        typer.echo(json.dumps([{"set": r.set, "backend": r.backend, "mode": r.mode, "n": r.n,
                                "accuracy": round(r.accuracy, 2), "level_accuracy": round(r.level_accuracy, 2),
                                "level_macro_f1": round(r.levels["macro_f1"], 3),
                                "always_L2_accuracy": round(r.levels["always_L2_accuracy"], 2),
                                "always_L2_macro_f1": round(r.levels["always_L2_macro_f1"], 3),
                                "uncertain": r.uncertain, "risky_errors": r.risky_errors,
                                "risky_rate": round(r.risky_rate, 2),
                                "families": {k: {"n": int(v["n"]), "accuracy": round(v["accuracy"], 2)}
                                             for k, v in r.families.items()}}
                               for r in rows]))  # fmt: skip
        return
    typer.echo(format_table(rows))
    typer.echo(f"written: {path} and confusion matrices in {_folder(out)}")


rag_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="The RAG dataset: export, generate.")
app.add_typer(rag_app, name="rag")


@rag_app.command("export")
@guarded
def rag_export(out: Annotated[str, typer.Option(help="Output .jsonl")] = "rag_dataset.jsonl") -> None:
    """Write the shipped RAG dataset (and nothing else) as JSONL."""
    from lcpersona.files import atomic_write_text, check_output_file
    from lcpersona.interpret.retrieval.dataset import load_rag_dataset

    check_output_file(out)
    items = load_rag_dataset()
    atomic_write_text(out, "\n".join(json.dumps(c.as_dict()) for c in items) + "\n")
    typer.echo(f"{len(items)} commands -> {out}")


export_app = typer.Typer(
    no_args_is_help=True, rich_markup_mode=None, help="Write a parameter set for another planner (apollo)."
)
import_app = typer.Typer(
    no_args_is_help=True, rich_markup_mode=None, help="Read a parameter set from another planner's files (apollo)."
)
app.add_typer(export_app, name="export")
app.add_typer(import_app, name="import")


@export_app.command("apollo")
@guarded
def export_apollo(
    out: Annotated[str, typer.Option(help="Output folder (Apollo's source tree layout).")],
    style: StyleOption = "normal",
    level: LevelOption = None,
    intensity: IntensityOption = None,
    dial: DialOption = "derived",
    table: Annotated[str | None, typer.Option(help="paper (default), derived, or a style table file.")] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Replace an Apollo .pb.txt the personalised fields cannot be merged into.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Write a parameter set as Apollo 9.0's configuration files: the piecewise-jerk speed and
    lane-change path task configs (protobuf text) and the acceleration-bound gflags. Into an
    Apollo checkout, the fields are merged into Apollo's own files (everything else kept)."""
    from lcpersona.intensity import select_params
    from lcpersona.interop.apollo import APOLLO_VERSION
    from lcpersona.interop.apollo import export_apollo as write

    sel = select_params(style, level=level, intensity=intensity, table=table, dial=dial)
    files = write(sel.params, out, label=sel.label, force=force)
    data = {"apollo_version": APOLLO_VERSION, "label": sel.label, "params": sel.params.to_dict(),
            "files": [str(f) for f in files]}  # fmt: skip
    if as_json:
        typer.echo(json.dumps(data))
        return
    typer.echo(f"{sel.label} -> Apollo {APOLLO_VERSION} config under {_folder(out)}:")
    for f in files:
        typer.echo(f"  {f}")


@import_app.command("apollo")
@guarded
def import_apollo(
    directory: Annotated[str, typer.Argument(help="An Apollo tree (as export apollo writes it, or a checkout).")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Read the 12 parameters back from Apollo's configuration files."""
    from lcpersona.interop.apollo import import_apollo as read

    cfg = read(directory)
    if as_json:
        typer.echo(json.dumps(cfg.as_dict()))
        return
    typer.echo(f"{directory}: {cfg.label or 'Apollo configuration'}")
    for name, value in cfg.params.to_dict().items():
        note = "  (not set in planning.conf: Apollo's default)" if name in cfg.defaults else ""
        typer.echo(f"  {name:<10} {value:g}{note}")


profile_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="Passenger profiles: show, reset.")
app.add_typer(profile_app, name="profile")


@profile_app.command("show")
@guarded
def profile_show(
    passenger: Annotated[str, typer.Argument(help="The passenger id.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """A passenger's current style and intensity, and the history of their commands."""
    from lcpersona.errors import ProfileError
    from lcpersona.profiles import ProfileStore

    with ProfileStore() as store:
        prof = store.get(passenger)
    if prof is None:
        raise ProfileError(
            f"No profile for passenger {passenger!r}; a command with --passenger {passenger} starts one."
        )
    if as_json:
        typer.echo(json.dumps(prof.as_dict()))
        return
    typer.echo(f"passenger {prof.passenger}: {prof.style.value} at intensity {prof.intensity:.2f}, "
               f"{len(prof.history)} turns")  # fmt: skip
    for h in prof.history:
        typer.echo(f'  {h.kind:<8} {h.before[0]} {h.before[1]:.2f} -> {h.after[0]} {h.after[1]:.2f}  "{h.text}"')


@profile_app.command("reset")
@guarded
def profile_reset(passenger: Annotated[str, typer.Argument(help="The passenger id.")]) -> None:
    """Forget a passenger's profile and history."""
    from lcpersona.profiles import ProfileStore

    with ProfileStore() as store:
        gone = store.reset(passenger)
    typer.echo(f"passenger {passenger}: profile {'deleted' if gone else 'did not exist'}")


def _agent(spec: str, timeout: float) -> Any:
    """'openai:MODEL@URL' or 'ollama:MODEL@URL'."""
    from lcpersona.errors import RagError
    from lcpersona.interpret.llm.backends import make_backend

    kind, _, rest = spec.partition(":")
    model, _, url = rest.partition("@")
    if kind not in ("openai", "ollama") or not model or not url:
        raise RagError(f"Bad agent {spec!r}; expected openai:MODEL@URL or ollama:MODEL@URL.")
    return make_backend(kind, base_url=url, model=model, timeout=timeout)


@rag_app.command("generate")
@guarded
def rag_generate(
    question_agent: Annotated[list[str], typer.Option(help="openai:MODEL@URL (repeat for several models).")],
    answer_agent: Annotated[str, typer.Option(help="openai:MODEL@URL")],
    validation_agent: Annotated[str, typer.Option(help="openai:MODEL@URL")],
    n: Annotated[int, typer.Option(min=1, help="Configurations to generate.")] = 30,
    seed: Annotated[int, typer.Option(min=0)] = 0,
    out: Annotated[str, typer.Option(help="Output folder (accepted/ambiguous/rejected .jsonl).")] = "rag-generated",
    timeout: Annotated[float, typer.Option(callback=number_in(0.1), help="LLM request timeout [s], >= 0.1.")] = 120.0,
    as_json: Annotated[bool, typer.Option("--json")] = False,
) -> None:
    """Generate commands with question, answer and validation agents (resumable, de-duplicated).

    Configurations whose agents failed stay pending (a re-run tries them again) and make the
    exit code 1."""
    from lcpersona.files import prepare_output_dir
    from lcpersona.interpret.llm.generate import Generator, configurations
    from lcpersona.interpret.retrieval.dataset import load_rag_dataset
    from lcpersona.interpret.retrieval.embedder import default_embedder

    prepare_output_dir(out, what="generation output folder")
    agents = [_agent(q, timeout) for q in question_agent] + [_agent(answer_agent, timeout),
                                                             _agent(validation_agent, timeout)]  # fmt: skip
    try:
        gen = Generator(agents[:-2], agents[-2], agents[-1], default_embedder(), existing=load_rag_dataset())
        counts = gen.run(configurations(n, seed=seed), out)
    finally:
        for agent in {id(a): a for a in agents}.values():
            _close(agent)
    typer.echo(
        json.dumps(counts) if as_json else ", ".join(f"{k}: {v}" for k, v in counts.items()) + f" -> {_folder(out)}"
    )
    if counts["failed"]:
        typer.echo(
            f"Error: {counts['failed']} of {n} configuration(s) failed (see {_folder(out)}failed.jsonl); "
            "they stay pending: re-run the same command when the agents are reachable.",
            err=True,
        )
        raise typer.Exit(code=1)


def run(argv: list[str] | None = None) -> int:
    """Run the CLI on ``argv`` (default: ``sys.argv[1:]``) and return the exit code. Usage errors
    (unknown option, bad value) are one line on stderr, like every other error."""
    try:  # recent Typer carries its own copy of Click
        from typer._click import exceptions as click_exc
    except ImportError:  # pragma: no cover - older Typer on Click
        from click import exceptions as click_exc  # type: ignore[no-redef]

    try:
        rv = app(args=argv, standalone_mode=False, prog_name="lcpersona")
    except click_exc.NoArgsIsHelpError as exc:
        typer.echo(exc.format_message())  # the help, as Click's standalone mode shows it
        return 0
    except click_exc.ClickException as exc:
        ctx = getattr(exc, "ctx", None)
        hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
        message = " ".join(exc.format_message().split())
        typer.echo(f"Error: {message}{hint}", err=True)
        return exc.exit_code
    except (KeyboardInterrupt, typer.Abort):
        typer.echo("Interrupted.", err=True)
        return 130
    return rv if isinstance(rv, int) else 0


def main() -> None:
    """Console-script entry point."""
    sys.exit(run())


if __name__ == "__main__":
    main()
