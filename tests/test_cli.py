"""The CLI: exit codes, one-line errors, the numbers it prints."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lcpersona.cli import app
from lcpersona.params import PAPER_TABLE

runner = CliRunner()


def test_presets_prints_the_paper_table() -> None:
    res = runner.invoke(app, ["presets"])
    assert res.exit_code == 0
    lines = res.output.strip().splitlines()
    assert len(lines) == 10
    assert lines[1].split() == [
        "aggressive",
        "L1",
        "0.6",
        "30",
        "0.3",
        "0.2",
        "-3",
        "3",
        "3",
        "5",
        "200",
        "5000",
        "0.5",
        "3",
    ]


def test_presets_json_round_trips() -> None:
    res = runner.invoke(app, ["presets", "--json"])
    assert res.exit_code == 0
    data = json.loads(res.output)
    assert len(data["rows"]) == 9
    assert data["rows"][8]["params"]["w_dddl"] == PAPER_TABLE[("conservative", "L3")].w_dddl


def test_plan_json_orders_the_styles() -> None:
    reach = {}
    for style in ("aggressive", "normal", "conservative"):
        res = runner.invoke(app, ["plan", "--style", style, "--level", "L2", "--json"])
        assert res.exit_code == 0, res.output
        out = json.loads(res.output)
        assert out["speed_status"] == "solved" and out["path_status"] == "solved"
        assert out["a_min"] >= PAPER_TABLE[(style, "L2")].a_min - 1e-4
        reach[style] = out["station_within_0.1m"]
    assert reach["aggressive"] < reach["normal"] < reach["conservative"]


def test_bad_style_is_one_line_and_exit_2() -> None:
    res = runner.invoke(app, ["plan", "--style", "sporty"])
    assert res.exit_code == 2
    assert res.output.strip() == "Error: Unknown style 'sporty'; allowed: aggressive, normal, conservative."


def test_bad_table_file_is_one_line_and_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "t.csv"
    bad.write_text("style,level\n")
    res = runner.invoke(app, ["presets", "--table", str(bad)])
    assert res.exit_code == 2
    assert res.output.count("\n") == 1 and "missing column(s) w_s" in res.output


def test_out_of_range_option_is_rejected() -> None:
    res = runner.invoke(app, ["plan", "--speed", "100"])
    assert res.exit_code == 2
    assert "Invalid value for '--speed'" in res.output


def test_drive_help_lists_the_shipped_scenarios_and_help_shows_units() -> None:
    from lcpersona.sim.scenario import shipped_scenarios

    res = runner.invoke(app, ["drive", "--help"])
    assert res.exit_code == 0, res.output
    text = " ".join(res.output.split())  # the help is wrapped at the terminal's width
    names = ", ".join(shipped_scenarios())
    assert len(shipped_scenarios()) == 9 and names.startswith("abort, above_limit, blocked_stopped_car, ")
    expected = f"--scenario <str> A shipped scenario by name ({names}) or a scenario file (.yaml/.toml/.json); "
    assert expected + "default: three_vehicle." in text
    res = runner.invoke(app, ["plan", "--help"])
    assert "Ego speed [m/s], 1 to 60." in " ".join(res.output.split())  # square brackets printed, not markup


def test_drive_json_reports_events_and_writes_the_trace(tmp_path: Path) -> None:
    res = runner.invoke(app, ["drive", "--style", "aggressive", "--level", "L3", "--json", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["valid"] is True and data["invalid_reason"] is None
    assert len(data["lane_changes"]) >= 2
    for ev in data["lane_changes"]:
        assert ev["t_end"] - ev["t_start"] == pytest.approx(ev["T_lc"], abs=1e-3)
    assert data["summary"]["T_lc_mean"] == pytest.approx(
        sum(e["T_lc"] for e in data["lane_changes"]) / len(data["lane_changes"]), abs=1e-3
    )
    import pandas as pd

    trace = pd.read_csv(tmp_path / "trace.csv")
    assert {"t", "x", "y", "v", "a_y", "delta_sw", "r", "X_V1", "Y_V3"} <= set(trace.columns)
    assert 20.0 < trace["t"].iloc[-1] <= 40.0
    assert (tmp_path / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((tmp_path / "summary.json").read_text())["summary"] == data["summary"]


def test_drive_bad_params_file_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "p.json"
    bad.write_text(json.dumps({**PAPER_TABLE[("normal", "L1")].to_dict(), "dl_max": -1}))
    res = runner.invoke(app, ["drive", "--params", str(bad)])
    assert res.exit_code == 2
    assert res.output.strip() == (
        f"Error: {bad}: The 'dl_max' parameter of StyleParams must be a float in the range [0.04, 40]. "
        "Got -1.0 instead."
    )


def test_an_output_folder_given_with_a_slash_is_named_with_one(tmp_path: Path) -> None:
    out = f"{tmp_path}/apollo/"
    res = runner.invoke(app, ["export", "apollo", "--style", "normal", "--level", "L2", "--out", out])
    assert res.exit_code == 0, res.output
    assert res.output.splitlines()[0] == f"normal L2 (table paper) -> Apollo 9.0 config under {tmp_path}/apollo/:"


def test_eval_is_a_hidden_alias_of_accuracy(tmp_path: Path) -> None:
    top = runner.invoke(app, ["--help"]).output
    assert "accuracy" in top and not any(line.split()[:1] == ["eval"] for line in top.splitlines())
    # the old name still runs the same command (here: its one-line refusal of an empty --sets)
    for name in ("accuracy", "eval"):
        res = runner.invoke(app, [name, "--sets", ",", "--out", str(tmp_path / name)])
        assert res.exit_code == 2 and res.output == "Error: --sets ',' names no set; allowed: " + (
            "explicit, mixed, implicit, holdout, independent, independent2, independent3.\n"
        )
