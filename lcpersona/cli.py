"""The ``lcpersona`` command line: parse the options, call the application layer
(:mod:`lcpersona.app`), print its outcome. Nothing here decides anything a library user would
have to re-write."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import typer

from lcpersona.app.classify import InterpreterSpec
from lcpersona.cli_support import emit, fail, guarded, number_in, shipped_scenario_names

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts carry units in square brackets ([m/s]): print them, not markup
    help="Personalised highway lane changes.",
)

F = TypeVar("F", bound=Callable[..., Any])


def command(fn: F) -> F:
    """Register ``fn`` as a command of the main app (errors as in :func:`guarded`)."""
    app.command()(guarded(fn))
    return fn


O = typer.Option
Json = Annotated[bool, O("--json", help="Print one JSON object.")]
StyleOpt = Annotated[str, O(help="aggressive, normal or conservative.")]
LevelOpt = Annotated[str | None, O(help="L1, L2 (default) or L3.")]
IntensityOpt = Annotated[
    float | None, O(callback=number_in(0.0, 1.0), help="Continuous intensity X in [0, 1] (instead of --level).")
]
DialOpt = Annotated[str, O(help="With --intensity: derived (default) or an intensity_dial.json.")]
TableOpt = Annotated[str | None, O(help="paper (default), derived, or a style table file (.json/.csv).")]
TableStr = Annotated[str, O(help="paper (default), derived, or a style table file.")]
StylesOpt = Annotated[str | None, O(help="Comma-separated styles (default: all three).")]
Workers = Annotated[int | None, O(min=1, help="Worker processes (default: all cores).")]
Scheduler = Annotated[str | None, O(help="Dask scheduler address, e.g. tcp://HOST:8786.")]
VehicleOpt = Annotated[str, O(help="Vehicle model: kinematic (default) or dynamic (single track with tyres).")]
ScriptOpt = Annotated[
    str | None, O(help="A passenger's turns during the drive: a YAML list of {t: seconds, say: text}.")
]
Backend = Annotated[str, O(help="Interpreter: embedded (default, offline), openai or ollama.")]
ModelOpt = Annotated[str | None, O(help="Model name for an LLM backend.")]
BaseUrl = Annotated[str | None, O(help="Server URL for an LLM backend.")]
Fallback = Annotated[bool, O("--fallback", help="With an LLM backend: use the embedded interpreter if the LLM fails.")]
Timeout = Annotated[float, O(callback=number_in(0.1), help="LLM request timeout [s], >= 0.1.")]


@command
def presets(
    table: Annotated[str | None, O(help="A style table file (.json or .csv); default: the paper's.")] = None,
    intensity: Annotated[
        bool, O("--intensity", help="Print the intensity dial's parameter curve (X = 0, 0.1, ..., 1).")
    ] = False,
    dial: DialOpt = "derived",
    styles: Annotated[str | None, O(help="With --intensity: comma-separated styles (default: all).")] = None,
    out: Annotated[str | None, O(help="With --intensity: write intensity_curve.csv and .png here.")] = None,
    as_json: Json = False,
) -> None:
    """Print a style table (the paper's 9 presets by default), or with --intensity the continuous
    intensity dial: the 12 parameters of each style against X in [0, 1]."""
    from lcpersona.app.presets import CurveRequest, intensity_curve
    from lcpersona.app.presets import presets as table_outcome

    if not intensity:
        for name, value in (("--out", out), ("--styles", styles)):
            if value is not None:
                raise fail(f"{name} needs --intensity (it belongs to the intensity curve).")
        emit(table_outcome(table), as_json)
        return
    if table is not None:
        raise fail("--table and --intensity exclude each other: the curve comes from the intensity dial (--dial).")
    emit(intensity_curve(CurveRequest(dial, styles, out)), as_json)


@command
def plan(
    style: StyleOpt = "normal",
    level: Annotated[str, O(help="L1, L2 or L3.")] = "L2",
    speed: Annotated[float, O(callback=number_in(1.0, 60.0), help="Ego speed [m/s], 1 to 60.")] = 35.0,
    as_json: Json = False,
) -> None:
    """Plan one lane change (speed QP + path QP) for a preset and print it."""
    from lcpersona.app.presets import plan as plan_one

    emit(plan_one(style, level, speed), as_json)


@command
def demo() -> None:
    """The README demo: the paper's presets and one planned lane change per style."""
    from lcpersona.app.presets import demo as run_demo

    emit(run_demo("demo-out"), False)


@command
def drive(
    style: StyleOpt = "normal",
    level: LevelOpt = None,
    intensity: IntensityOpt = None,
    dial: DialOpt = "derived",
    table: TableOpt = None,
    params: Annotated[str | None, O(help="One parameter set (.json with the 12 parameters).")] = None,
    scenario: Annotated[
        str | None,
        O(
            help=f"A shipped scenario by name ({', '.join(shipped_scenario_names())}) or a scenario file "
            "(.yaml/.toml/.json); default: three_vehicle."
        ),
    ] = None,
    commonroad: Annotated[
        str | None, O(help="A CommonRoad scenario (.xml): its lanelets, recorded traffic and ego start.")
    ] = None,
    out: Annotated[str | None, O(help="Write trace.csv, summary.json, figure.png (+ solution.xml) here.")] = None,
    as_json: Json = False,
    command_text: Annotated[
        str | None, O("--command", help="A passenger's command; its interpretation picks style and level.")
    ] = None,
    backend: Backend = "embedded",
    model: ModelOpt = None,
    base_url: BaseUrl = None,
    fallback: Fallback = False,
    passenger: Annotated[
        str | None, O(help="A passenger id: drive their profile's style and intensity (--command: a turn first).")
    ] = None,
    vehicle: VehicleOpt = "kinematic",
    script: ScriptOpt = None,
) -> None:
    """Drive the scenario with one parameter set and report the lane-change KPIs.

    With --command, the command is interpreted first and its (style, level) picks the row of
    --table (default then: the derived table, whose levels follow L3 = strongest like the
    interpreter's)."""
    from lcpersona.app.drive import DriveRequest
    from lcpersona.app.drive import drive as run_drive

    spec = InterpreterSpec(backend, "auto", model, base_url, 3, fallback, 30.0)
    req = DriveRequest(style, level, intensity, dial, table, params, scenario, commonroad, out, command_text,
                       passenger, vehicle, spec, script)  # fmt: skip
    emit(run_drive(req), as_json)


@command
def sweep(
    out: Annotated[str, O(help="Output folder (samples.sqlite, tables, summary, figures).")] = "sweep-out",
    n: Annotated[int, O(min=1, max=1_000_000, help="Samples of the space-filling design (the paper: 465).")] = 465,
    seed: Annotated[int, O(min=0, help="Design seed.")] = 0,
    design: Annotated[str, O(help="space-filling, factorial, one-at-a-time or file.")] = "space-filling",
    design_file: Annotated[str | None, O(help="A .csv/.json design (with --design file).")] = None,
    values: Annotated[int, O(min=1, max=1000, help="Equally spaced values per parameter.")] = 5,
    factors: Annotated[str, O(help="Comma-separated parameters of a factorial design.")] = "w_l,w_dl",
    workers: Workers = None,
    scheduler: Scheduler = None,
    dask_local: Annotated[bool, O("--dask-local", help="Run on a local Dask cluster.")] = False,
    resume: Annotated[bool, O("--resume", help="Finish a sweep this folder holds part of.")] = False,
    stall_timeout: Annotated[
        float, O(callback=number_in(1.0), help="Give up when no sample finishes for this long [s], >= 1.")
    ] = 600.0,
    vehicle: VehicleOpt = "kinematic",
    vary_all: Annotated[
        bool, O("--vary-all", help="Vary delta_adc and dl_max too (held at Apollo's defaults by default).")
    ] = False,
    scenarios: Annotated[
        str, O(help="suite (default: the 4 suite scenarios), paper (the paper's alone), or names, comma-separated.")
    ] = "suite",
    spacing: Annotated[str, O(help="Grid of the weights: log (geometric, default) or linear.")] = "log",
    as_json: Json = False,
) -> None:
    """Sweep the 12 parameters, cluster the behaviours into styles and rank their intensity."""
    from lcpersona.app.sweep import SweepRequest
    from lcpersona.app.sweep import sweep as run_sweep

    emit(run_sweep(SweepRequest(out, n, seed, design, design_file, values, factors, workers, scheduler, dask_local,
                                resume, stall_timeout, vehicle, vary_all, scenarios, spacing)), as_json)  # fmt: skip


@command
def sensitivity(
    base: Annotated[str, O(help="Base preset STYLE:LEVEL of --table.")] = "normal:L2",
    table: Annotated[str | None, O(help="paper (default), derived, or a style table file.")] = None,
    values: Annotated[int, O(min=2, max=21, help="Values per parameter over its sweep range.")] = 5,
    scenarios: Annotated[str | None, O(help="Comma-separated suite scenarios (default: the whole suite).")] = None,
    vehicle: VehicleOpt = "kinematic",
    workers: Workers = None,
    scheduler: Scheduler = None,
    out: Annotated[str | None, O(help="Write sensitivity.json, the runs and a tornado figure here.")] = None,
    as_json: Json = False,
) -> None:
    """One parameter at a time over its sweep range, on the scenario suite: which of the 12 act."""
    from lcpersona.app.sweep import SensitivityRequest
    from lcpersona.app.sweep import sensitivity as run_sensitivity

    emit(run_sensitivity(SensitivityRequest(base, table, values, scenarios, vehicle, workers, scheduler, out)), as_json)


@command
def evaluate(
    table: TableStr = "paper",
    styles: StylesOpt = None,
    levels: Annotated[str | None, O(help="Comma-separated levels (default: L1,L2,L3).")] = None,
    seeds: Annotated[int, O(min=1, max=1000, help="Drives per preset (traffic seeds S..S+N-1).")] = 1,
    seed: Annotated[int, O(min=0, max=2**31 - 1000, help="First traffic seed S.")] = 1,
    density: Annotated[
        float, O(callback=number_in(0.0, 60.0), help="Traffic density [vehicles per km and lane], 0 to 60.")
    ] = 12.0,
    net: Annotated[
        str | None, O(help="A SUMO .net.xml, or a shipped one: motorway (default), three_lane, lane_drop.")
    ] = None,
    start_edge: Annotated[str | None, O(help="Route start edge (default: the longest path).")] = None,
    end_edge: Annotated[str | None, O(help="Route end edge (with --start-edge).")] = None,
    vehicle: Annotated[str, O(help="Ego vehicle model: kinematic (default) or dynamic.")] = "kinematic",
    workers: Workers = None,
    scheduler: Scheduler = None,
    out: Annotated[str | None, O(help="Write events/runs parquet, the table (CSV, Markdown) and figures here.")] = None,
    window: Annotated[
        str, O(help="Lane-change window: motion (the paper's, default) or centre (0.1 m off the centres).")
    ] = "motion",
    keep_right_ttc: Annotated[
        float | None,
        O(callback=number_in(0.5, 120.0), help="Return right only for this free stretch [s], 0.5 to 120 (default 8)."),
    ] = None,
    reference: Annotated[
        bool, O("--reference", help="Also drive SUMO's own car (LC2013) per seed: its lane changes/km.")
    ] = False,
    script: ScriptOpt = None,
    as_json: Json = False,
) -> None:
    """Complete drives of the presets through SUMO traffic on a motorway: the paper's KPI table
    (with --script: one drive per seed in which the passenger talks, reported by segments)."""
    from lcpersona.app.evaluate import EvaluateRequest
    from lcpersona.app.evaluate import evaluate as run_evaluate

    req = EvaluateRequest(table, styles, levels, seeds, seed, density, net, start_edge, end_edge, vehicle, workers,
                          scheduler, out, window, keep_right_ttc, reference, script)  # fmt: skip
    emit(run_evaluate(req), as_json)


@command
def stress(
    n: Annotated[int, O(min=1, max=100_000, help="Random situations to draw.")] = 100,
    seed: Annotated[int, O(min=0, max=2**31 - 1, help="Seed of the situations.")] = 1,
    table: TableStr = "paper",
    styles: StylesOpt = None,
    levels: Annotated[str | None, O(help="Comma-separated levels (default: L2).")] = None,
    workers: Workers = None,
    scheduler: Scheduler = None,
    out: Annotated[str | None, O(help="Keep every run here (re-run resumes) and the failures' YAML.")] = None,
    as_json: Json = False,
) -> None:
    """Random highway situations under several presets, judged by the safety monitor (docs/safety.md)."""
    from lcpersona.app.evaluate import StressRequest
    from lcpersona.app.evaluate import stress as run_stress

    emit(run_stress(StressRequest(n, seed, table, styles, levels, workers, scheduler, out)), as_json)


@command
def classify(
    text: Annotated[str | None, typer.Argument(help='The command, e.g. "I\'m late for my flight".')] = None,
    input: Annotated[str | None, O("--input", help="Batch: a file of commands (lines, CSV/TSV/JSONL).")] = None,
    output: Annotated[str | None, O("--output", help="Batch: write one JSON object per line here.")] = None,
    mode: Annotated[
        str,
        O(
            help="auto (default): supervised (embedded) or rag (LLM). Embedded: supervised, retrieval (top-k vote), "
            "zero-shot (style descriptions); LLM: rag (top-3 retrieved examples in the prompt), zero-shot."
        ),
    ] = "auto",
    backend: Backend = "embedded",
    model: ModelOpt = None,
    base_url: BaseUrl = None,
    k: Annotated[int, O(min=1, max=20, help="Retrieved examples.")] = 3,
    fallback: Fallback = False,
    timeout: Timeout = 30.0,
    explain: Annotated[bool, O("--explain", help="Show the retrieved examples and scores.")] = False,
    passenger: Annotated[
        str | None, O(help="A passenger id: the command is a turn (request or feedback) of their profile.")
    ] = None,
    as_json: Json = False,
) -> None:
    """Interpret a passenger's command as a driving style and level.

    With --passenger, the command is a turn of that passenger's profile: a new request sets the
    style and intensity, feedback on the last drive ("that was too abrupt", "a bit more") moves
    them by a step (docs/personalisation.md)."""
    from lcpersona.app.classify import ClassifyRequest
    from lcpersona.app.classify import classify as run_classify

    spec = InterpreterSpec(backend, mode, model, base_url, k, fallback, timeout)
    outcome = run_classify(ClassifyRequest(text, input, output, passenger, explain, spec))
    emit(outcome, as_json and input is None)  # a batch prints one JSON object per line anyway


def accuracy(
    backend: Backend = "embedded",
    model: ModelOpt = None,
    base_url: BaseUrl = None,
    modes: Annotated[
        str, O(help="Comma-separated; auto: zero-shot,retrieval,supervised (embedded) or zero-shot,rag (LLM).")
    ] = "auto",
    sets: Annotated[
        str, O(help="Comma-separated: explicit,mixed,implicit,holdout,independent,independent2,independent3.")
    ] = "explicit,mixed,implicit",
    limit: Annotated[int | None, O(min=1, help="Only the first N commands of each set.")] = None,
    out: Annotated[str, O(help="Folder for eval.csv and the confusion matrices.")] = "eval-out",
    timeout: Timeout = 60.0,
    feedback: Annotated[
        bool, O("--feedback", help="Score the feedback-turn recogniser instead (eval and blind sets).")
    ] = False,
    as_json: Json = False,
) -> None:
    """The interpreter's accuracy on the evaluation sets, zero-shot vs RAG (the paper's accuracy table)."""
    from lcpersona.app.accuracy import AccuracyRequest, feedback_accuracy
    from lcpersona.app.accuracy import accuracy as run_accuracy

    if feedback:
        outcome = feedback_accuracy(out)
        emit(outcome, as_json, outcome.data["scores"])
        return
    spec = InterpreterSpec(backend, "auto", model, base_url, 3, False, timeout)
    outcome = run_accuracy(AccuracyRequest(modes, sets, limit, out, spec))
    emit(outcome, as_json, outcome.data["rows"])


app.command("accuracy")(guarded(accuracy))
app.command("eval", hidden=True, help="The old name of accuracy (kept for one release).")(guarded(accuracy))

rag_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="The RAG dataset: export, generate.")
export_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None,
                         help="Write a parameter set for another planner (apollo).")  # fmt: skip
