"""From valid samples to styles and levels (paper "Clustering" and "Style-Intensity Ranking").

1. the 9 clustering features of each valid sample (per-run means of the lane-change KPIs);
2. z-score standardisation over all valid samples;
3. the paper's feature weights: every standardised column scaled by sqrt(weight), so squared
   Euclidean distances are the weighted sums the weights describe;
4. K-means, K = 3 (scikit-learn, seeded, ``n_init`` initialisations);
5. clusters named by their mean T_lc (shortest = aggressive, longest = conservative);
6. Student's t-tests (equal variances) on T_lc between the styles;
7. style intensity, two rules (``intensity=``):

   - ``"paper"``: S_i = ||z_i|| (unweighted z over the 9 features, mean/std over all valid), the
     paper's distance from the mean in any direction;
   - ``"directional"`` (default): the signed position along the styles' own axis. D_i is the
     projection of the weighted z_i on the unit vector from the conservative to the aggressive
     cluster centre (D grows with dynamism); aggressive intensity = D, conservative = -D, normal =
     -|D - D(normal centre)| (the most typical normal behaviour is its strongest expression);

8. three representatives per style at the 20th, 50th and 80th percentile of the intensity within
   the style (L1, L2, L3). With ``"directional"`` they are chosen along the whole ladder
   conservative L3, L2, L1, the normal rows (in D order), aggressive L1, L2, L3, each the sample
   nearest to its percentile target among those more dynamic than the previous row in all three
   of T_lc (shorter), max|a_y| and E_ay (larger): so the table is ordered in every KPI by
   construction, and each row is still a typical member of its band. ``"paper"`` takes the samples
   nearest to the targets, whatever their KPIs;
9. a :class:`StyleTable` (style, level, 12 parameters, their KPIs, S and D);
10. the continuous intensity dial (:func:`lcpersona.intensity.fit_dial`): per style, one line per
    parameter against the rank of the intensity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from lcpersona.errors import DatasetError
from lcpersona.intensity import IntensityDial, fit_dial
from lcpersona.params import PARAM_NAMES, Level, Style, StyleParams, StyleTable
from lcpersona.sim.kpi import KPI_NAMES

__all__ = ["FEATURE_WEIGHTS", "INTENSITY_RULES", "LADDER_KPIS", "LEVEL_QUANTILES", "StyleAnalysis", "analyse"]

INTENSITY_RULES = ("directional", "paper")
#: The KPIs the ladder is ordered in: T_lc decreasing, the other two increasing with dynamism.
LADDER_KPIS = ("T_lc", "max_abs_ay", "E_ay")

#: The paper's clustering weights (Table "Clustering Features"), in KPI_NAMES order.
FEATURE_WEIGHTS: dict[str, float] = {
    "T_lc": 0.2540,
    "max_abs_ax": 0.0367,
    "E_ax": 0.0367,
    "max_abs_ay": 0.1504,
    "E_ay": 0.1660,
    "max_abs_dsw": 0.0608,
    "E_dsw": 0.1155,
    "max_abs_r": 0.0681,
    "E_r": 0.1118,
}
LEVEL_QUANTILES: tuple[float, float, float] = (0.2, 0.5, 0.8)
STYLE_ORDER = (Style.AGGRESSIVE, Style.NORMAL, Style.CONSERVATIVE)


@dataclass(frozen=True, eq=False)
class StyleAnalysis:
    """Results of :func:`analyse`.

    Attributes:
        samples: the valid samples with ``style``, ``cluster``, ``S`` (intensity) and ``level``
            (L1..L3 for the 9 representatives, empty otherwise).
        counts: samples per style.
        p_values: Student's t-test p-values on T_lc, keys "aggressive-normal",
            "normal-conservative", "aggressive-conservative".
        table: the derived style table (L3 = strongest).
        centers: cluster centres in the weighted standardised space, by style.
        dial: the continuous intensity dial fitted to the samples.
    """

    samples: pd.DataFrame
    counts: dict[str, int]
    p_values: dict[str, float]
    table: StyleTable
    centers: dict[str, list[float]]
    inertia: float
    dial: IntensityDial


def analyse(
    frame: pd.DataFrame, *, random_state: int = 0, n_init: int = 20, intensity: str = "directional"
) -> StyleAnalysis:
    """Cluster the valid samples of a sweep (``frame``: rows as stored by the sweep) and pick the
    levels by ``intensity`` (``"directional"`` or ``"paper"``, see the module docstring)."""
    if intensity not in INTENSITY_RULES:
        raise DatasetError(f"Unknown intensity rule {intensity!r}; allowed: {', '.join(INTENSITY_RULES)}.")
    from scipy import stats
    from sklearn.cluster import KMeans

    valid = frame[frame["valid"].astype(bool)].copy()
    valid = valid.dropna(subset=list(KPI_NAMES))
    if len(valid) < 9:
        raise DatasetError(f"Clustering needs at least 9 valid samples (3 styles x 3 levels); got {len(valid)}.")
    X = valid[list(KPI_NAMES)].to_numpy(dtype=float)
    mu = X.mean(axis=0)
    sd = X.std(axis=0, ddof=0)
    sd[sd == 0] = 1.0
    Z = (X - mu) / sd
    w = np.sqrt(np.array([FEATURE_WEIGHTS[k] for k in KPI_NAMES]))
    km = KMeans(n_clusters=3, n_init=n_init, random_state=random_state).fit(Z * w)
    labels = km.labels_
    t_means = [float(valid["T_lc"].to_numpy()[labels == c].mean()) for c in range(3)]
    order = np.argsort(t_means)  # shortest T_lc first
    name_of = {int(c): STYLE_ORDER[rank].value for rank, c in enumerate(order)}
    valid["cluster"] = labels
    valid["style"] = [name_of[int(c)] for c in labels]
    valid["S"] = np.linalg.norm(Z, axis=1)
    centre = {name_of[int(c)]: km.cluster_centers_[c] for c in range(3)}
    axis = centre["aggressive"] - centre["conservative"]
    axis = axis / max(float(np.linalg.norm(axis)), 1e-12)
    valid["D"] = (Z * w) @ axis
    d_normal = float(centre["normal"] @ axis)
    style_intensity = {
        "aggressive": valid["D"],
        "conservative": -valid["D"],
        "normal": -(valid["D"] - d_normal).abs(),
    }
    valid["I"] = [float(style_intensity[st].loc[i]) for i, st in zip(valid.index, valid["style"], strict=True)]
    valid["level"] = ""
    counts = {s.value: int((valid["style"] == s.value).sum()) for s in STYLE_ORDER}
    if min(counts.values()) < 3:
        raise DatasetError(f"A style has fewer than 3 samples, so it cannot give 3 levels: {counts}.")

    t_lc = {s.value: valid.loc[valid["style"] == s.value, "T_lc"].to_numpy() for s in STYLE_ORDER}
    pairs = [("aggressive", "normal"), ("normal", "conservative"), ("aggressive", "conservative")]
    p_values = {f"{a}-{b}": float(stats.ttest_ind(t_lc[a], t_lc[b], equal_var=True).pvalue) for a, b in pairs}

    picks = _directional(valid) if intensity == "directional" else _paper(valid)
    rows: dict[tuple[Style, Level], StyleParams] = {}
    kpis: dict[tuple[Style, Level], dict[str, float]] = {}
    for (style, level), idx in picks.items():
        rec: Any = valid.loc[idx]
        valid.loc[idx, "level"] = level.value
        rows[(style, level)] = StyleParams(**{n: float(rec[n]) for n in PARAM_NAMES})
        kpis[(style, level)] = {k: float(rec[k]) for k in KPI_NAMES} | {
            "S": float(rec["S"]),
            "D": float(rec["D"]),
            "sample_id": float(rec["id"]),
        }
    rule = (
        "L3 = strongest (directional intensity along the style's axis; ladder ordered in T_lc, max|a_y|, E_ay)"
        if intensity == "directional"
        else "L3 = strongest (highest S_i within the style, the paper's rule)"
    )
    table = StyleTable(rows, name="derived", kpis=kpis, level_rule=rule)
    centers = {name_of[int(c)]: [float(v) for v in km.cluster_centers_[c]] for c in range(3)}
    dial = fit_dial(valid, source="sweep")
    return StyleAnalysis(valid, counts, p_values, table, centers, float(km.inertia_), dial)


Pick = dict[tuple[Style, Level], Any]


def _targets(members: pd.DataFrame, column: str) -> list[float]:
    vals = members[column].to_numpy()
    return [float(np.quantile(vals, q)) for q in LEVEL_QUANTILES]


def _paper(valid: pd.DataFrame) -> Pick:
    """The samples nearest to the 20/50/80 % quantiles of S_i within each style."""
    out: Pick = {}
    for style in STYLE_ORDER:
        members = valid[valid["style"] == style.value]
        chosen: list[Any] = []
        for target in _targets(members, "S"):
            cand = members.loc[~members.index.isin(chosen)]
            chosen.append((cand["S"] - target).abs().idxmin())
        s_of: dict[Any, float] = members["S"].to_dict()
        chosen.sort(key=lambda i: s_of[i])
        out.update({(style, level): idx for level, idx in zip(Level, chosen, strict=True)})
    return out


def _directional(valid: pd.DataFrame) -> Pick:
    """Walk the ladder from the least to the most dynamic row; each row is the sample nearest its
    intensity target among those more dynamic than the row before in every LADDER_KPI."""
    steps: list[tuple[Style, Level, str, float]] = []  # (style, level, column, target) in ladder order
    con = valid[valid["style"] == "conservative"]
    for level, target in zip(reversed(Level), reversed(_targets(con, "I")), strict=True):
        steps.append((Style.CONSERVATIVE, level, "I", target))
    nor = valid[valid["style"] == "normal"]
    nor_targets = _targets(nor, "I")  # L1, L2, L3 intensity targets
    # placed along D: each normal level's typical D (the least dynamic first)
    nor_d = []
    for level, target in zip(Level, nor_targets, strict=True):
        near = (nor["I"] - target).abs().nsmallest(max(len(nor) // 10, 1)).index
        nor_d.append((float(nor.loc[near, "D"].mean()), level, target))
    for _, level, target in sorted(nor_d, key=lambda x: x[0]):
        steps.append((Style.NORMAL, level, "I", target))
    agg = valid[valid["style"] == "aggressive"]
    for level, target in zip(Level, _targets(agg, "I"), strict=True):
        steps.append((Style.AGGRESSIVE, level, "I", target))
    out: Pick = {}
    prev: Any = None
    for style, level, column, target in steps:
        cand = valid[valid["style"] == style.value]
        if prev is not None:
            more = (
                (cand["T_lc"] < prev["T_lc"])
                & (cand["max_abs_ay"] > prev["max_abs_ay"])
                & (cand["E_ay"] > prev["E_ay"])
            )
            cand = cand[more]
        if cand.empty:
            raise DatasetError(
                f"No {style.value} sample is more dynamic than the row before {style.value} {level.value} in "
                f"all of {', '.join(LADDER_KPIS)}; use intensity='paper' or a larger sweep."
            )
        idx = (cand[column] - target).abs().idxmin()
        out[(style, level)] = idx
        prev = valid.loc[idx]  # type: ignore[call-overload]
    return out
