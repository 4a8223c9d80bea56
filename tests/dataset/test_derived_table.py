"""The shipped derived table: it is what the default sweep (on the scenario suite) gives, and its
rows form the dynamism ladder when re-driven on the suite.

The table was derived with the planner as it was before the safety envelope, which
``SimConfig(safety=False)`` keeps; it is re-driven that way here. (With the envelope the
conservative rows change in the congested-gap scenario, where admission refuses the gap Apollo's
test accepted: docs/dataset.md. Re-deriving the table under the envelope is the dataset's next pass.)
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from lcpersona.dataset.design import space_filling
from lcpersona.params import Level, Style, StyleTable, derived_table
from lcpersona.sim.kpi import measure_kpis
from lcpersona.sim.simulation import SimConfig, simulate
from lcpersona.sim.suite import load_suite

#: How far a re-driven suite mean may lie from the stored one. The QPs stop at OSQP's tolerances
#: (speed eps_abs = eps_rel = 1e-5, path 1e-4), so two CPUs whose kernels round differently may end a
#: solve at different points inside them, and a closed loop carries that on (a change starts a cycle
#: earlier or later). ``python benchmarks/solver_tolerance.py`` re-drives these rows with both
#: tolerances 100x tighter: the suite means move by up to 0.167 s (T_lc), 0.064 m/s^2 (max|a_y|) and
#: 0.018 (E_ay). Two solves that each meet the shipped tolerances may lie on either side of the
#: tight one: twice that is the bound. (On the CPU that stored the table the re-drive agrees to
#: 1e-5; on another one it differed by 1.2e-5 m/s^2.)
TOLERANCE = {"T_lc": 0.34, "max_abs_ay": 0.13, "E_ay": 0.037}
#: The planner the table was derived with (see the module docstring).
AS_DERIVED = SimConfig(safety=False)


@pytest.fixture(scope="module")
def table() -> StyleTable:
    return derived_table()


def test_rows_are_samples_of_the_default_sweep(table: StyleTable) -> None:
    design = space_filling(465, seed=0)
    for key in table:
        sid = int(table.kpis(*key)["sample_id"])
        assert design.params(sid) == table[key]


@pytest.fixture(scope="module")
def suite_means(table: StyleTable) -> dict[tuple[Style, Level], dict[str, float]]:
    """Every row re-driven on every suite scenario: the mean over the scenarios of each run's
    T_lc, max|a_y| (mean of the per-change maxima) and E_ay, as the sweep stores them."""
    scenarios = load_suite()
    out = {}
    for key in table:
        reps = [measure_kpis(simulate(table[key], sc, AS_DERIVED)) for sc in scenarios.values()]
        assert all(r.valid for r in reps), (key, [r.invalid_reason for r in reps])
        out[key] = {k: float(np.mean([r.summary[f"{k}_mean"] for r in reps])) for k in ("T_lc", "max_abs_ay", "E_ay")}
    return out


def test_re_driving_reproduces_the_stored_kpis(table: StyleTable, suite_means: dict) -> None:  # type: ignore[type-arg]
    for key, m in suite_means.items():
        for k, v in m.items():
            assert v == pytest.approx(table.kpis(*key)[k], abs=TOLERANCE[k]), (key, k)


def test_the_rows_form_the_dynamism_ladder_on_the_suite(suite_means: dict) -> None:  # type: ignore[type-arg]
    """aggressive L3 > L2 > L1 > every normal row > conservative L1 > L2 > L3 in dynamism: T_lc
    increasing along that order, max|a_y| and E_ay decreasing."""
    order = [(Style.AGGRESSIVE, Level.L3), (Style.AGGRESSIVE, Level.L2), (Style.AGGRESSIVE, Level.L1)]
    order += sorted(((Style.NORMAL, lv) for lv in Level), key=lambda k: suite_means[k]["T_lc"])
    order += [(Style.CONSERVATIVE, Level.L1), (Style.CONSERVATIVE, Level.L2), (Style.CONSERVATIVE, Level.L3)]
    t = [suite_means[k]["T_lc"] for k in order]
    ay = [suite_means[k]["max_abs_ay"] for k in order]
    e = [suite_means[k]["E_ay"] for k in order]
    assert all(a < b for a, b in pairwise(t)), t
    assert all(a > b for a, b in pairwise(ay)), ay
    assert all(a > b for a, b in pairwise(e)), e
