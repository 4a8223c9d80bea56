"""The application layer: a library user gets from ``lcpersona.app`` exactly what the CLI prints,
without the CLI (the CLI only parses, calls and prints)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lcpersona.app.drive import DriveReport, DriveRequest, drive
from lcpersona.app.outcome import Outcome
from lcpersona.app.presets import format_table, plan, presets
from lcpersona.cli import app
from lcpersona.errors import ParameterError, ScenarioError
from lcpersona.params import PAPER_TABLE

runner = CliRunner()
TIMING = ("wall_s", "qp_s")


def _untimed(data: dict[str, object]) -> dict[str, object]:
    return {k: v for k, v in data.items() if k not in TIMING}


def test_a_drive_from_the_library_equals_the_cli_json() -> None:
    report = drive(DriveRequest(style="aggressive", level="L3"))
    assert isinstance(report, DriveReport) and report.exit_code == 0 and report.warnings == []
    assert report.kpis is not None and report.result is not None and report.selection is not None
    assert report.selection.params == PAPER_TABLE["aggressive", "L3"]
    assert len(report.kpis.events) >= 2 and report.data["valid"] is True
    assert report.data["summary"]["T_lc_mean"] == pytest.approx(report.kpis.summary["T_lc_mean"], abs=1e-4)
    res = runner.invoke(app, ["drive", "--style", "aggressive", "--level", "L3", "--json"])
    assert res.exit_code == 0, res.output
    assert _untimed(json.loads(res.output)) == _untimed(report.as_dict())  # the closed loop is deterministic
    text = runner.invoke(app, ["drive", "--style", "aggressive", "--level", "L3"]).output.splitlines()
    assert text[0] == report.lines()[0] == "aggressive L3 on 'three-vehicle weave': valid"


def test_a_drive_request_refuses_two_roads_before_driving() -> None:
    with pytest.raises(ScenarioError, match=r"^--scenario and --commonroad exclude each other"):
        drive(DriveRequest(scenario="three_vehicle", commonroad="x.xml"))
    with pytest.raises(ParameterError, match=r"^--intensity and --level exclude each other"):
        drive(DriveRequest(intensity=0.5, level="L1"))


def test_presets_and_plan_outcomes_are_what_the_cli_prints() -> None:
    out = presets()
    assert out.lines() == [format_table(PAPER_TABLE)] and len(out.as_dict()["rows"]) == 9
    res = runner.invoke(app, ["presets"])
    assert res.output.rstrip("\n") == format_table(PAPER_TABLE)
    p = plan("conservative", "L1", 30.0)
    assert p.as_dict()["speed_status"] == "solved" and p.as_dict()["path_status"] == "solved"
    cli = json.loads(runner.invoke(app, ["plan", "--style", "conservative", "--level", "L1", "--speed", "30",
                                         "--json"]).output)  # fmt: skip
    timing = ("speed_ms", "path_ms")
    assert {k: v for k, v in cli.items() if k not in timing} == {
        k: v for k, v in p.as_dict().items() if k not in timing
    }


def test_an_interrupted_batch_exits_130_with_what_was_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import lcpersona.dataset.sweep as sweep_tasks

    def stop(*args: object, **kwargs: object) -> object:
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_tasks, "run_design", stop)  # Ctrl-C during the drives (error path only)
    out = tmp_path / "sw"
    res = runner.invoke(app, ["sweep", "--n", "4", "--out", str(out)])
    assert res.exit_code == 130
    assert f"Interrupted: finished samples are stored in {out}/samples.sqlite; re-run with --resume." in res.output


def test_an_outcome_with_missing_work_prints_its_warning_and_exits_1(capsys: pytest.CaptureFixture[str]) -> None:
    import typer

    from lcpersona.cli_support import emit

    with pytest.raises(typer.Exit) as stop:
        emit(Outcome({"runs": 3}, ["3 runs"], ["Warning: 1 run(s) kept failing and are missing."], exit_code=1), True)
    assert stop.value.exit_code == 1
    captured = capsys.readouterr()
    assert json.loads(captured.out) == {"runs": 3}
    assert captured.err == "Warning: 1 run(s) kept failing and are missing.\n"
