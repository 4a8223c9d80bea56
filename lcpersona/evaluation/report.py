"""The evaluation's outputs: the paper's 9-row KPI table, its rank agreement with the paper, the
KPI-distribution figure per style, the route map, and the files of ``lcpersona evaluate --out``."""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lcpersona.evaluation.table import Evaluation
from lcpersona.files import atomic_path, atomic_write_text, prepare_output_dir, save_figure
from lcpersona.params import Style

__all__ = ["PAPER_KPIS", "agreement", "summary", "summary_table", "table_markdown", "write_outputs"]

#: The paper's system-level table (A2 motorway, CarMaker traffic): (T_LC [s], max|a_y| [m/s^2], mean E_ay).
PAPER_KPIS: dict[tuple[str, str], tuple[float, float, float]] = {
    ("aggressive", "L1"): (2.4790, 3.5362, 17.6299),
    ("aggressive", "L2"): (3.3800, 3.3918, 16.4673),
    ("aggressive", "L3"): (3.7150, 3.3688, 14.1935),
    ("normal", "L1"): (3.7675, 3.1043, 12.0857),
    ("normal", "L2"): (4.2017, 2.9980, 10.4531),
    ("normal", "L3"): (4.4467, 2.9901, 9.2197),
    ("conservative", "L1"): (5.1692, 2.8463, 7.6423),
    ("conservative", "L2"): (5.5450, 2.6409, 4.1332),
    ("conservative", "L3"): (6.1725, 2.0355, 2.4949),
}
KPIS = ("T_lc", "max_abs_ay", "E_ay")
#: The same with the lane change's own lateral acceleration (the road curve's v^2 kappa removed),
#: compared with the paper's max|a_y| and E_ay columns.
OWN_KPIS = {"max_abs_ay_lc": "max_abs_ay", "E_ay_lc": "E_ay"}
#: The direction in which each KPI grows from aggressive to conservative in the paper.
PAPER_DIRECTION = {"T_lc": +1, "max_abs_ay": -1, "E_ay": -1}
DIST_KPIS = (("T_lc", "T_LC [s]"), ("max_abs_ay", "max |a_y| [m/s²]"), ("max_abs_dsw", "max |δ_sw| [rad]"),
             ("max_abs_r", "max |r| [rad/s]"))  # fmt: skip
#: The safety monitor's per-run counts summed per row (lcpersona.safety.monitor).
SAFETY_COUNTS = ("offroad", "loss_of_control", "r79_violations", "follower_decel_over_3")
STYLE_COLORS = {"aggressive": "#d62728", "normal": "#1f77b4", "conservative": "#2ca02c"}


def _finite_min(x: pd.Series) -> float:
    v = x.to_numpy(dtype=float)
    v = v[np.isfinite(v)]
    return float(v.min()) if v.size else math.inf


def summary_table(ev: Evaluation) -> pd.DataFrame:
    """One row per (style, level) present: the number of lane changes and, over them, mean and
    standard deviation of T_lc, max|a_y| and E_ay, the smallest TTC and headway, and the largest
    follower deceleration; with the runs' collisions, mean speed and travel time."""
    rows: list[dict[str, Any]] = []
    for (style, level), runs in ev.runs.groupby(["style", "level"], sort=False):
        e = ev.events[(ev.events["style"] == style) & (ev.events["level"] == level)]
        row: dict[str, Any] = {"style": style, "level": level, "n_lane_changes": len(e), "n_runs": len(runs)}
        for k in (*KPIS, *OWN_KPIS):
            row[f"{k}_mean"] = float(e[k].mean()) if len(e) else math.nan
            row[f"{k}_std"] = float(e[k].std(ddof=1)) if len(e) > 1 else math.nan
        row["max_abs_ay_peak"] = float(e["max_abs_ay"].max()) if len(e) else math.nan
        row["min_ttc"] = _finite_min(e["min_ttc"]) if len(e) else math.inf
        row["min_thw"] = _finite_min(e["min_thw"]) if len(e) else math.inf
        row["max_follower_decel"] = float(e["follower_decel"].max()) if len(e) else 0.0
        row["collisions"] = int(runs["collisions"].sum())
        for flag in SAFETY_COUNTS:  # runs kept from before the safety monitor have none
            row[flag] = int(runs[flag].sum()) if flag in runs else 0
        row["mean_speed"] = float(runs["mean_speed"].mean())
        row["changes_per_km"] = (
            len(e) / (float(runs["distance"].sum()) / 1000.0) if runs["distance"].sum() > 0 else math.nan
        )
        row["travel_time"] = float(runs["travel_time"].mean())
        rows.append(row)
    return pd.DataFrame(rows)


