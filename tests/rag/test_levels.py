"""The level rule (lcpersona.rag.levels): every part of it as a minimal pair, the same sentence
with and without the cue, and its accuracy on the RAG set against always answering L2."""

from __future__ import annotations

import pytest

from lcpersona.rag.dataset import load_rag_dataset
from lcpersona.rag.levels import intensity_cue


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
    labelled = [c for c in load_rag_dataset() if c.level]
    rule = sum((intensity_cue(c.text) or "L2") == c.level for c in labelled) / len(labelled)
    always = sum(c.level == "L2" for c in labelled) / len(labelled)
    assert len(labelled) == 654
    assert always == pytest.approx(0.823, abs=0.001)
    assert rule == pytest.approx(0.901, abs=0.002)
