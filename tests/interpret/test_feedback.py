"""Feedback turns: request vs feedback and its direction on sets written before the model, the
step-size rule on minimal pairs."""

from __future__ import annotations

from pathlib import Path

import pytest

from lcpersona.errors import RagError
from lcpersona.interpret.feedback import (
    TURN_KINDS,
    FeedbackRecognizer,
    evaluate_feedback,
    load_feedback_set,
    step_cue,
    training_turns,
)


@pytest.fixture(scope="module")
def recognizer(index_dir: Path) -> FeedbackRecognizer:
    return FeedbackRecognizer(cache_dir=str(index_dir))


@pytest.mark.parametrize(
    ("plain", "small", "large"),
    [
        ("Go faster.", "Go a bit faster.", "Go much faster."),
        ("Less.", "A little less.", "A lot less."),
        ("Smoother, please.", "Slightly smoother, please.", "Way smoother, please."),
        ("More.", "Just a touch more.", "Loads more."),
        (
            "Calm the lane changes down.",
            "Calm the lane changes down a tad.",
            "Calm the lane changes down considerably.",
        ),
    ],
)
def test_step_words_make_minimal_pairs(plain: str, small: str, large: str) -> None:
    assert (step_cue(plain), step_cue(small), step_cue(large)) == ("n", "s", "l")


def test_a_small_word_wins_over_a_large_one() -> None:
    assert step_cue("A little less, not much.") == "s"


def test_the_sets_are_disjoint_and_well_formed() -> None:
    train = {t.text.lower() for t in training_turns()}
    for name in ("eval", "blind"):
        items = load_feedback_set(name)
        assert {t.kind for t in items} == set(TURN_KINDS)
        assert not [t.text for t in items if t.text.lower() in train]
        assert all(bool(t.step) == (t.kind in ("calmer", "livelier", "more", "less")) for t in items)
    assert len(load_feedback_set("eval")) == 78 and len(load_feedback_set("blind")) == 40
    with pytest.raises(RagError, match="Unknown feedback set 'x'; allowed: train, eval, blind."):
        load_feedback_set("x")


def test_accuracy_on_the_sets_written_before_the_model(recognizer: FeedbackRecognizer) -> None:
    ev = evaluate_feedback(recognizer, "eval")
    blind = evaluate_feedback(recognizer, "blind")
    assert ev["kind_accuracy"] >= 80.0 and blind["kind_accuracy"] >= 80.0, (ev, blind)
    assert ev["request_vs_feedback"] >= 85.0 and blind["request_vs_feedback"] >= 90.0
    assert ev["step_accuracy"] >= 85.0
    assert min(ev["recall"].values()) >= 50.0, ev["recall"]


@pytest.mark.parametrize(
    ("text", "kind", "step"),
    [
        ("That was too abrupt.", "calmer", "n"),
        ("You can go a bit faster.", "livelier", "s"),
        ("Perfect, keep it like that.", "keep", ""),
        ("A bit more.", "more", "s"),
        ("A bit less.", "less", "s"),
        ("I'm late for my flight.", "request", ""),
        ("My baby is asleep in the back.", "request", ""),
        ("Drive aggressively.", "request", ""),
    ],
)
def test_the_issues_turns(recognizer: FeedbackRecognizer, text: str, kind: str, step: str) -> None:
    turn = recognizer.recognise(text)
    assert (turn.kind, turn.step) == (kind, step), turn.probabilities
    assert turn.is_feedback == (kind != "request")


def test_empty_turn_is_refused(recognizer: FeedbackRecognizer) -> None:
    with pytest.raises(RagError, match="The command is empty"):
        recognizer.recognise("  ")


def test_eval_feedback_cli_reports_both_sets(tmp_path: Path, index_dir: Path) -> None:
    import json

    from typer.testing import CliRunner

    from lcpersona.cli import app

    res = CliRunner().invoke(
        app,
        ["accuracy", "--feedback", "--json", "--out", str(tmp_path / "fb")],
        env={"LCPERSONA_CACHE": str(index_dir)},
    )
    assert res.exit_code == 0, res.output
    scores = json.loads(res.stdout)
    assert [s["set"] for s in scores] == ["eval", "blind"] and [s["n"] for s in scores] == [78, 40]
    assert json.loads((tmp_path / "fb" / "feedback_eval.json").read_text()) == scores