import_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None,
                         help="Read a parameter set from another planner's files (apollo).")  # fmt: skip
profile_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="Passenger profiles: show, reset.")
for _sub, _name in ((rag_app, "rag"), (export_app, "export"), (import_app, "import"), (profile_app, "profile")):
    app.add_typer(_sub, name=_name)


@rag_app.command("export")
@guarded
def rag_export(out: Annotated[str, O(help="Output .jsonl")] = "rag_dataset.jsonl") -> None:
    """Write the shipped RAG dataset (and nothing else) as JSONL."""
    from lcpersona.app.interop import export_rag

    emit(export_rag(out), False)


@rag_app.command("generate")
@guarded
def rag_generate(
    question_agent: Annotated[list[str], O(help="openai:MODEL@URL (repeat for several models).")],
    answer_agent: Annotated[str, O(help="openai:MODEL@URL")],
    validation_agent: Annotated[str, O(help="openai:MODEL@URL")],
    n: Annotated[int, O(min=1, help="Configurations to generate.")] = 30,
    seed: Annotated[int, O(min=0)] = 0,
    out: Annotated[str, O(help="Output folder (accepted/ambiguous/rejected .jsonl).")] = "rag-generated",
    timeout: Annotated[float, O(callback=number_in(0.1), help="LLM request timeout [s], >= 0.1.")] = 120.0,
    as_json: Annotated[bool, O("--json")] = False,
) -> None:
    """Generate commands with question, answer and validation agents (resumable, de-duplicated).

    Configurations whose agents failed stay pending (a re-run tries them again) and make the
    exit code 1."""
    from lcpersona.app.interop import GenerateRequest, generate

    emit(generate(GenerateRequest(question_agent, answer_agent, validation_agent, n, seed, out, timeout)), as_json)


