"""From valid samples to styles and levels (paper "Clustering" and "Style-Intensity Ranking").

1. the 9 clustering features of each valid sample (per-run means of the lane-change KPIs);
2. z-score standardisation over all valid samples;
3. the paper's feature weights: every standardised column scaled by sqrt(weight), so squared
   Euclidean distances are the weighted sums the weights describe;
4. K-means, K = 3 (scikit-learn, seeded, ``n_init`` initialisations);
5. clusters named by their mean T_lc (shortest = aggressive, longest = conservative);
6. Student's t-tests (equal variances) on T_lc between the styles;
7. style intensity S_i = ||z_i|| (unweighted z over the 9 features, mean/std over all valid);
8. three representatives per style: the samples nearest to the 20th, 50th and 80th percentile of
   S_i within the style become L1, L2, L3 (so L1 < L2 < L3 in S_i, and each is a typical member
   of its intensity band rather than an outlier);
9. a :class:`StyleTable` (style, level, 12 parameters, their KPIs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from lcpersona.errors import DatasetError
from lcpersona.params import PARAM_NAMES, Level, Style, StyleParams, StyleTable
from lcpersona.sim.kpi import KPI_NAMES

__all__ = ["FEATURE_WEIGHTS", "LEVEL_QUANTILES", "StyleAnalysis", "analyse"]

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
    """

    samples: pd.DataFrame
    counts: dict[str, int]
    p_values: dict[str, float]
    table: StyleTable
    centers: dict[str, list[float]]
    inertia: float


def analyse(frame: pd.DataFrame, *, random_state: int = 0, n_init: int = 20) -> StyleAnalysis:
    """Cluster the valid samples of a sweep (``frame``: rows as stored by the sweep)."""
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
    valid["level"] = ""
    counts = {s.value: int((valid["style"] == s.value).sum()) for s in STYLE_ORDER}
    if min(counts.values()) < 3:
        raise DatasetError(f"A style has fewer than 3 samples, so it cannot give 3 levels: {counts}.")

    t_lc = {s.value: valid.loc[valid["style"] == s.value, "T_lc"].to_numpy() for s in STYLE_ORDER}
    pairs = [("aggressive", "normal"), ("normal", "conservative"), ("aggressive", "conservative")]
    p_values = {f"{a}-{b}": float(stats.ttest_ind(t_lc[a], t_lc[b], equal_var=True).pvalue) for a, b in pairs}

    rows: dict[tuple[Style, Level], StyleParams] = {}
    kpis: dict[tuple[Style, Level], dict[str, float]] = {}
    for style in STYLE_ORDER:
        members = valid[valid["style"] == style.value].sort_values("S", kind="stable")
        s_vals = members["S"].to_numpy()
        chosen: list[Any] = []
        for q in LEVEL_QUANTILES:
            target = float(np.quantile(s_vals, q))
            cand = members.loc[~members.index.isin(chosen)]
            chosen.append((cand["S"] - target).abs().idxmin())
        s_of = members["S"].to_dict()
        chosen.sort(key=lambda i: float(s_of[i]))
        for level, idx in zip(Level, chosen, strict=True):
            rec = valid.loc[idx]
            valid.loc[idx, "level"] = level.value
            rows[(style, level)] = StyleParams(**{n: float(rec[n]) for n in PARAM_NAMES})
            kpis[(style, level)] = {k: float(rec[k]) for k in KPI_NAMES} | {
                "S": float(rec["S"]),
                "sample_id": float(rec["id"]),
            }
    table = StyleTable(rows, name="derived", kpis=kpis, level_rule="L3 = strongest (highest S_i within the style)")
    centers = {name_of[int(c)]: [float(v) for v in km.cluster_centers_[c]] for c in range(3)}
    return StyleAnalysis(valid, counts, p_values, table, centers, float(km.inertia_))
