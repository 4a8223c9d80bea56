"""The shipped RAG dataset and evaluation sets: size, balance, variety, disjointness."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from lcpersona.errors import RagError
from lcpersona.interpret.retrieval.dataset import (
    ALL_SETS,
    EVAL_SETS,
    dataset_hash,
    length_bucket,
    load_eval_set,
    load_rag_dataset,
)
from lcpersona.interpret.retrieval.index import RagIndex
from lcpersona.interpret.retrieval.templates import template_key


def test_size_balance_and_implicit_share() -> None:
    items = load_rag_dataset()
    assert len(items) >= 900
    by_style = Counter(c.style for c in items)
    assert set(by_style) == {"aggressive", "normal", "conservative"}
    assert max(by_style.values()) - min(by_style.values()) <= 0.02 * len(items)
    assert sum(c.explicitness == "implicit" for c in items) >= len(items) / 2
    for style in by_style:
        mine = [c for c in items if c.style == style]
        assert sum(c.explicitness == "implicit" for c in mine) >= len(mine) / 2


def test_fields_and_variety() -> None:
    items = load_rag_dataset()
    assert {c.length for c in items} == {"short", "medium", "long"}
    assert {c.difficulty for c in items} == {"easy", "medium", "hard"}
    assert {c.level for c in items} == {"", "L1", "L2", "L3"}
    assert len({c.situation for c in items}) >= 15
    assert len({c.id for c in items}) == len(items)
    assert len({c.text.lower() for c in items}) == len(items)  # no exact duplicates
    assert {c.provenance for c in items} == {"hand-written", "template"}
    hand = [c for c in items if c.provenance == "hand-written"]
    assert len(hand) == 982 and all(c.family == "" for c in hand)
    assert {c.family for c in items if c.provenance == "template"} == {
        "negation", "limits", "spare_time", "reversal", "manoeuvre", "register", "plain_normal"}  # fmt: skip
    assert length_bucket("Slow down.") == "short" and length_bucket(" ".join(["w"] * 15)) == "long"


def test_near_duplicates_are_rare(plain: RagIndex) -> None:
    X = plain.vectors
    S = X @ X.T
    np.fill_diagonal(S, 0.0)
    # the expansions of one template are alike by design (and share a cross-validation group)
    keys = np.array([template_key(c.id) for c in load_rag_dataset()])
    S[keys[:, None] == keys[None, :]] = 0.0
    pairs = int((np.triu(S, 1) >= 0.95).sum())
    assert pairs <= 0.02 * len(X), pairs


@pytest.mark.parametrize("name", EVAL_SETS)
def test_evaluation_sets_are_80_balanced_and_disjoint(name: str, plain: RagIndex) -> None:
    ev = load_eval_set(name)
    assert len(ev) == 80
    assert max(Counter(c.style for c in ev).values()) <= 27
    expl = Counter(c.explicitness for c in ev)
    assert expl == ({"explicit": 80} if name == "explicit" else {"implicit": 80} if name == "implicit" else
                    {"explicit": 40, "implicit": 40})  # fmt: skip
    Q = plain.embedder.encode([c.text for c in ev])
    assert float((Q @ plain.vectors.T).max()) < 0.9


@pytest.mark.parametrize("name", ALL_SETS)
def test_no_template_expansion_is_near_an_evaluation_command(name: str, plain: RagIndex) -> None:
    items = load_rag_dataset()
    rows = [i for i, c in enumerate(items) if c.provenance == "template"]
    Q = plain.embedder.encode([c.text for c in load_eval_set(name)])
    assert float((Q @ plain.vectors[rows].T).max()) < 0.9


def test_hash_and_bad_set() -> None:
    items = load_rag_dataset()
    assert dataset_hash(items) == dataset_hash(list(items))
    assert dataset_hash(items) != dataset_hash(items[:-1])
    allowed = "explicit, mixed, implicit, holdout, independent, independent2, independent3."
    with pytest.raises(RagError, match=f"Unknown evaluation set 'hard'; allowed: {allowed}"):
        load_eval_set("hard")