def _spearman(a: list[float], b: list[float]) -> float:
    from scipy.stats import spearmanr

    if len(a) < 3 or any(not math.isfinite(x) for x in a):
        return math.nan
    return float(spearmanr(a, b).statistic)


def agreement(table: pd.DataFrame) -> dict[str, Any]:
    """How the table's orders agree with the paper's: Spearman rank correlation per KPI over the
    presets present, whether the style means are ordered like the paper's (aggressive -> normal ->
    conservative), and the within-style order of the levels (as ranks, against the paper's)."""
    keys = [(str(s), str(lv)) for s, lv in zip(table["style"], table["level"], strict=True)]
    out: dict[str, Any] = {"spearman": {}, "styles_ordered": {}, "within_style": {}}
    for k in (*KPIS, *OWN_KPIS):
        col = OWN_KPIS.get(k, k)  # the paper's column it is compared with
        ours = [float(v) for v in table[f"{k}_mean"]]
        paper = [PAPER_KPIS[key][KPIS.index(col)] for key in keys]
        out["spearman"][k] = _spearman(ours, paper)
        means = [table[table["style"] == s.value][f"{k}_mean"].mean() for s in Style]
        present = [m for m in means if math.isfinite(m)]
        d = PAPER_DIRECTION[col]
        out["styles_ordered"][k] = bool(
            len(present) >= 2 and all(d * (b - a) > 0 for a, b in itertools.pairwise(present))
        )
        within: dict[str, Any] = {}
        for s in Style:
            sub = table[table["style"] == s.value]
            if len(sub) < 2:
                continue
            vals = sub[f"{k}_mean"].to_numpy(dtype=float)
            ranks = [int(x) for x in np.argsort(np.argsort(vals)) + 1]
            paper_vals = [PAPER_KPIS[(s.value, lv)][KPIS.index(col)] for lv in sub["level"]]
            paper_ranks = [int(x) for x in np.argsort(np.argsort(paper_vals)) + 1]
            within[s.value] = {"levels": list(sub["level"]), "ranks": ranks, "paper_ranks": paper_ranks,
                               "same": ranks == paper_ranks}  # fmt: skip
        out["within_style"][k] = within
    return out


def summary(ev: Evaluation, table: pd.DataFrame | None = None) -> dict[str, Any]:
    """The ``--json`` object: rows, collisions, runs, agreement with the paper."""
    table = summary_table(ev) if table is None else table

    def num(x: Any) -> Any:
        x = float(x)
        return round(x, 4) if math.isfinite(x) else None

    rows = [
        {
            "style": r["style"],
            "level": r["level"],
            "n_lane_changes": int(r["n_lane_changes"]),
            "T_lc_mean": num(r["T_lc_mean"]),
            "T_lc_std": num(r["T_lc_std"]),
            "max_abs_ay": num(r["max_abs_ay_mean"]),
            "max_abs_ay_std": num(r["max_abs_ay_std"]),
            "max_abs_ay_peak": num(r["max_abs_ay_peak"]),
            "E_ay_mean": num(r["E_ay_mean"]),
            "E_ay_std": num(r["E_ay_std"]),
            "max_abs_ay_lc": num(r["max_abs_ay_lc_mean"]),
            "E_ay_lc_mean": num(r["E_ay_lc_mean"]),
            "min_ttc": num(r["min_ttc"]),
            "min_thw": num(r["min_thw"]),
            "max_follower_decel": num(r["max_follower_decel"]),
            "collisions": int(r["collisions"]),
            **{flag: int(r[flag]) for flag in SAFETY_COUNTS},
            "mean_speed": num(r["mean_speed"]),
            "changes_per_km": num(r["changes_per_km"]),
        }
        for r in table.to_dict("records")
    ]
    agree = agreement(table)
    agree["spearman"] = {k: num(v) for k, v in agree["spearman"].items()}
    runs = ev.runs
    return {
        "rows": rows,
        "collisions": int(runs["collisions"].sum()) if len(runs) else 0,
        **{flag: int(runs[flag].sum()) if len(runs) and flag in runs else 0 for flag in SAFETY_COUNTS},
        "sumo_collisions": int(runs["sumo_collisions"].sum()) if len(runs) else 0,
        "runs": len(runs),
        "pending": ev.pending,
        "lane_changes": len(ev.events),
        "route": {
            "net": str(ev.route.net_path),
            "edges": [ev.route.edges[0], ev.route.edges[-1]],
            "length_m": round(ev.route.length, 1),
        },
        "density": ev.config.demand.density,
        "traffic": traffic_summary(runs),
        "reference": reference_summary(ev.reference),
        "vehicle": ev.config.model.value,
        "agreement": agree,
        "wall_time_mean_s": num(runs["wall_time"].mean()) if len(runs) else None,
    }


