"""The parameter sets and one open-loop plan: ``presets`` (a style table, or the intensity dial's
curve), ``plan`` (one lane change of a preset) and the README's ``demo``."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from lcpersona.app.outcome import Outcome, names

if TYPE_CHECKING:
    from lcpersona.params import StyleTable
    from lcpersona.planning.lane_change import PlannedLaneChange

__all__ = ["CurveRequest", "demo", "format_plan", "format_table", "intensity_curve", "plan", "presets"]


def format_table(table: StyleTable) -> str:
    """The style table as aligned text (style, level, the 12 parameters)."""
    from lcpersona.params import PARAM_NAMES

    head = ["style", "level", *PARAM_NAMES]
    rows = [[k[0].value, k[1].value, *(f"{table[k].to_dict()[n]:g}" for n in PARAM_NAMES)] for k in table]
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in [head, *rows]]
    return "\n".join(lines)


def presets(table: str | None = None) -> Outcome:
    """A style table (the paper's 9 presets by default): ``data`` its JSON, ``text`` aligned rows."""
    from lcpersona.params import PAPER_TABLE, StyleTable

    t = StyleTable.load(table) if table else PAPER_TABLE
    return Outcome(json.loads(t.to_json()), [format_table(t)])


@dataclass(frozen=True)
class CurveRequest:
    """The intensity dial's curve: ``dial`` derived or a file, ``styles`` (comma-separated or a
    list; None: all), ``out`` a folder for intensity_curve.csv and .png."""

    dial: str = "derived"
    styles: str | Sequence[str] | None = None
    out: str | None = None


def intensity_curve(req: CurveRequest) -> Outcome:
    """The 12 parameters of each style against X = 0, 0.1, ..., 1."""
    import pandas as pd

    from lcpersona.files import atomic_write_text, prepare_output_dir
    from lcpersona.intensity import CURVE_POINTS, IntensityDial, plot_curve
    from lcpersona.params import PARAM_NAMES, Style

    d = IntensityDial.load(req.dial)
    chosen = names(req.styles, Style.parse, tuple(Style))
    records = [{"style": st.value, **rec} for st in chosen for rec in d.curve(st, CURVE_POINTS)]
    out_dir = prepare_output_dir(req.out, what="output folder") if req.out else None
    if out_dir is not None:
        atomic_write_text(out_dir / "intensity_curve.csv", pd.DataFrame(records).to_csv(index=False))
        plot_curve(d, out_dir / "intensity_curve.png", styles=chosen)
    lines: list[str] = []
    for st in chosen:
        lines.append(f"{st.value} (dial {d.source}, {d.n_samples[st]} samples; L1 = 0.2, L2 = 0.5, L3 = 0.8)")
        lines.append("    X  " + " ".join(f"{n:>9}" for n in PARAM_NAMES))
        lines += [
            f"  {rec['intensity']:.1f}  " + " ".join(f"{rec[n]:>9.4g}" for n in PARAM_NAMES)
            for rec in records
            if rec["style"] == st.value
        ]
    if out_dir is not None:
        lines.append(f"curve written to {out_dir}/ (intensity_curve.csv, intensity_curve.png)")
    return Outcome({"dial": d.source, "curve": records, "out": str(out_dir) if out_dir else None}, lines)


def format_plan(res: PlannedLaneChange) -> str:
    """One planned lane change as text: the speed profile every 1 s, the path every 40 m."""
    lines = [
        f"Planned lane change: {res.style.value} {res.level.value}  "
        f"(speed QP {res.speed_status} in {res.speed_ms:.2f} ms, path QP {res.path_status} in {res.path_ms:.2f} ms)",
        "  speed profile   t [s]:  " + "  ".join(f"{t:5.1f}" for t in res.t[::10]),
        "                  v [m/s]:" + "  ".join(f"{v:5.1f}" for v in res.v[::10]),
        "                a [m/s2]: " + "  ".join(f"{a:5.2f}" for a in res.a[::10]),
        "  path            s [m]:  " + "  ".join(f"{s:5.0f}" for s in res.s[::40]),
        "                  l [m]:  " + "  ".join(f"{v:5.2f}" for v in res.l[::40]),
        f"  reaches the target-lane centre (|l| < 0.1 m) after {res.station_within(0.1):.1f} m",
    ]
    return "\n".join(lines)


def plan(style: str = "normal", level: str = "L2", speed: float = 35.0) -> Outcome:
    """Plan one lane change (speed QP + path QP) for a preset of the paper's table."""
    from lcpersona.params import PAPER_TABLE, Level, Style
    from lcpersona.planning.lane_change import plan_lane_change

    st, lv = Style.parse(style), Level.parse(level)
    res = plan_lane_change(PAPER_TABLE[(st, lv)], style=st, level=lv, speed=speed)
    summary: dict[str, Any] = {
        "style": st.value,
        "level": lv.value,
        "speed_status": res.speed_status,
        "path_status": res.path_status,
        "v_end": round(float(res.v[-1]), 3),
        "a_min": round(float(res.a.min()), 3),
        "station_within_0.1m": round(res.station_within(0.1), 2),
        "speed_ms": round(res.speed_ms, 3),
        "path_ms": round(res.path_ms, 3),
    }
    return Outcome(summary, [format_plan(res)])


def demo(out: str = "demo-out") -> Outcome:
    """The README demo: the paper's presets, one planned lane change per style, and a command driven
    end to end by the embedded interpreter (its files in ``out``)."""
    from lcpersona.app.drive import DriveRequest, drive
    from lcpersona.files import prepare_output_dir
    from lcpersona.params import PAPER_TABLE, Level, Style
    from lcpersona.planning.lane_change import plan_lane_change

    prepare_output_dir(out, what="output folder")  # before anything is done
    lines = ["The paper's parameter presets (Table 'Representative Parameter Mapping'):", format_table(PAPER_TABLE), ""]
    for st in Style:
        lines += [format_plan(plan_lane_change(PAPER_TABLE[(st, Level.L2)], style=st, level=Level.L2)), ""]
    lines.append("A command in, a lane change out (lcpersona drive --command ..., embedded interpreter):")
    report = drive(DriveRequest(command="I'm late for my flight", out=out))
    return Outcome({"drive": report.data}, lines + report.text)
