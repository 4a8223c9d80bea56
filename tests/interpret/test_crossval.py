"""Grouped cross-validation and calibration: paraphrases never split, folds even, a temperature
that lowers the calibration error, and calibrated confidences in the interpreter."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lcpersona.interpret.model.calibration import (
    calibrate,
    calibration_key,
    expected_calibration_error,
    load_calibration,
    shipped_temperature,
    temperature_scale,
)
from lcpersona.interpret.model.classifier import EmbeddedClassifier
from lcpersona.interpret.model.crossval import group_folds, grouped_cv, paraphrase_groups
from lcpersona.interpret.retrieval.dataset import load_rag_dataset
from lcpersona.interpret.retrieval.index import RagIndex


def test_groups_are_connected_components_and_folds_keep_them_whole() -> None:
    angle = np.radians([0.0, 25.0, 90.0, 50.0, 180.0])
    v = np.stack([np.cos(angle), np.sin(angle)], axis=1).astype(np.float32)
    # 0~1 and 1~3 at cos 25 deg = 0.91, 0~3 only 0.64: {0, 1, 3} is one group through 1; 2 and 4 alone
    groups = paraphrase_groups(v, 0.8)
    assert groups[0] == groups[1] == groups[3] and len(set(groups.tolist())) == 3
    folds = group_folds(np.array([0, 0, 0, 1, 2, 3, 4, 5]), folds=3)
    assert len(set(folds[:3].tolist())) == 1  # a group stays in one fold
    assert sorted(np.bincount(folds).tolist()) == [2, 3, 3]


def test_ece_and_temperature_on_a_known_overconfident_model() -> None:
    rng = np.random.default_rng(0)
    n = 4000
    labels = rng.integers(0, 3, n)
    p_true = 0.6  # right 60 % of the time, but claims 0.95
    pred = np.where(rng.random(n) < p_true, labels, (labels + rng.integers(1, 3, n)) % 3)
    probs = np.full((n, 3), 0.025)
    probs[np.arange(n), pred] = 0.95
    ece, table = expected_calibration_error(probs, labels)
    assert ece == pytest.approx(0.95 - 0.6, abs=0.03) and len(table) == 1
    t = calibrate(probs, labels)
    assert t > 1.5  # softened
    cal = temperature_scale(probs, t)
    assert np.allclose(cal.sum(axis=1), 1.0) and (cal.argmax(axis=1) == pred).all()  # the answer is unchanged
    assert expected_calibration_error(cal, labels)[0] < 0.03


def test_grouped_cv_on_the_rag_set(plain: RagIndex, tmp_path: Path) -> None:
    cv = grouped_cv(plain.items, plain.vectors)
    s = cv.summary()
    for g in np.unique(cv.groups):
        assert len(set(cv.folds[cv.groups == g].tolist())) == 1  # no paraphrase group split across folds
    assert (
        s["n"] == len(plain.items) and s["folds"] == 5 and max(np.bincount(cv.folds)) - min(np.bincount(cv.folds)) <= 2
    )
    assert 75.0 <= s["grouped_cv_accuracy"] <= 100.0 and set(s["recall"]) == {"aggressive", "normal", "conservative"}
    # the temperature minimises the log-loss, not the binned ECE: far from 1 it lowers the ECE too, near 1
    # (1.001 on the 2455 commands of the third template pass: 0.0285 -> 0.0286) the two tie within a bin's noise
    assert s["ece_after"] < s["ece_before"] + 0.002 and (
        abs(s["temperature"] - 1.0) < 0.05 or s["ece_after"] < s["ece_before"]
    )
    assert cv.plot(tmp_path / "rel.png").read_bytes()[:4] == b"\x89PNG"


def test_the_shipped_calibration_belongs_to_the_shipped_classifier(embedded: EmbeddedClassifier) -> None:
    """benchmarks/rag_cv.py --write-calibration wrote it for today's data and code (else rerun it)."""
    cal = load_calibration()
    assert cal is not None and cal["key"] == calibration_key(load_rag_dataset())
    tuned, frozen = cal["grouped_cv"], cal["frozen_grouped_cv"]
    assert tuned["grouped_cv_accuracy"] > frozen["grouped_cv_accuracy"]  # fine-tuning per fold helps
    # the tuned heads are close to calibrated (T about 1; ECE 0.015 before, 0.014 after on the 2473 commands
    # with the third template pass, 0.032 / 0.035 on 1633 before it, 0.016 / 0.019 on the 982 before the
    # templates); the temperature minimises the log-loss
    assert tuned["ece_after"] < 0.04 and tuned["ece_before"] < 0.04 and tuned["n"] == len(load_rag_dataset())
    assert 0.9 < cal["temperature"] < 1.2
    assert 0.0 < cal["domain_sure"] < 1.0
    # the interpreter's confidences are these calibrated probabilities
    assert embedded.tuned and embedded._heads.temperature == pytest.approx(cal["temperature"])
    assert shipped_temperature(load_rag_dataset()) == pytest.approx(cal["temperature"])


def test_an_unknown_training_set_is_left_uncalibrated(caplog: pytest.LogCaptureFixture) -> None:
    assert shipped_temperature(load_rag_dataset()[:50]) == 1.0
    assert "uncalibrated" in caplog.text