@export_app.command("apollo")
@guarded
def export_apollo(
    out: Annotated[str, O(help="Output folder (Apollo's source tree layout).")],
    style: StyleOpt = "normal",
    level: LevelOpt = None,
    intensity: IntensityOpt = None,
    dial: DialOpt = "derived",
    table: Annotated[str | None, O(help="paper (default), derived, or a style table file.")] = None,
    force: Annotated[
        bool, O("--force", help="Replace an Apollo .pb.txt the personalised fields cannot be merged into.")
    ] = False,
    reference_speed: Annotated[
        float | None,
        O(help="Speed [m/s], 5 to 60, at which Apollo's path QP equals lcpersona's (default 35: 126 km/h)."),
    ] = None,
    as_json: Json = False,
) -> None:
    """Write a parameter set as Apollo 9.0's configuration files: the piecewise-jerk speed and
    lane-change path task configs (protobuf text) and the acceleration-bound gflags. Into an
    Apollo checkout, the fields are merged into Apollo's own files (everything else kept). The
    path weights are converted to Apollo's convention at --reference-speed."""
    from lcpersona.app.interop import ExportRequest
    from lcpersona.app.interop import export_apollo as write

    emit(write(ExportRequest(out, style, level, intensity, dial, table, force, reference_speed)), as_json)