#: What traffic_summary reports: means over the drives, then sums.
TRAFFIC_MEANS = ("density_at_start", "density_mean")
TRAFFIC_SUMS = ("vehicles_dropped", "teleports", "emergency_brakings", "yielded")


def traffic_summary(runs: pd.DataFrame) -> dict[str, Any]:
    """The traffic the drives had: the requested density, the realised one at the ego's start and
    over the drive (means over the drives), and the dropped vehicles, teleports, emergency
    brakings and drivers asked to let the ego in (sums); None for drives kept from before these
    were counted."""
    out: dict[str, Any] = {"density_requested": float(runs["density_requested"].iloc[0])
                           if len(runs) and "density_requested" in runs else None}  # fmt: skip
    for k in TRAFFIC_MEANS:
        out[k] = round(float(runs[k].mean()), 3) if len(runs) and k in runs else None
    for k in TRAFFIC_SUMS:
        out[k] = int(runs[k].sum()) if len(runs) and k in runs else None
    return out


def reference_summary(refs: pd.DataFrame) -> dict[str, Any] | None:
    """SUMO's own car on the same seeds: lane changes, distance, lane changes per km (None: not driven)."""
    if refs.empty:
        return None
    km = float(refs["distance"].sum()) / 1000.0
    return {
        "model": "SUMO LC2013 (IDM, speed factor 1)",
        "seeds": [int(s) for s in refs["seed"]],
        "lane_changes": int(refs["lane_changes"].sum()),
        "distance_km": round(km, 3),
        "changes_per_km": round(int(refs["lane_changes"].sum()) / km, 4) if km > 0 else None,
    }


