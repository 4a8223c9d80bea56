"""classify / eval / drive --command on the embedded default, as a user runs them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lcpersona.cli import app

runner = CliRunner()


@pytest.fixture()
def env(index_dir: Path) -> dict[str, str]:
    return {"LCPERSONA_CACHE": str(index_dir)}


def test_classify_json_and_explain(env: dict[str, str]) -> None:
    res = runner.invoke(app, ["classify", "I'm late for my flight", "--json", "--explain"], env=env)
    assert res.exit_code == 0, res.output
    out = json.loads(res.output.strip().splitlines()[-1])
    assert out["style"] == "aggressive" and out["level"] in {"L1", "L2", "L3"} and out["backend"] == "embedded"
    assert 0.5 < out["confidence"] <= 1.0 and len(out["retrieved"]) == 3
    assert out["retrieved"][0]["score"] >= out["retrieved"][2]["score"]


@pytest.mark.parametrize("text", ["", "   "])
def test_empty_command_is_one_line_exit_2(env: dict[str, str], text: str) -> None:
    res = runner.invoke(app, ["classify", text], env=env)
    assert res.exit_code == 2
    assert res.output.strip() == 'Error: The command is empty; give a sentence such as "I\'m late for my flight".'


@pytest.mark.parametrize("suffix", [".txt", ".csv", ".tsv", ".jsonl"])
def test_batch_files_keep_order(env: dict[str, str], tmp_path: Path, suffix: str) -> None:
    texts = ["Please slow down", "We're late for the airport", "Just the normal commute"]
    src = tmp_path / f"in{suffix}"
    if suffix == ".txt":
        src.write_text("\n".join(texts) + "\n")
    elif suffix == ".jsonl":
        src.write_text("\n".join(json.dumps({"text": t}) for t in texts) + "\n")
    else:
        sep = "\t" if suffix == ".tsv" else ","
        src.write_text(f"id{sep}text\n" + "\n".join(f"{i}{sep}{t}" for i, t in enumerate(texts)) + "\n")
    out = tmp_path / "out.jsonl"
    res = runner.invoke(app, ["classify", "--input", str(src), "--output", str(out)], env=env)
    assert res.exit_code == 0, res.output
    rows = [json.loads(line) for line in out.read_text().splitlines()]
    assert [r["text"] for r in rows] == texts
    assert [r["style"] for r in rows] == ["conservative", "aggressive", "normal"]


def test_batch_with_an_empty_line_in_csv_is_rejected(env: dict[str, str], tmp_path: Path) -> None:
    src = tmp_path / "in.csv"
    src.write_text('text\nhurry\n"  "\n')
    res = runner.invoke(app, ["classify", "--input", str(src), "--output", str(tmp_path / "o.jsonl")], env=env)
    assert res.exit_code == 2 and res.output.strip() == f"Error: {src}: command 2 is empty."
    assert not (tmp_path / "o.jsonl").exists()
    bad = tmp_path / "in2.csv"
    bad.write_text("words\nhurry\n")
    res = runner.invoke(app, ["classify", "--input", str(bad)], env=env)
    assert res.exit_code == 2 and "no 'text' column" in res.output


def test_unknown_backend_and_mode(env: dict[str, str]) -> None:
    res = runner.invoke(app, ["classify", "hurry", "--backend", "gpt"], env=env)
    assert (
        res.exit_code == 2 and res.output.strip() == "Error: Unknown backend 'gpt'; allowed: embedded, openai, ollama."
    )
    res = runner.invoke(app, ["classify", "hurry", "--mode", "few-shot"], env=env)
    assert res.exit_code == 2 and res.output.strip() == "Error: Unknown mode 'few-shot'; allowed: rag, zero-shot."


def test_llm_down_without_and_with_fallback(env: dict[str, str]) -> None:
    args = ["classify", "hurry up", "--backend", "openai", "--base-url", "http://127.0.0.1:9/v1", "--timeout", "1"]
    res = runner.invoke(app, args, env=env)
    assert res.exit_code == 2 and "cannot connect" in res.output and res.output.count("\n") == 1
    res = runner.invoke(app, [*args, "--fallback", "--json"], env=env)
    assert res.exit_code == 0
    out = json.loads(res.output.strip().splitlines()[-1])
    assert out["backend"] == "embedded" and out["fallback_from"].startswith("openai:") and out["style"] == "aggressive"


def test_eval_writes_the_table_and_confusions(env: dict[str, str], tmp_path: Path) -> None:
    res = runner.invoke(app, ["eval", "--out", str(tmp_path), "--json"], env=env)
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output.strip().splitlines()[-1])
    acc = {(r["set"], r["mode"]): r["accuracy"] for r in rows}
    assert acc[("explicit", "rag")] >= 97 and acc[("mixed", "rag")] >= 93 and acc[("implicit", "rag")] >= 88
    assert all(acc[(s, "rag")] > acc[(s, "zero-shot")] for s in ("explicit", "mixed", "implicit"))
    import pandas as pd

    table = pd.read_csv(tmp_path / "eval.csv")
    assert len(table) == 6 and set(table["mode"]) == {"zero-shot", "rag"}
    conf = pd.read_csv(tmp_path / "confusion_implicit_rag_5.csv", index_col=0)
    assert int(conf.to_numpy().sum()) == 80


def test_drive_with_a_command(env: dict[str, str]) -> None:
    res = runner.invoke(app, ["drive", "--command", "My baby is asleep in the back", "--json"], env=env)
    assert res.exit_code == 0, res.output
    out = json.loads(res.output.strip().splitlines()[-1])
    assert out["interpretation"]["style"] == "conservative" and out["style"] == "conservative"
    assert out["valid"] and len(out["lane_changes"]) >= 2
    assert out["table"] == "derived"
    urgent = runner.invoke(app, ["drive", "--command", "I'm late for my flight", "--json"], env=env)
    fast = json.loads(urgent.output.strip().splitlines()[-1])
    assert fast["style"] == "aggressive" and fast["summary"]["T_lc_mean"] < out["summary"]["T_lc_mean"]
