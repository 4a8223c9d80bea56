"""`lcpersona evaluate`: the paper's table on the default motorway, an unseen network, outputs, errors."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from lcpersona.cli import app, run

runner = CliRunner()
pytestmark = pytest.mark.slow


def test_the_paper_table_on_the_default_motorway_orders_like_the_paper() -> None:
    """The issue's acceptance run: 9 presets, one drive each, on 2 workers."""
    res = runner.invoke(app, ["evaluate", "--table", "paper", "--seeds", "1", "--workers", "2", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["runs"] == 9 and out["collisions"] == 0 and out["sumo_collisions"] == 0
    rows = out["rows"]
    assert [(r["style"], r["level"]) for r in rows] == [
        (s, lv) for s in ("aggressive", "normal", "conservative") for lv in ("L1", "L2", "L3")
    ]
    assert all(r["n_lane_changes"] >= 3 for r in rows)
    agree = out["agreement"]
    assert all(agree["styles_ordered"].values()), agree["styles_ordered"]
    for kpi in ("T_lc", "max_abs_ay", "E_ay"):
        assert agree["spearman"][kpi] >= 0.9, (kpi, agree["spearman"])
    style_mean = {s: sum(r["T_lc_mean"] for r in rows if r["style"] == s) / 3 for s in ("aggressive", "conservative")}
    assert style_mean["aggressive"] < style_mean["conservative"]


def test_an_unseen_network_writes_every_output(unseen_net: Path, tmp_path: Path) -> None:
    out_dir = tmp_path / "ev"
    res = runner.invoke(
        app,
        ["evaluate", "--net", str(unseen_net), "--styles", "aggressive,conservative", "--levels", "L2",
         "--workers", "2", "--json", "--out", str(out_dir)],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["route"]["edges"] == ["A", "C"] and out["collisions"] == 0
    assert [r["style"] for r in out["rows"]] == ["aggressive", "conservative"]
    events = pd.read_parquet(out_dir / "events.parquet")
    runs = pd.read_parquet(out_dir / "runs.parquet")
    assert len(runs) == 2 and len(events) == sum(r["n_lane_changes"] for r in out["rows"])
    agg, con = (events[events["style"] == s] for s in ("aggressive", "conservative"))
    assert agg["T_lc"].mean() < con["T_lc"].mean()
    assert agg["max_abs_ay"].mean() > con["max_abs_ay"].mean()
    table = pd.read_csv(out_dir / "table.csv")
    assert list(table["n_lane_changes"]) == [r["n_lane_changes"] for r in out["rows"]]
    md = (out_dir / "table.md").read_text()
    assert md.count("\n") == 4 and "| Aggressive | L2 |" in md and "own max" in md.splitlines()[0]
    for png in ("kpi_distributions.png", "route_map.png"):
        assert (out_dir / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out_dir / "summary.json").read_text())["rows"] == out["rows"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--net", "{bad}"], "not a SUMO network"),
        (["--start-edge", "nope", "--end-edge", "main8"], "edge 'nope' does not exist in"),
        (["--styles", "wild"], "Unknown style 'wild'; allowed: aggressive, normal, conservative."),
        (["--density", "80"], "--density"),
        (["--seeds", "0"], "--seeds"),
        (["--table", "{bad}"], "bad.xml"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text("<net><edge>")
    code = run(["evaluate", *[a.replace("{bad}", str(bad)) for a in args]])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = [x for x in err.strip().splitlines() if x.strip()]
    assert len(lines) == 1 and message in lines[0], err
