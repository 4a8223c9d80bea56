"""The shipped derived table: it is what the sweep gives, and it keeps the style ordering."""

from __future__ import annotations

from itertools import pairwise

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


def test_the_rows_form_the_dynamism_ladder_when_re_driven(table: StyleTable) -> None:
    """aggressive L3 > L2 > L1 > every normal row > conservative L1 > L2 > L3 in dynamism: T_lc
    increasing along that order, max|a_y| (mean of the per-change maxima) and E_ay decreasing."""
    reps = {key: evaluate(simulate(table[key])) for key in table}
    order = [(Style.AGGRESSIVE, Level.L3), (Style.AGGRESSIVE, Level.L2), (Style.AGGRESSIVE, Level.L1)]
    order += sorted(((Style.NORMAL, lv) for lv in Level), key=lambda k: reps[k].summary["T_lc_mean"])
    order += [(Style.CONSERVATIVE, Level.L1), (Style.CONSERVATIVE, Level.L2), (Style.CONSERVATIVE, Level.L3)]
    t = [reps[k].summary["T_lc_mean"] for k in order]
    ay = [reps[k].summary["max_abs_ay_mean"] for k in order]
    e = [reps[k].summary["E_ay_mean"] for k in order]
    assert all(a < b for a, b in pairwise(t)), t
    assert all(a > b for a, b in pairwise(ay)), ay
    assert all(a > b for a, b in pairwise(e)), e