def table_markdown(table: pd.DataFrame) -> str:
    """The table in the paper's layout: style, level, T_LC, max|a_y|, E_ay (mean ± sd), events; then
    min TTC, collisions and the lane change's own max|a_y| and E_ay (the road curve's share removed)."""
    lines = [
        "| Style | Level | T_LC [s] ↓ | max\\|a_y\\| [m/s²] ↑ | E_ay ↑ | lane changes | min TTC [s] | collisions "
        "| own max\\|a_y\\| | own E_ay | worst follower braking [m/s²] (R157: 3) | changes/km |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def ms(r: Mapping[Any, Any], k: str, digits: int) -> str:
        m, s = r[f"{k}_mean"], r[f"{k}_std"]
        if not math.isfinite(m):
            return "–"
        return f"{m:.{digits}f} ± {s:.{digits}f}" if math.isfinite(s) else f"{m:.{digits}f}"

    for r in table.to_dict("records"):
        ttc = f"{r['min_ttc']:.2f}" if math.isfinite(r["min_ttc"]) else "∞"
        lines.append(
            f"| {r['style'].capitalize()} | {r['level']} | {ms(r, 'T_lc', 3)} | {ms(r, 'max_abs_ay', 3)} | "
            f"{ms(r, 'E_ay', 2)} | {r['n_lane_changes']} | {ttc} | {r['collisions']} | "
            f"{ms(r, 'max_abs_ay_lc', 3)} | {ms(r, 'E_ay_lc', 2)} | {r['max_follower_decel']:.2f} | "
            f"{r['changes_per_km']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def distribution_figure(ev: Evaluation, path: Path) -> None:
    """Per style: the distributions (density histograms) of T_lc, max|a_y|, max|δ_sw| and max|r|
    over its lane-change events, like the paper's KPI-distribution figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(DIST_KPIS), figsize=(4.0 * len(DIST_KPIS), 3.2))
    e = ev.events
    for ax, (k, label) in zip(axes, DIST_KPIS, strict=True):
        vals = e[k].to_numpy(dtype=float)
        vals = vals[np.isfinite(vals)]
        if vals.size == 0:
            ax.set_xlabel(label)
            continue
        bins = np.linspace(vals.min(), vals.max() + 1e-9, 25)
        for s in Style:
            v = e.loc[e["style"] == s.value, k].to_numpy(dtype=float)
            if v.size:
                ax.hist(v, bins=bins, density=True, histtype="stepfilled", alpha=0.35, color=STYLE_COLORS[s.value],
                        label=f"{s.value} ({v.size})")  # fmt: skip
                ax.axvline(float(np.median(v)), color=STYLE_COLORS[s.value], lw=1.2)
        ax.set_xlabel(label)
        ax.set_yticks([])
    axes[0].set_ylabel("density")
    axes[0].legend(fontsize=8)
    fig.suptitle("Lane-change KPI distributions by driving style (lines: medians)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def route_map(ev: Evaluation, path: Path) -> None:
    """The network's lanes, one ego drive's path, and where every lane change started (by style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(12, 5.0))
    for shape in ev.route.lane_shapes:
        ax.plot(shape[:, 0], shape[:, 1], color="0.75", lw=0.6)
    if ev.paths:
        key = sorted(ev.paths)[0]
        p = ev.paths[key]
        ax.plot(p[:, 0], p[:, 1], color="k", lw=0.8, label=f"ego path ({key[0]} {key[1]}, seed {key[2]})")
    for s in Style:
        sub = ev.events[ev.events["style"] == s.value]
        if len(sub):
            left = sub["to_lane"] > sub["from_lane"]
            ax.scatter(sub.loc[left, "x"], sub.loc[left, "y"], s=14, marker="^", color=STYLE_COLORS[s.value],
                       label=f"{s.value}: change left")  # fmt: skip
            ax.scatter(sub.loc[~left, "x"], sub.loc[~left, "y"], s=14, marker="v", color=STYLE_COLORS[s.value],
                       alpha=0.6, label=f"{s.value}: change right")  # fmt: skip
    pts = np.concatenate(ev.route.lane_shapes)
    pad = 0.03 * float(np.ptp(pts[:, 0]))
    ax.set_xlim(float(pts[:, 0].min()) - pad, float(pts[:, 0].max()) + pad)
    ax.set_ylim(float(pts[:, 1].min()) - pad, float(pts[:, 1].max()) + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{ev.route.net_path.name}: {ev.route.length / 1000:.2f} km route, lane-change starts", fontsize=10)
    ax.legend(fontsize=7, ncol=3, loc="best")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def write_outputs(ev: Evaluation, out: str | Path) -> dict[str, Any]:
    """events.parquet, runs.parquet, table.csv, table.md, kpi_distributions.png, route_map.png,
    then summary.json (last: its presence means the rest is complete)."""
    d = prepare_output_dir(out, what="evaluation output folder")
    table = summary_table(ev)
    with atomic_path(d / "events.parquet") as tmp:
        ev.events.to_parquet(tmp, index=False)
    with atomic_path(d / "runs.parquet") as tmp:
        ev.runs.to_parquet(tmp, index=False)
    with atomic_path(d / "table.csv") as tmp:
        table.to_csv(tmp, index=False)
    atomic_write_text(d / "table.md", table_markdown(table))
    distribution_figure(ev, d / "kpi_distributions.png")
    route_map(ev, d / "route_map.png")
    result = summary(ev, table)
    atomic_write_text(d / "summary.json", json.dumps(result, indent=2) + "\n")
    return result
