"""The level rule (lcpersona.interpret.model.levels): every part of it as a minimal pair, the same sentence
with and without the cue, and its accuracy on the RAG set against always answering L2."""

from __future__ import annotations

import pytest

from lcpersona.interpret.model.levels import intensity_cue, intensity_score, level_of
from lcpersona.interpret.retrieval.dataset import EVAL_SETS, HOLDOUT, load_eval_set, load_rag_dataset


@pytest.mark.parametrize(
    ("with_cue", "without", "level"),
    [
        ("Drive a bit faster.", "Drive faster.", "L1"),
        ("Speed up a touch, please.", "Speed up, please.", "L1"),
        ("Could you be slightly more careful?", "Could you be more careful?", "L1"),
        ("Drive much faster.", "Drive faster.", "L3"),
        ("Slow down a lot.", "Slow down.", "L3"),
        ("Be very gentle with the lane changes.", "Be gentle with the lane changes.", "L3"),
        ("Tone it way down.", "Tone it down.", "L3"),
        ("Go as fast as possible.", "Go fast.", "L3"),
        ("Be as gentle as you can.", "Be gentle.", "L3"),
        ("Full speed ahead.", "Speed ahead.", "L3"),
        ("Take the fastest line you can.", "Take the line you can.", "L3"),
    ],
)
def test_degree_words_that_modify_the_driving_set_the_level(with_cue: str, without: str, level: str) -> None:
    assert intensity_cue(with_cue) == level
    assert intensity_cue(without) == ""


@pytest.mark.parametrize(
    "text",
    [
        "I'm a bit anxious today.",  # the degree word describes the passenger, not the driving
        "My passenger is very nervous.",  # "passenger" is not the manner word "passing"
        "I really need the toilet.",
        "I'd rather you waited for a really big gap.",
        "Drive in a relaxed way.",  # "way" is a noun here
        "Stay in the right lane as much as possible.",  # "as much as possible" is not about a manner
        "Let's not be the slowest car on the road.",  # a negated superlative
        "Don't drive very fast.",  # a negated degree word
        "I'm not very tired.",
    ],
)
def test_degree_words_outside_the_driving_or_negated_say_nothing(text: str) -> None:
    assert intensity_cue(text) == ""


def test_a_small_word_wins_over_a_large_one() -> None:
    assert intensity_cue("A little slower, not much.") == "L1"
    assert intensity_cue("Much slower.") == "L3"


def test_curly_apostrophes_are_read_like_straight_ones() -> None:
    assert intensity_cue("Don\u2019t go very fast.") == intensity_cue("Don't go very fast.") == ""


def test_the_rule_beats_always_l2_on_the_rag_set() -> None:
    labelled = [c for c in load_rag_dataset(templates=False) if c.level]
    rule = sum((intensity_cue(c.text) or "L2") == c.level for c in labelled) / len(labelled)
    always = sum(c.level == "L2" for c in labelled) / len(labelled)
    assert len(labelled) == 654
    assert always == pytest.approx(0.823, abs=0.001)
    assert rule == pytest.approx(0.901, abs=0.002)


@pytest.mark.parametrize(
    ("graded", "plain", "x"),
    [
        ("Go a tiny bit faster.", "Go a bit faster.", (0.1, 0.2)),
        ("Speed up a tad.", "Speed up a touch.", (0.1, 0.2)),
        ("Drive extremely carefully.", "Drive very carefully.", (0.9, 0.8)),
        ("Much much faster!", "Much faster!", (0.9, 0.8)),
        ("As fast as possible.", "Much faster.", (1.0, 0.8)),
    ],
)
def test_the_continuous_intensity_grades_the_degree_words(graded: str, plain: str, x: tuple[float, float]) -> None:
    assert (intensity_score(graded), intensity_score(plain)) == pytest.approx(x)
    # the finer X keeps the level of the rule: its tercile
    assert intensity_cue(graded) == intensity_cue(plain) == level_of(x[0])


def test_the_intensity_orders_the_wording_and_its_terciles_are_the_levels() -> None:
    ladder = ["Drive a tiny bit faster.", "Drive a bit faster.", "Drive faster.", "Drive much faster.",
              "Drive extremely fast.", "Drive as fast as possible."]  # fmt: skip
    xs = [intensity_score(t) for t in ladder]
    assert xs[2] is None  # no degree word: the caller's neutral 0.5
    graded = [x for x in xs if x is not None]
    assert graded == sorted(graded) and len(set(graded)) == len(graded)
    assert [level_of(x) for x in (0.0, 0.33, 0.34, 0.5, 0.66, 0.67, 1.0)] == ["L1", "L1", "L2", "L2", "L2", "L3", "L3"]
    assert intensity_score("I'm not very tired.") is None and intensity_score("Don't go much faster.") is None


def test_every_shipped_command_gets_the_level_of_its_intensity() -> None:
    texts = [c.text for c in load_rag_dataset()] + [c.text for s in (*EVAL_SETS, HOLDOUT) for c in load_eval_set(s)]
    for t in texts:
        x = intensity_score(t)
        assert intensity_cue(t) == ("" if x is None or level_of(x) == "L2" else level_of(x)), t
    assert sum(intensity_score(t) in (0.1, 0.9, 1.0) for t in texts) > 20  # the finer grades do occur
    # the terciles of X (no degree word: 0.5) score what the rule scores on the labelled RAG commands
    # (the hand-written ones: a template's level is its section's, not its wording's)
    labelled = [c for c in load_rag_dataset(templates=False) if c.level]
    terciles = [level_of(0.5 if (x := intensity_score(c.text)) is None else x) for c in labelled]
    assert sum(lv == c.level for lv, c in zip(terciles, labelled, strict=True)) / len(labelled) == pytest.approx(
        0.901, abs=0.002
    )
