"""The scripts in examples/ run as a user would run them and print the right numbers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(script: str, *args: str) -> str:
    res = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_plan_lane_change_example() -> None:
    out = run("plan_lane_change.py", "aggressive", "L1").splitlines()
    assert out[0] == "style=aggressive level=L1 status=solved"
    fields = dict(kv.split("=") for kv in out[1].split())
    assert 1.0 < float(fields["reach_s"]) < 4.0
    assert float(fields["max_ay"]) > 0.5


def test_compare_styles_example_orders_the_styles() -> None:
    rows = [line.split(",") for line in run("compare_styles.py").strip().splitlines()]
    assert len(rows) == 9
    mean_t = {}
    mean_ay = {}
    for style in ("aggressive", "normal", "conservative"):
        mine = [r for r in rows if r[0] == style]
        mean_t[style] = sum(float(r[2]) for r in mine) / 3
        mean_ay[style] = sum(float(r[3]) for r in mine) / 3
    assert mean_t["aggressive"] < mean_t["normal"] < mean_t["conservative"]
    assert mean_ay["aggressive"] > mean_ay["normal"] > mean_ay["conservative"]


def test_command_to_lane_change_example(tmp_path: Path) -> None:
    import os

    env = {**os.environ, "LCPERSONA_CACHE": str(tmp_path)}
    res = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "command_to_lane_change.py"), "My baby is asleep in the back"],
        capture_output=True, text=True, timeout=300, check=False, env=env,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    head, tail = res.stdout.strip().splitlines()[-2:]
    fields = dict(kv.split("=") for kv in (head + " " + tail).split())
    assert fields["style"] == "conservative" and fields["valid"] == "True"
    assert int(fields["lane_changes"]) >= 2 and float(fields["T_lc_mean"]) > 4.0


def test_intensity_to_apollo_example(tmp_path: Path) -> None:
    out = run("intensity_to_apollo.py", "aggressive", str(tmp_path / "apollo")).strip().splitlines()
    rows = [dict(kv.split("=") for kv in line.split()) for line in out[:5]]
    t_lc = [float(r["T_lc"]) for r in rows]
    ay = [float(r["max_ay"]) for r in rows]
    assert t_lc == sorted(t_lc, reverse=True) and ay == sorted(ay)  # quicker and harder with X
    assert out[5] == "apollo_files=4 round_trip=True"
    assert (tmp_path / "apollo" / "modules/planning/tasks/lane_change_path/conf/default_conf.pb.txt").is_file()


def test_the_example_table_is_the_derived_table_as_the_project_writes_it() -> None:
    from lcpersona.params import StyleTable

    shipped = (ROOT / "examples" / "derived_table.csv").read_text(encoding="utf-8")
    assert shipped == StyleTable.load("derived").to_csv()  # what StyleTable.save writes for a .csv
    assert StyleTable.load(ROOT / "examples" / "derived_table.csv").to_csv() == shipped  # and reads back


def test_the_example_scenario_waits_for_the_faster_car_then_overtakes_the_truck() -> None:
    import json

    from typer.testing import CliRunner

    from lcpersona.cli import app

    res = CliRunner().invoke(
        app,
        ["drive", "--table", str(ROOT / "examples" / "derived_table.csv"),
         "--scenario", str(ROOT / "examples" / "scenario.yaml"), "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["scenario"] == "example, overtake a truck on three lanes" and data["valid"] is True
    changes = [(e["from_lane"], e["to_lane"]) for e in data["lane_changes"]]
    assert changes == [(0, 1), (1, 0)]  # past the truck and back right
    assert data["lane_changes"][0]["t_start"] > 5.0  # not before the car in the middle lane has passed


def test_the_example_command_file_holds_six_commands() -> None:
    from lcpersona.app.classify import read_commands

    commands = read_commands(str(ROOT / "examples" / "commands.txt"))
    assert len(commands) == 6 and commands[0] == "I'm late for my flight"
