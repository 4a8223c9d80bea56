"""The shipped derived table: it is what the sweep gives, and it keeps the style ordering."""

from __future__ import annotations

import numpy as np
import pytest

from lcpersona.dataset.design import space_filling
from lcpersona.params import Level, Style, StyleTable, derived_table
from lcpersona.sim.kpi import evaluate
from lcpersona.sim.simulation import simulate


@pytest.fixture(scope="module")
def table() -> StyleTable:
    return derived_table()


def test_rows_are_samples_of_the_default_sweep(table: StyleTable) -> None:
    design = space_filling(465, seed=0)
    for key in table:
        sid = int(table.kpis(*key)["sample_id"])
        assert design.params(sid) == table[key]


def test_driving_the_derived_table_keeps_the_style_ordering(table: StyleTable) -> None:
    means: dict[str, dict[str, float]] = {}
    for style in Style:
        reps = [evaluate(simulate(table[(style, lv)])) for lv in Level]
        assert all(r.valid for r in reps), [r.invalid_reason for r in reps]
        for lv, rep in zip(Level, reps, strict=True):
            # the run reproduces the KPIs the sweep stored for that sample
            assert rep.summary["T_lc_mean"] == pytest.approx(table.kpis(style, lv)["T_lc"], abs=1e-9)
        means[style.value] = {
            k: float(np.mean([r.summary[k] for r in reps])) for k in ("T_lc_mean", "max_abs_ay", "E_ay_mean")
        }
    agg, nor, con = (means[s.value] for s in Style)
    assert agg["T_lc_mean"] < nor["T_lc_mean"] < con["T_lc_mean"]
    assert agg["max_abs_ay"] > nor["max_abs_ay"] > con["max_abs_ay"]
    assert agg["E_ay_mean"] > nor["E_ay_mean"] > con["E_ay_mean"]


def test_levels_rise_in_intensity(table: StyleTable) -> None:
    for style in Style:
        s = [table.kpis(style, lv)["S"] for lv in Level]
        assert s == sorted(s)
