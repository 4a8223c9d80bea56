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
    assert (
        out["style"] == "aggressive"
        and out["level"] in {"L1", "L2", "L3"}
        and out["backend"] == "embedded (supervised)"
    )
    assert 0.5 < out["confidence"] <= 1.0 and len(out["retrieved"]) == 3
    assert out["retrieved"][0]["score"] >= out["retrieved"][2]["score"]
    # the wording's intensity on the dial, and the level as its tercile, in JSON and in the text output
    tiny = json.loads(runner.invoke(app, ["classify", "Drive a tiny bit faster.", "--json"], env=env).stdout)
    assert (tiny["style"], tiny["level"], tiny["intensity"]) == ("aggressive", "L1", 0.1)
    text = runner.invoke(app, ["classify", "Drive a tiny bit faster."], env=env).stdout
    assert text.startswith("style: aggressive  level: L1 (intensity 0.10)  confidence: ")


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
    # the line of the file, counted with the header (checked before any model loads)
    assert res.exit_code == 2 and res.output.strip() == (
        f'Error: {src} line 3: The command is empty; give a sentence such as "I\'m late for my flight".'
    )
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
    assert res.exit_code == 2 and res.output.strip() == (
        "Error: Unknown mode 'few-shot' for the embedded backend; allowed: supervised, retrieval, zero-shot."
    )
    res = runner.invoke(app, ["classify", "hurry", "--mode", "rag"], env=env)  # rag needs an LLM
    assert res.exit_code == 2 and "('rag' is an LLM prompted with retrieved examples" in res.output
    res = runner.invoke(app, ["classify", "hurry", "--backend", "openai", "--mode", "retrieval"], env=env)
    assert res.exit_code == 2 and res.output.strip() == (
        "Error: Unknown mode 'retrieval' for an LLM backend; allowed: rag, zero-shot."
    )


def test_llm_down_without_and_with_fallback(env: dict[str, str]) -> None:
    args = ["classify", "hurry up", "--backend", "openai", "--base-url", "http://127.0.0.1:9/v1", "--timeout", "1"]
    res = runner.invoke(app, args, env=env)
    assert res.exit_code == 2 and "cannot connect" in res.output and res.output.count("\n") == 1
    res = runner.invoke(app, [*args, "--fallback", "--json"], env=env)
    assert res.exit_code == 0
    out = json.loads(res.output.strip().splitlines()[-1])
    assert out["backend"] == "embedded (supervised)" and out["fallback_from"].startswith("openai:")
    assert out["style"] == "aggressive"


def test_accuracy_writes_the_table_and_confusions(env: dict[str, str], tmp_path: Path) -> None:
    res = runner.invoke(app, ["accuracy", "--out", str(tmp_path), "--json"], env=env)
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output.strip().splitlines()[-1])
    acc = {(r["set"], r["mode"]): r["accuracy"] for r in rows}
    sup = {s: acc[(s, "supervised")] for s in ("explicit", "mixed", "implicit")}
    assert sup["explicit"] >= 97 and sup["mixed"] >= 93 and sup["implicit"] >= 88
    # the supervised classifier beats the retrieval vote, which beats the style descriptions
    assert all(acc[(s, "supervised")] > acc[(s, "retrieval")] > acc[(s, "zero-shot")] for s in sup)
    import pandas as pd

    table = pd.read_csv(tmp_path / "eval.csv")
    assert len(table) == 9 and set(table["mode"]) == {"zero-shot", "retrieval", "supervised"}
    conf = pd.read_csv(tmp_path / "confusion_implicit_supervised_8.csv", index_col=0)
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


def test_drive_keeps_a_stated_maximum_speed(env: dict[str, str], tmp_path: Path) -> None:
    # the shipped scenario starts the ego at 126 km/h under a 130 km/h limit
    res = runner.invoke(app, ["drive", "--command", "keep it under 100", "--json", "--out", str(tmp_path)], env=env)
    assert res.exit_code == 0, res.output
    out = json.loads(res.output.strip().splitlines()[-1])
    assert out["interpretation"]["constraints"]["max_speed_kmh"] == 100.0
    assert out["speed_request"]["reference_kmh"] < 100.0 and not out["speed_request"]["capped_at_limit"]
    import pandas as pd

    v_kmh = 3.6 * pd.read_csv(tmp_path / "trace.csv")["v"]
    assert v_kmh.max() <= 100.0 and len(out["lane_changes"]) >= 2
    # the 40 s end comes while it closes on the third 80 km/h car: held by traffic, a valid drive
    assert out["valid"], out["invalid_reason"]
    assert not (out["safety"]["collision"] or out["safety"]["offroad"] or out["safety"]["loss_of_control"])
    # a wish above the legal limit is reported as capped and never driven
    fast = runner.invoke(app, ["drive", "--command", "do 160 km/h", "--json"], env=env)
    got = json.loads(fast.output.strip().splitlines()[-1])["speed_request"]
    assert got["capped_at_limit"] and got["reference_kmh"] < 130.0


def test_eval_text_keeps_the_embedded_rows_apart_from_the_papers_layout() -> None:
    from lcpersona.interpret.accuracy import EvalRow, format_table

    def row(s: str, b: str, m: str, acc: float) -> EvalRow:
        import pandas as pd

        return EvalRow(s, b, m, 80, acc, float("nan"), pd.DataFrame(), 0, 1.0, risky_errors=2, non_aggressive=53)

    text = format_table(
        [row("implicit", "embedded", "zero-shot", 61.3), row("implicit", "embedded", "retrieval", 87.5),
         row("implicit", "embedded", "supervised", 96.2), row("implicit", "openai:m", "zero-shot", 70.0),
         row("implicit", "openai:m", "rag", 80.0)]
    )  # fmt: skip
    lines = text.splitlines()
    # each row ends with the risky errors: non-aggressive commands answered aggressive
    assert lines[0].split() == ["Set", "Backend", "Zero-shot", "RAG", "Gain", "risky", "errors"]
    assert lines[1].split() == ["implicit", "openai:m", "70.0%", "80.0%", "+10.0", "2/53", "(3.8%)"]
    assert lines[3].split() == ["Set", "embedded:", "zero-shot", "retrieval", "vote", "supervised", "risky", "errors"]
    assert lines[4].split() == ["implicit", "61.3%", "87.5%", "96.2%", "2/53", "(3.8%)"]


def test_levels_against_the_always_L2_baseline(env: dict[str, str], tmp_path: Path) -> None:
    sets = "explicit,mixed,implicit,holdout,independent"
    res = runner.invoke(
        app, ["accuracy", "--sets", sets, "--modes", "supervised", "--json", "--out", str(tmp_path)], env=env
    )
    assert res.exit_code == 0, res.output
    rows = {r["set"]: r for r in json.loads(res.stdout)}
    assert set(rows) == set(sets.split(","))
    # accuracy and macro-F1 beat always answering L2 on every set with intensity words ...
    for name in ("explicit", "mixed", "holdout", "independent"):
        r = rows[name]
        assert r["level_accuracy"] > r["always_L2_accuracy"] and r["level_macro_f1"] > r["always_L2_macro_f1"], r
    # ... and equal it on the implicit set, which has none: the rule answers L2 there (docs/interpretation.md)
    r = rows["implicit"]
    assert r["level_accuracy"] == r["always_L2_accuracy"] and r["level_macro_f1"] == r["always_L2_macro_f1"], r