@import_app.command("apollo")
@guarded
def import_apollo(
    directory: Annotated[str, typer.Argument(help="An Apollo tree (as export apollo writes it, or a checkout).")],
    as_json: Json = False,
) -> None:
    """Read the 12 parameters back from Apollo's configuration files."""
    from lcpersona.app.interop import import_apollo as read

    emit(read(directory), as_json)


@profile_app.command("show")
@guarded
def profile_show(passenger: Annotated[str, typer.Argument(help="The passenger id.")], as_json: Json = False) -> None:
    """A passenger's current style and intensity, and the history of their commands."""
    from lcpersona.app.interop import profile_show as show

    emit(show(passenger), as_json)


@profile_app.command("reset")
@guarded
def profile_reset(passenger: Annotated[str, typer.Argument(help="The passenger id.")]) -> None:
    """Forget a passenger's profile and history."""
    from lcpersona.app.interop import profile_reset as reset

    emit(reset(passenger), False)


@command
def serve(
    host: Annotated[str, O(help="Address to bind; another than loopback needs --token.")] = "127.0.0.1",
    port: Annotated[int, O(min=0, max=65535, help="TCP port.")] = 8000,
    token: Annotated[str | None, O(envvar="LCPERSONA_TOKEN", help="Bearer token the /v1 endpoints require.")] = None,
) -> None:
    """Serve the application layer over HTTP (docs/service.md; OpenAPI docs at /docs) until SIGTERM."""
    from lcpersona.app.service import serve as run_service

    run_service(host, port, token)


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
