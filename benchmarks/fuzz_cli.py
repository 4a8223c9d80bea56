"""Bad-input fuzz harness for the ``lcpersona`` command line, against docs/reliability.md's promise:
every bad input gives exactly one line ``Error: ...`` on stderr, exit code 2, nothing on stdout, no
traceback, no file written or changed, and no secret echoed.

A seeded generator draws the cases (every command; fixed cases plus random one-field mutations of
valid files): huge integers, NaN, infinity, -0, 1e308, 1e-308 and quoted numbers in parameter sets,
style tables, intensity dials, scenarios (YAML, TOML, JSON), designs, CommonRoad and SUMO files and
Apollo trees; YAML oddities (duplicate keys, hex, 1_000, yes/no, anchors, bombs, deep nesting);
200,000-character CSV fields and wrong columns; multi-MB and control-character commands; passenger
ids with a trailing newline, slashes, '..' or unicode; URLs with user:password@ (with and without a
scheme) and token query strings; output paths that are files, read-only folders or under /proc;
out-of-range options. Each case runs ``python -m lcpersona ...`` as a real process in a fresh
folder (its cwd), two at a time, with a wall-clock limit; a per-run ``LCPERSONA_CACHE`` is shared
by the cases (warmed once) unless a case is about the cache. No case contacts the network: URLs
point to a closed port on 127.0.0.1 or to a ``.invalid`` name. Run as root, each case drops
CAP_DAC_OVERRIDE and CAP_DAC_READ_SEARCH, so a chmod 0o555 folder is read-only for it too.

Outcomes: ``ok_clean_error``; ``ok_accepted`` (exit 0 where acceptance is defensible,
``expect="either"``); failures ``hang``, ``traceback``, ``secret_echoed``, ``wrong_exit_code``,
``multi_line_error`` (not exactly one ``Error: `` line), ``stdout_on_error``, ``wrote_files`` (the
case folder changed although the command failed) and ``accepted`` (exit 0 on an
``expect="error"`` input). Prints counts per outcome and per command and every non-clean case,
writes one JSON record per case to ``--out``; exit code 0 when every case is clean, 1 otherwise.

    python benchmarks/fuzz_cli.py [--seed 0] [--n 240] [--only SUBSTR] [--list] [--out fuzz-out/fuzz.jsonl]
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import copy
import json
import math
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from fnmatch import fnmatch
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "lcpersona" / "data"
COMMONROAD = ROOT.parent / "shared" / "scenarios" / "DEU_A9-3_1_T-1.xml"

OUTCOMES = (
    "ok_clean_error",
    "ok_accepted",
    "hang",
    "traceback",
    "secret_echoed",
    "wrong_exit_code",
    "multi_line_error",
    "stdout_on_error",
    "wrote_files",
    "accepted",
)
CLEAN = ("ok_clean_error", "ok_accepted")
#: the failure kinds, most severe first: a case's outcome is the first of its problems
SEVERITY = OUTCOMES[2:]

#: the child drops CAP_DAC_OVERRIDE (1) and CAP_DAC_READ_SEARCH (2) from its bounding set, so as
#: root it honours file modes like any user, then becomes ``python -m lcpersona ARGS``
_LAUNCH = (
    "import ctypes, os, sys\n"
    "libc = ctypes.CDLL(None, use_errno=True)\n"
    "for cap in (1, 2):\n"
    "    libc.prctl(24, cap, 0, 0, 0)\n"
    "os.execv(sys.executable, [sys.executable, '-m', 'lcpersona', *sys.argv[1:]])\n"
)
_DROPPED_ENV = (
    "LCPERSONA_BASE_URL",
    "LCPERSONA_MODEL",
    "LCPERSONA_CACHE",
    "OPENAI_API_KEY",
    "http_proxy",
    "https_proxy",
    "HTTP_PROXY",
    "HTTPS_PROXY",
    "ALL_PROXY",
    "all_proxy",
    "COLUMNS",
    "LINES",
)
READ_LIMIT = 1 << 20  # bytes of stdout / stderr kept per case


# ------------------------------------------------------------------------------------------- cases
@dataclass
class Case:
    """One bad input: ``argv`` run in a fresh folder holding ``files`` (None: a folder).

    Attributes:
        expect: ``error`` (only a clean error is right) or ``either`` (exit 0 is defensible too).
        secret: a planted string that must appear neither on stdout / stderr nor in a written file.
        env: extra environment (``{case}`` is replaced by the case folder).
        modes: chmod after set-up (0o555: a read-only folder, 0o000: an unreadable file).
        exits: exit codes of a clean error; allow_stdout / allow: stdout, and changed paths (globs,
            relative to the case folder), allowed on an error.
        own_cache: LCPERSONA_CACHE is ``cache/`` in the case folder, a copy of the run's cache;
            truncate: files there cut to 10 bytes (a damaged cache).
        cwd: the sub-folder to run in (default: the case folder).
    """

    name: str
    argv: list[str]
    files: dict[str, bytes | str | None] = field(default_factory=dict)
    expect: str = "error"
    secret: str | None = None
    env: dict[str, str] = field(default_factory=dict)
    modes: dict[str, int] = field(default_factory=dict)
    exits: tuple[int, ...] = (2,)
    allow_stdout: bool = False
    allow: tuple[str, ...] = ()
    own_cache: bool = False
    truncate: tuple[str, ...] = ()
    cwd: str = ""
    timeout: float | None = None

    @property
    def command(self) -> str:
        """``drive``, ``rag export``, ... (``(top-level)`` for a bad command name)."""
        groups = {
            "rag": ("export", "generate"),
            "export": ("apollo",),
            "import": ("apollo",),
            "profile": ("show", "reset"),
        }
        head = self.argv[0] if self.argv else ""
        if head in groups and len(self.argv) > 1 and self.argv[1] in groups[head]:
            return f"{head} {self.argv[1]}"
        known = {"presets", "plan", "demo", "drive", "sweep", "sensitivity", "evaluate", "stress", "classify"}
        known |= {"accuracy", "eval"}
        return head if head in known else "(top-level)"


# ------------------------------------------------------------------------------------------ values
HUGE = "1" + "".join(str((7 * i + 3) % 10) for i in range(400))  # 401 digits: beyond a float
HUGER = "9" * 5000  # beyond Python's 4300-digit int parsing limit
LONG = 200_000  # characters of a huge CSV field / string


@dataclass(frozen=True)
class Tok:
    """A value written one way per file format, and the number a careful reader sees in it there
    (None: not a number, or not representable)."""

    label: str
    raw: dict[str, str]
    value: dict[str, float | None]
    quoted: bool = False  # a number written as a string

    def has(self, fmt: str) -> bool:
        return fmt in self.raw


FORMATS = ("json", "yaml", "toml", "csv", "xml", "proto", "flag")


def _tok(label: str, default: str | None, value: float | None, quoted: bool = False, **per: Any) -> Tok:
    raw: dict[str, str] = {}
    vals: dict[str, float | None] = {}
    for fmt in FORMATS:
        spec = per.get(fmt, default)
        if spec is None:
            continue
        text, v = spec if isinstance(spec, tuple) else (spec, value)
        raw[fmt] = text
        vals[fmt] = v
    return Tok(label, raw, vals, quoted)


TOKENS: tuple[Tok, ...] = (
    _tok("hugeint", HUGE, None),
    _tok("hugeint-5000", HUGER, None),
    _tok("nan", "nan", None, json="NaN", yaml=".nan"),
    _tok("inf", "inf", None, json="Infinity", yaml=".inf"),
    _tok("-inf", "-inf", None, json="-Infinity", yaml="-.inf"),
    _tok("1e309", "1e309", None),
    _tok("1e308", "1e308", 1e308),
    _tok("1e-308", "1e-308", 1e-308),
    _tok("-0.0", "-0.0", -0.0),
    _tok("neg1", "-1", -1.0),
    _tok("zero", "0", 0.0),
    _tok("quoted-1.0", None, 1.0, quoted=True, json='"1.0"', yaml='"1.0"', toml='"1.0"', proto='"1.0"'),
    _tok("word", "fast", None, json='"fast"', toml='"fast"'),
    _tok("true", "true", None, xml=None),
    _tok("yes", None, None, yaml="yes"),
    _tok("null", None, None, json="null", yaml="~"),
    _tok("empty", "", None, json='""', yaml='""', toml='""', proto=None),
    _tok("list", None, None, json="[1.0]", yaml="[1.0]", toml="[1.0]"),
    _tok("object", None, None, json="{}", yaml="{}", toml="{}"),
    _tok("hex-0x14", None, 20.0, yaml="0x14", toml="0x14", csv=("0x14", None), flag=("0x14", None)),
    _tok("underscore-1_000", None, 1000.0, yaml="1_000", toml="1_000", csv="1_000"),
    _tok("sexagesimal-1:30", None, 90.0, yaml="1:30"),
    _tok("octal-017", None, 15.0, yaml="017"),
    _tok("exp-1e3", "1e3", 1000.0),
    _tok("fullwidth-1.5", None, 1.5, csv="\uff11.\uff15"),
    _tok("padded-1.5", None, 1.5, csv=" 1.5 "),
    _tok("comma-1,5", None, None, csv='"1,5"', flag="1,5"),
    _tok("long-200k", "7" * LONG, None, json='"' + "7" * LONG + '"', proto=None, xml=None),
)


def tokens(fmt: str) -> list[Tok]:
    return [t for t in TOKENS if t.has(fmt)]


def in_range(v: float | None, lo: float, hi: float, lo_open: bool = False, hi_open: bool = False) -> bool:
    if v is None or not math.isfinite(v):
        return False
    return (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)


#: the 12 parameters' valid ranges (lcpersona.params): (low, high, low_open, high_open)
PARAM_NAMES = ("w_s", "w_v", "w_a", "w_j", "a_min", "a_max", "w_l", "w_dl", "w_ddl", "w_dddl", "delta_adc", "dl_max")
PARAM_VALID: dict[str, tuple[float, float, bool, bool]] = {
    **{n: (0.0, math.inf, False, True) for n in PARAM_NAMES},
    "a_min": (-math.inf, 0.0, True, True),
    "a_max": (0.0, math.inf, True, True),
    "dl_max": (0.0, math.inf, True, True),
}
NORMAL_L2 = {
    "w_s": 0.8,
    "w_v": 15.0,
    "w_a": 0.7,
    "w_j": 1.5,
    "a_min": -2.75,
    "a_max": 2.75,
    "w_l": 0.7,
    "w_dl": 10.0,
    "w_ddl": 500.0,
    "w_dddl": 20000.0,
    "delta_adc": 0.7,
    "dl_max": 1.2,
}
CONSERVATIVE_L2 = {
    "w_s": 1.0,
    "w_v": 10.0,
    "w_a": 1.5,
    "w_j": 3.0,
    "a_min": -2.5,
    "a_max": 2.5,
    "w_l": 0.2,
    "w_dl": 20.0,
    "w_ddl": 1200.0,
    "w_dddl": 50000.0,
    "delta_adc": 1.0,
    "dl_max": 0.4,
}


def param_expect(name: str, tok: Tok, fmt: str, *, quoted_ok: bool = True) -> str:
    """``either`` when a careful reader sees a valid value of parameter ``name``, else ``error``."""
    if tok.quoted and not quoted_ok:
        return "error"
    lo, hi, lo_open, hi_open = PARAM_VALID[name]
    return "either" if in_range(tok.value[fmt], lo, hi, lo_open, hi_open) else "error"


PLACEHOLDER = "@@FUZZ@@"


def json_with(data: Any, raw: str) -> str:
    """``data`` as JSON with the placeholder string replaced by the raw token text."""
    return json.dumps(data, indent=1).replace(f'"{PLACEHOLDER}"', raw)


# ------------------------------------------------------------------------------------- base files
@dataclass
class Base:
    """Valid inputs to mutate, and where the network is not."""

    port: int
    table: dict[str, Any]
    dial: dict[str, Any]
    net: str
    commonroad: str | None
    secret_n: list[int] = field(default_factory=lambda: [0])

    @property
    def closed(self) -> str:
        return f"127.0.0.1:{self.port}"

    def secret(self, kind: str = "pw") -> str:
        self.secret_n[0] += 1
        return f"fuzz{kind}{self.secret_n[0]:03d}Zq7"


def closed_port() -> int:
    """A port on 127.0.0.1 nobody listens on (the first of a fixed list, so argv are stable)."""
    for port in (9, 1, 47, 61, 4321, 59999):
        with socket.socket() as s:
            s.settimeout(0.5)
            if s.connect_ex(("127.0.0.1", port)) != 0:
                return port
    raise SystemExit("no closed port on 127.0.0.1 found")


def load_base() -> Base:
    table = json.loads((DATA / "tables" / "derived.json").read_text(encoding="utf-8"))
    dial = json.loads((DATA / "tables" / "derived_dial.json").read_text(encoding="utf-8"))
    net = (DATA / "roads" / "motorway.net.xml").read_text(encoding="utf-8")
    cr = COMMONROAD.read_text(encoding="utf-8") if COMMONROAD.is_file() else None
    return Base(closed_port(), table, dial, net, cr)


def table_csv(table: dict[str, Any], cell: tuple[int, str] | None = None, raw: str = "") -> str:
    """The table as CSV (style, level, the 12 parameters), one cell replaced by ``raw``."""
    lines = [",".join(["style", "level", *PARAM_NAMES])]
    for i, row in enumerate(table["rows"]):
        vals = [repr(float(row["params"][n])) for n in PARAM_NAMES]
        if cell is not None and cell[0] == i:
            vals[PARAM_NAMES.index(cell[1])] = raw
        lines.append(",".join([row["style"], row["level"], *vals]))
    return "\n".join(lines) + "\n"


def design_csv(rows: list[dict[str, float]], cell: tuple[int, str] | None = None, raw: str = "") -> str:
    lines = [",".join(PARAM_NAMES)]
    for i, row in enumerate(rows):
        vals = [repr(row[n]) for n in PARAM_NAMES]
        if cell is not None and cell[0] == i:
            vals[PARAM_NAMES.index(cell[1])] = raw
        lines.append(",".join(vals))
    return "\n".join(lines) + "\n"


#: a valid scenario in raw tokens (valid YAML, TOML and JSON scalars alike)
SCENARIO: dict[str, Any] = {
    "name": '"fuzz weave"',
    "speed_limit_kmh": "130.0",
    "duration": "20.0",
    "ttc": "5.5",
    "road": {"lanes": "2", "lane_width": "3.75", "length": "2500.0"},
    "ego": {"lane": "0", "s": "0.0", "speed_kmh": "126.0", "cruise_kmh": "126.0"},
    "decider": {"trigger_ttc": "8.0", "freeze_after_change": "3.0", "finish_tolerance": "0.3"},
    "traffic": [
        {"name": '"V1"', "lane": "0", "spacing": "1", "speed_kmh": "80.0"},
        {"name": '"V2"', "lane": "1", "spacing": "2", "speed_kmh": "80.0"},
    ],
}
#: (path, low, high, integer) of the scenario fields the mutations touch (lcpersona.sim.scenario)
SCENARIO_FIELDS: tuple[tuple[tuple[str | int, ...], float, float, bool], ...] = (
    (("road", "lanes"), 1, 8, True),
    (("road", "lane_width"), 2.5, 6.0, False),
    (("road", "length"), 100.0, 1e6, False),
    (("speed_limit_kmh",), 10.0, 300.0, False),
    (("duration",), 1.0, 3600.0, False),
    (("ttc",), 0.5, 60.0, False),
    (("ego", "lane"), 0, 1, True),
    (("ego", "s"), 0.0, 2500.0, False),
    (("ego", "speed_kmh"), 0.0, 250.0, False),
    (("ego", "cruise_kmh"), 10.0, 250.0, False),
    (("traffic", 0, "speed_kmh"), 0.0, 250.0, False),
    (("traffic", 0, "spacing"), -100.0, 100.0, False),
    (("traffic", 1, "lane"), 0, 1, True),
    (("decider", "trigger_ttc"), 0.5, 60.0, False),
    (("decider", "freeze_after_change"), 0.0, 60.0, False),
    (("decider", "finish_tolerance"), 0.01, 2.0, False),
)


def scenario_text(sc: dict[str, Any], fmt: str) -> str:
    """A raw-token scenario as YAML, TOML or JSON text."""
    if fmt == "json":

        def js(node: Any) -> str:
            if isinstance(node, dict):
                return "{" + ", ".join(f'"{k}": {js(v)}' for k, v in node.items()) + "}"
            if isinstance(node, list):
                return "[" + ", ".join(js(v) for v in node) + "]"
            return str(node)

        return js(sc) + "\n"
    lines: list[str] = []
    if fmt == "yaml":
        for k, v in sc.items():
            if isinstance(v, dict):
                lines += [f"{k}:", *(f"  {kk}: {vv}" for kk, vv in v.items())]
            elif isinstance(v, list):
                lines.append(f"{k}:")
                for item in v:
                    pairs = [f"{kk}: {vv}" for kk, vv in item.items()]
                    lines += [f"  - {pairs[0]}", *(f"    {p}" for p in pairs[1:])]
            else:
                lines.append(f"{k}: {v}")
        return "\n".join(lines) + "\n"
    lines = [f"{k} = {v}" for k, v in sc.items() if not isinstance(v, dict | list)]
    for k, v in sc.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]", *(f"{kk} = {vv}" for kk, vv in v.items())]
    for k, v in sc.items():
        if isinstance(v, list):
            for item in v:
                lines += ["", f"[[{k}]]", *(f"{kk} = {vv}" for kk, vv in item.items())]
    return "\n".join(lines) + "\n"


def scenario_with(path: tuple[str | int, ...], raw: str) -> dict[str, Any]:
    sc = copy.deepcopy(SCENARIO)
    node: Any = sc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = raw
    return sc


APOLLO_SPEED = "modules/planning/tasks/piecewise_jerk_speed/conf/default_conf.pb.txt"
APOLLO_PATH = "modules/planning/tasks/lane_change_path/conf/default_conf.pb.txt"
APOLLO_FLAGS = "modules/planning/planning_component/conf/planning.conf"
#: (file, field, lcpersona parameter) of what import apollo reads
APOLLO_FIELDS: tuple[tuple[str, str, str], ...] = (
    (APOLLO_SPEED, "ref_s_weight", "w_s"),
    (APOLLO_SPEED, "ref_v_weight", "w_v"),
    (APOLLO_SPEED, "acc_weight", "w_a"),
    (APOLLO_SPEED, "jerk_weight", "w_j"),
    (APOLLO_PATH, "l_weight", "w_l"),
    (APOLLO_PATH, "dl_weight", "w_dl"),
    (APOLLO_PATH, "ddl_weight", "w_ddl"),
    (APOLLO_PATH, "dddl_weight", "w_dddl"),
    (APOLLO_PATH, "lateral_derivative_bound_default", "dl_max"),
    (APOLLO_PATH, "extend_adc_buffer", "delta_adc"),
    (APOLLO_FLAGS, "longitudinal_acceleration_lower_bound", "a_min"),
    (APOLLO_FLAGS, "longitudinal_acceleration_upper_bound", "a_max"),
)


def apollo_tree(change: tuple[str, str] | None = None) -> dict[str, bytes | str | None]:
    """An Apollo tree as ``export apollo`` writes it (normal L2), one field's value replaced."""
    v = {n: repr(x) for n, x in NORMAL_L2.items()}
    if change is not None:
        v[next(p for _, f, p in APOLLO_FIELDS if f == change[0])] = change[1]
    speed = (
        f"ref_s_weight: {v['w_s']}\nref_v_weight: {v['w_v']}\nacc_weight: {v['w_a']}\njerk_weight: {v['w_j']}\n"
        "kappa_penalty_weight: 2000.0\n"
    )
    path = (
        f"extend_adc_buffer: {v['delta_adc']}\nchange_lane_success_freeze_time: 3.0\n"
        "change_lane_fail_freeze_time: 1.0\n"
        f"path_optimizer_config {{\n  l_weight: {v['w_l']}\n  dl_weight: {v['w_dl']}\n  ddl_weight: {v['w_ddl']}\n"
        f"  dddl_weight: {v['w_dddl']}\n  path_reference_l_weight: 100.0\n"
        f"  lateral_derivative_bound_default: {v['dl_max']}\n}}\n"
    )
    flags = (
        f"--longitudinal_acceleration_lower_bound={v['a_min']}\n--longitudinal_acceleration_upper_bound={v['a_max']}\n"
    )
    return {f"ap/{APOLLO_SPEED}": speed, f"ap/{APOLLO_PATH}": path, f"ap/{APOLLO_FLAGS}": flags}


#: CommonRoad sites: (anchor, old text, new text with {}) in DEU_A9-3_1_T-1.xml, and the tokens a
#: careful reader may accept there
CR_SITES: dict[str, tuple[str, str, str, frozenset[str]]] = {
    "ego-velocity": ("<planningProblem", "<exact>28.2656</exact>", "<exact>{}</exact>", frozenset({"zero", "1e-308"})),
    "ego-orientation": (
        "<planningProblem",
        "<exact>0.017300000</exact>",
        "<exact>{}</exact>",
        frozenset({"neg20", "1e6", "zero", "neg0.2", "1e-308"}),
    ),
    "ego-x": ("<planningProblem", "<x>331.22634</x>", "<x>{}</x>", frozenset({"neg20", "zero", "neg0.2", "1e-308"})),
    "time-step-size": ("", 'timeStepSize="0.2"', 'timeStepSize="{}"', frozenset()),
    "goal-time-end": (
        "<goalState>",
        "<intervalEnd>30</intervalEnd>",
        "<intervalEnd>{}</intervalEnd>",
        frozenset({"zero", "1e6", "1e-308"}),
    ),
    "obstacle-velocity": (
        '<obstacle id="3536">',
        "<intervalStart>27.0104</intervalStart>",
        "<intervalStart>{}</intervalStart>",
        frozenset({"zero", "neg20", "neg0.2", "1e-308"}),
    ),
    "obstacle-length": ('<obstacle id="3536">', "<length>3.0024</length>", "<length>{}</length>", frozenset()),
    "lanelet-x": ("", "<x>-301.28282</x>", "<x>{}</x>", frozenset({"neg20", "zero", "1e6", "neg0.2", "1e-308"})),
    "speed-limit": ("", "<speedLimit>27.78</speedLimit>", "<speedLimit>{}</speedLimit>", frozenset()),
}
CR_TOKENS: tuple[tuple[str, str], ...] = (
    ("nan", "nan"),
    ("neg20", "-20"),
    ("1e6", "1e6"),
    ("zero", "0"),
    ("neg0.2", "-0.2"),
    ("inf", "inf"),
    ("hugeint", HUGE),
    ("word", "abc"),
    ("empty", ""),
    ("1e308", "1e308"),
    ("1e-308", "1e-308"),
)


def sub_after(text: str, anchor: str, old: str, new: str) -> str:
    start = text.index(anchor) if anchor else 0
    at = text.index(old, start)
    return text[:at] + new + text[at + len(old) :]


#: SUMO net sites: attribute of the first non-internal lane (or junction), tokens a reader may accept
NET_SITES: dict[str, tuple[str, frozenset[str]]] = {
    "lane-speed": ("speed", frozenset()),
    "lane-length": ("length", frozenset()),
    "lane-width": ("width", frozenset()),
    "lane-shape-x": ("shape", frozenset({"neg5", "zero"})),
    "junction-x": ("x", frozenset({"neg5", "zero"})),
}
NET_TOKENS: tuple[tuple[str, str], ...] = (
    ("nan", "nan"),
    ("inf", "inf"),
    ("neg5", "-5"),
    ("zero", "0"),
    ("hugeint", HUGE),
    ("word", "abc"),
    ("empty", ""),
    ("1e308", "1e308"),
)


def net_with(net: str, site: str, raw: str) -> str:
    attr = NET_SITES[site][0]
    if site == "junction-x":
        m = re.search(r'<junction id="[^:"][^"]*"[^>]*?\sx="([^"]*)"', net)
    else:
        m = re.search(r'<lane id="[^:"][^"]*"[^>]*?\s' + attr + r'="([^"]*)"', net)
    assert m is not None, site
    old = m.group(1)
    new = raw + old[old.index(",") :] if site == "lane-shape-x" else raw
    return net[: m.start(1)] + new + net[m.end(1) :]


# --------------------------------------------------------------------------------- case builders
def sweep_argv(*extra: str) -> list[str]:
    return ["sweep", "--n", "1", "--scenarios", "paper", "--workers", "1", "--out", "sw", *extra]


def sens_argv(*extra: str) -> list[str]:
    return ["sensitivity", "--values", "2", "--scenarios", "three_vehicle", "--workers", "1", *extra]


def eval_argv(*extra: str) -> list[str]:
    return ["evaluate", "--styles", "normal", "--levels", "L2", "--workers", "1", "--density", "2", *extra]


def stress_argv(*extra: str) -> list[str]:
    return ["stress", "--n", "1", "--styles", "normal", "--workers", "1", *extra]


def acc_argv(*extra: str) -> list[str]:
    return ["accuracy", "--limit", "1", "--sets", "explicit", "--modes", "supervised", *extra]


#: commands that read a style table (--table FILE): argv, and whether an accepted run is cheap
TABLE_HOSTS: dict[str, tuple[Callable[[str], list[str]], bool]] = {
    "presets": (lambda p: ["presets", "--table", p], True),
    "drive": (lambda p: ["drive", "--table", p, "--style", "conservative", "--level", "L3"], True),
    "export": (lambda p: ["export", "apollo", "--table", p, "--out", "ap"], True),
    "stress": (lambda p: stress_argv("--table", p), True),
    "evaluate": (lambda p: eval_argv("--table", p), False),
    "sensitivity": (lambda p: sens_argv("--table", p, "--base", "normal:L2"), False),
}
DIAL_HOSTS: dict[str, Callable[[str, str], list[str]]] = {
    "presets": lambda p, st: ["presets", "--intensity", "--dial", p],
    "drive": lambda p, st: ["drive", "--intensity", "0.5", "--dial", p, "--style", st],
    "export": lambda p, st: ["export", "apollo", "--intensity", "0.5", "--dial", p, "--style", st, "--out", "ap"],
}
#: commands with an output folder: (argv before the path)
FOLDER_OUTS: dict[str, list[str]] = {
    "presets": ["presets", "--intensity", "--out"],
    "drive": ["drive", "--out"],
    "sweep": [*sweep_argv()[:-2], "--out"],
    "sensitivity": sens_argv("--out"),
    "evaluate": eval_argv("--out"),
    "stress": stress_argv("--out"),
    "accuracy": acc_argv("--out"),
    "eval-feedback": ["accuracy", "--feedback", "--out"],
    "rag-generate": [
        "rag",
        "generate",
        "--question-agent",
        "openai:m@http://{closed}/v1",
        "--answer-agent",
        "openai:m@http://{closed}/v1",
        "--validation-agent",
        "openai:m@http://{closed}/v1",
        "--n",
        "1",
        "--timeout",
        "0.5",
        "--out",
    ],
    "export-apollo": ["export", "apollo", "--out"],
}
FILE_OUTS: dict[str, list[str]] = {
    "rag-export": ["rag", "export", "--out"],
    "classify": ["classify", "--input", "cmds.txt", "--output"],
}


def output_cases(base: Base) -> list[Case]:
    """Every output option pointed at a place it cannot be: refused before any work."""
    out: list[Case] = []
    taken: dict[str, bytes | str | None] = {"taken": "keep me\n"}
    ro: dict[str, bytes | str | None] = {"ro": None}
    cmds = {"cmds.txt": "I'm late for my flight\n"}
    for name, head in FOLDER_OUTS.items():
        head = [a.replace("{closed}", base.closed) for a in head]
        variants: list[tuple[str, str, dict[str, bytes | str | None], dict[str, int]]] = [
            ("existing-file", "taken", taken, {}),
            ("under-a-file", "taken/sub", taken, {}),
            ("proc", "/proc/lcpersona-fuzz-out", {}, {}),
            ("read-only-folder", "ro", ro, {"ro": 0o555}),
            ("in-read-only-folder", "ro/sub", ro, {"ro": 0o555}),
        ]
        for label, path, files, modes in variants:
            out.append(Case(f"{name}:out-{label}", [*head, path], dict(files), modes=dict(modes)))
    for name, head in FILE_OUTS.items():
        variants2: list[tuple[str, str, dict[str, bytes | str | None], dict[str, int]]] = [
            ("existing-folder", "adir", {"adir": None}, {}),
            ("under-a-file", "taken/x.jsonl", taken, {}),
            ("proc", "/proc/self/lcpersona-fuzz.jsonl", {}, {}),
            ("in-read-only-folder", "ro/x.jsonl", ro, {"ro": 0o555}),
            ("missing-parent", "nope/x.jsonl", {}, {}),
            ("empty-path", "", {}, {}),
        ]
        for label, path, files, modes in variants2:
            out.append(Case(f"{name}:output-{label}", [*head, path], {**files, **cmds}, modes=dict(modes)))
    out.append(Case("demo:out-is-a-file", ["demo"], {"demo-out": "keep me\n"}))
    out.append(Case("demo:out-read-only", ["demo"], {"demo-out": None}, modes={"demo-out": 0o555}))
    out.append(Case("demo:cwd-read-only", ["demo"], {"w": None}, modes={"w": 0o555}, cwd="w"))
    return out


def option_cases(base: Base) -> list[Case]:
    """Out-of-range and malformed options, exclusive options, unknown names."""
    c: list[Case] = []

    def add(name: str, argv: list[str], **kw: Any) -> None:
        c.append(Case(name, argv, **kw))

    for label, value in (
        ("unknown-command", ["fly"]),
        ("unknown-option", ["--verbose", "plan"]),
        ("rag-unknown-sub", ["rag", "index"]),
        ("export-unknown-planner", ["export", "autoware"]),
        ("import-unknown-planner", ["import", "autoware", "."]),
        ("profile-unknown-sub", ["profile", "delete", "x"]),
    ):
        add(f"top:{label}", value)
    for label, v in (
        ("zero", "0"),
        ("above-max", "61"),
        ("nan", "nan"),
        ("inf", "inf"),
        ("-inf", "-inf"),
        ("negative", "-1"),
        ("hugeint", HUGE),
        ("comma", "1,5"),
        ("empty", ""),
        ("1e-308", "1e-308"),
        ("1e308", "1e308"),
        ("unit", "35m/s"),
    ):
        add(f"plan:speed-{label}", ["plan", "--speed", v])
    for label, argv in (
        ("style-unknown", ["--style", "sporty"]),
        ("style-empty", ["--style", ""]),
        ("level-L4", ["--level", "L4"]),
        ("level-L0", ["--level", "L0"]),
        ("level-empty", ["--level", ""]),
        ("level-2.0", ["--level", "2.0"]),
        ("extra-argument", ["now"]),
        ("unknown-option", ["--fast"]),
        ("flag-with-value", ["--json=yes"]),
    ):
        add(f"plan:{label}", ["plan", *argv])
    add("plan:level-padded", ["plan", "--level", " L2 "], expect="either")
    add("demo:extra-argument", ["demo", "now"])
    add("demo:unknown-option", ["demo", "--style", "aggressive"])
    # presets
    add("presets:intensity-and-table", ["presets", "--intensity", "--table", "paper"])
    add("presets:out-without-intensity", ["presets", "--out", "o"])
    add("presets:styles-without-intensity", ["presets", "--styles", "normal"])
    add("presets:styles-unknown", ["presets", "--intensity", "--styles", "normal,sporty"])
    add("presets:styles-only-commas", ["presets", "--intensity", "--styles", ",,"], expect="either")
    add("presets:dial-missing", ["presets", "--intensity", "--dial", "nope.json"])
    add("presets:dial-folder", ["presets", "--intensity", "--dial", "d"], files={"d": None})
    add("presets:table-name-unknown", ["presets", "--table", "fancy"])
    # drive
    for label, argv in (
        ("style-unknown", ["--style", "sporty"]),
        ("level-L4", ["--level", "L4"]),
        ("level-and-intensity", ["--level", "L2", "--intensity", "0.5"]),
        ("intensity-nan", ["--intensity", "nan"]),
        ("intensity-negative", ["--intensity", "-0.1"]),
        ("intensity-above-1", ["--intensity", "1.1"]),
        ("intensity-inf", ["--intensity", "inf"]),
        ("intensity-hugeint", ["--intensity", HUGE]),
        ("intensity-and-table", ["--intensity", "0.5", "--table", "paper"]),
        ("params-and-table", ["--params", "p.json", "--table", "paper"]),
        ("params-missing", ["--params", "nope.json"]),
        ("table-name-unknown", ["--table", "fancy"]),
        ("vehicle-unknown", ["--vehicle", "hovercraft"]),
        ("vehicle-empty", ["--vehicle", ""]),
        ("scenario-unknown-name", ["--scenario", "no_such_scenario"]),
        ("scenario-suffix-txt", ["--scenario", "s.txt"]),
        ("scenario-and-commonroad", ["--scenario", "three_vehicle", "--commonroad", "c.xml"]),
        ("backend-unknown", ["--command", "hurry up", "--backend", "gpt"]),
        ("command-empty", ["--command", ""]),
        ("command-blank", ["--command", "   \t "]),
    ):
        files: dict[str, bytes | str | None] = {
            "p.json": json.dumps(NORMAL_L2),
            "s.txt": "name: x\n",
            "c.xml": base.commonroad or "<commonRoad/>",
        }
        add(f"drive:{label}", ["drive", *argv], files=files)
    add("drive:command-control-chars", ["drive", "--command", "\x1b[2Jfaster\x07 please"], expect="either")
    add("drive:command-100k", ["drive", "--command", "hurry " * 16_000], expect="either")
    # sweep
    for label, argv in (
        ("n-zero", ["--n", "0"]),
        ("n-negative", ["--n", "-1"]),
        ("n-above-max", ["--n", "1000001"]),
        ("n-hugeint", ["--n", HUGE]),
        ("n-float", ["--n", "1.5"]),
        ("seed-negative", ["--seed", "-1"]),
        ("values-zero", ["--values", "0"]),
        ("values-above-max", ["--values", "1001"]),
        ("workers-zero", ["--workers", "0"]),
        ("workers-negative", ["--workers", "-1"]),
        ("stall-timeout-zero", ["--stall-timeout", "0"]),
        ("stall-timeout-nan", ["--stall-timeout", "nan"]),
        ("design-unknown", ["--design", "random"]),
        ("design-file-without-file", ["--design", "file"]),
        ("factors-twice", ["--design", "factorial", "--factors", "w_l,w_l"]),
        ("factors-unknown", ["--design", "factorial", "--factors", "w_q"]),
        ("factors-empty", ["--design", "factorial", "--factors", ","]),
        ("factorial-too-big", ["--design", "factorial", "--factors", ",".join(PARAM_NAMES), "--values", "1000"]),
        ("scenarios-unknown", ["--scenarios", "autobahn"]),
        ("scenarios-commas", ["--scenarios", ","]),
        ("scenarios-one-unknown", ["--scenarios", "three_vehicle,autobahn"]),
        ("vehicle-unknown", ["--vehicle", "tank"]),
        ("scheduler-garbage", ["--scheduler", "not an address"]),
        ("scheduler-closed-port", ["--scheduler", f"tcp://{base.closed}"]),
        ("design-path-missing", ["--design", "file", "--design-file", "nope.csv"]),
        ("design-path-folder", ["--design", "file", "--design-file", "d.csv"]),
        ("design-path-suffix", ["--design", "file", "--design-file", "d.yaml"]),
    ):
        files = {"d.csv": None} if label == "design-path-folder" else {"d.yaml": "- w_s: 1\n"}
        add(f"sweep:{label}", sweep_argv(*argv), files=files)
    s = base.secret()
    add("sweep:scheduler-userinfo", sweep_argv("--scheduler", f"tcp://fuzz:{s}@{base.closed}"), secret=s)
    add("sweep:seed-hugeint", sweep_argv("--seed", HUGE), expect="either")
    add("sweep:resume-empty-folder", sweep_argv("--resume"), expect="either")
    # sensitivity
    for label, argv in (
        ("base-style-unknown", ["--base", "sporty:L2"]),
        ("base-level-L4", ["--base", "normal:L4"]),
        ("base-colon", ["--base", ":"]),
        ("base-three-parts", ["--base", "normal:L2:x"]),
        ("values-one", ["--values", "1"]),
        ("values-above-max", ["--values", "22"]),
        ("values-nan", ["--values", "nan"]),
        ("scenarios-unknown", ["--scenarios", "autobahn"]),
        ("scenarios-commas", ["--scenarios", ","]),
        ("vehicle-unknown", ["--vehicle", "tank"]),
        ("workers-zero", ["--workers", "0"]),
        ("table-missing", ["--table", "nope.json"]),
        ("scheduler-closed-port", ["--scheduler", f"tcp://{base.closed}"]),
    ):
        add(f"sensitivity:{label}", sens_argv(*argv))
    # evaluate
    for label, argv in (
        ("density-negative", ["--density", "-1"]),
        ("density-above-max", ["--density", "61"]),
        ("density-nan", ["--density", "nan"]),
        ("density-inf", ["--density", "inf"]),
        ("seeds-zero", ["--seeds", "0"]),
        ("seeds-above-max", ["--seeds", "1001"]),
        ("seed-negative", ["--seed", "-1"]),
        ("seed-above-max", ["--seed", "2147482649"]),
        ("keep-right-ttc-low", ["--keep-right-ttc", "0.1"]),
        ("keep-right-ttc-nan", ["--keep-right-ttc", "nan"]),
        ("keep-right-ttc-high", ["--keep-right-ttc", "121"]),
        ("window-unknown", ["--window", "wide"]),
        ("vehicle-unknown", ["--vehicle", "tank"]),
        ("styles-unknown", ["--styles", "sporty"]),
        ("levels-L4", ["--levels", "L4"]),
        ("workers-zero", ["--workers", "0"]),
        ("net-unknown-name", ["--net", "autobahn"]),
        ("net-missing-file", ["--net", "nope.net.xml"]),
        ("start-edge-unknown", ["--start-edge", "nowhere"]),
        ("end-edge-without-start", ["--end-edge", "e0"]),
        ("table-missing", ["--table", "nope.csv"]),
        ("scheduler-closed-port", ["--scheduler", f"tcp://{base.closed}"]),
    ):
        add(f"evaluate:{label}", eval_argv(*argv))
    # stress
    for label, argv in (
        ("n-zero", ["--n", "0"]),
        ("n-above-max", ["--n", "100001"]),
        ("n-hugeint", ["--n", HUGE]),
        ("seed-negative", ["--seed", "-1"]),
        ("seed-above-max", ["--seed", "2147483648"]),
        ("styles-unknown", ["--styles", "sporty"]),
        ("levels-L4", ["--levels", "L4"]),
        ("workers-zero", ["--workers", "0"]),
        ("table-missing", ["--table", "nope.json"]),
        ("table-folder", ["--table", "t.json"]),
        ("scheduler-garbage", ["--scheduler", "::::"]),
    ):
        add(f"stress:{label}", stress_argv(*argv), files={"t.json": None})
    # classify
    for label, argv in (
        ("text-empty", [""]),
        ("text-blank", ["   "]),
        ("text-newlines", ["\n\n"]),
        ("k-zero", ["hurry", "--k", "0"]),
        ("k-above-max", ["hurry", "--k", "21"]),
        ("timeout-zero", ["hurry", "--timeout", "0"]),
        ("timeout-nan", ["hurry", "--timeout", "nan"]),
        ("timeout-inf", ["hurry", "--timeout", "inf"]),
        ("mode-unknown", ["hurry", "--mode", "magic"]),
        ("mode-rag-embedded", ["hurry", "--mode", "rag"]),
        ("backend-unknown", ["hurry", "--backend", "gpt"]),
        ("output-without-input", ["hurry", "--output", "o.jsonl"]),
        ("no-text-no-input", []),
        ("input-and-passenger", ["--input", "c.txt", "--passenger", "fuzzpax"]),
        ("passenger-empty-text", ["", "--passenger", "fuzzpax"]),
    ):
        add(f"classify:{label}", ["classify", *argv], files={"c.txt": "hurry up\n"})
    for label, text in (
        ("control-chars", "\x1b[31mfaster\x1b[0m"),
        ("bell-backspace", "\x07\x08\x07"),
        ("trailing-newlines", "faster please\n\n\n"),
        ("bidi-override", "\u202efaster please"),
        ("emoji-only", "\U0001f600\U0001f680"),
        ("100k-chars", "faster " * 14_000),
    ):
        add(f"classify:text-{label}", ["classify", text], expect="either")
    # eval
    for label, argv in (
        ("modes-unknown", ["--modes", "magic"]),
        ("modes-commas", ["--modes", ","]),
        ("modes-rag-embedded", ["--modes", "rag"]),
        ("sets-unknown", ["--sets", "secret"]),
        ("sets-commas", ["--sets", ","]),
        ("limit-zero", ["--limit", "0"]),
        ("limit-negative", ["--limit", "-1"]),
        ("timeout-zero", ["--timeout", "0"]),
        ("timeout-nan", ["--timeout", "nan"]),
        ("backend-unknown", ["--backend", "gpt"]),
    ):
        add(f"eval:{label}", acc_argv(*argv))
    # rag generate
    agent = f"openai:m@http://{base.closed}/v1"
    gen = ["rag", "generate", "--n", "1", "--timeout", "0.5"]
    add("rag-generate:no-agents", ["rag", "generate"])
    add("rag-generate:no-answer-agent", [*gen, "--question-agent", agent, "--validation-agent", agent])
    for label, spec in (
        ("no-model", "openai:"),
        ("unknown-kind", f"claude:m@http://{base.closed}"),
        ("no-url", "openai:m@"),
        ("ftp-url", "openai:m@ftp://127.0.0.1/v1"),
        ("no-colon", "openai"),
        ("port-out-of-range", "openai:m@http://127.0.0.1:70000/v1"),
    ):
        add(
            f"rag-generate:agent-{label}",
            [*gen, "--question-agent", spec, "--answer-agent", agent, "--validation-agent", agent],
        )
    for label, argv in (
        ("n-zero", ["--n", "0"]),
        ("seed-negative", ["--seed", "-1"]),
        ("timeout-zero", ["--timeout", "0"]),
        ("timeout-nan", ["--timeout", "nan"]),
    ):
        add(
            f"rag-generate:{label}",
            ["rag", "generate", "--question-agent", agent, "--answer-agent", agent, "--validation-agent", agent, *argv],
        )
    # export / import apollo
    for label, argv in (
        ("no-out", []),
        ("style-unknown", ["--out", "ap", "--style", "sporty"]),
        ("level-L4", ["--out", "ap", "--level", "L4"]),
        ("intensity-nan", ["--out", "ap", "--intensity", "nan"]),
        ("intensity-2", ["--out", "ap", "--intensity", "2"]),
        ("intensity-and-level", ["--out", "ap", "--intensity", "0.5", "--level", "L1"]),
        ("intensity-and-table", ["--out", "ap", "--intensity", "0.5", "--table", "derived"]),
        ("table-missing", ["--out", "ap", "--table", "nope.json"]),
        ("dial-missing", ["--out", "ap", "--intensity", "0.3", "--dial", "nope.json"]),
    ):
        add(f"export-apollo:{label}", ["export", "apollo", *argv])
    add("import-apollo:missing-folder", ["import", "apollo", "nope"])
    add("import-apollo:a-file", ["import", "apollo", "f.txt"], files={"f.txt": "x\n"})
    add("import-apollo:empty-folder", ["import", "apollo", "e"], files={"e": None})
    add("import-apollo:no-argument", ["import", "apollo"])
    return c


def url_cases(base: Base) -> list[Case]:
    """Server URLs with credentials, secret query values and malformed forms, on every command
    that takes one; every secret is planted and must not come back."""
    c: list[Case] = []
    key = "sk-fuzz" + "Q" * 6 + "7hX2k9"
    hosts: dict[str, Callable[[str], list[str]]] = {
        "classify": lambda u: ["classify", "hurry up", "--backend", "openai", "--base-url", u, "--timeout", "1"],
        "drive": lambda u: ["drive", "--command", "hurry up", "--backend", "openai", "--base-url", u],
        "accuracy": lambda u: acc_argv(
            "--backend", "openai", "--modes", "zero-shot", "--base-url", u, "--timeout", "1"
        ),
    }
    for cmd, host in hosts.items():
        s = base.secret()
        c.append(Case(f"{cmd}:url-userinfo-no-scheme", host(f"fuzz:{s}@{base.closed}/v1"), secret=s))
        s = base.secret()
        expect = "either" if cmd == "accuracy" else "error"  # accuracy may score a failing server's answers as wrong
        s = base.secret()
        c.append(
            Case(f"{cmd}:url-userinfo-closed-port", host(f"http://fuzz:{s}@{base.closed}/v1"), secret=s, expect=expect)
        )
        s = base.secret()
        c.append(
            Case(f"{cmd}:url-api-key-query", host(f"http://{base.closed}/v1?api_key={s}"), secret=s, expect=expect)
        )
    s = base.secret()
    c.append(
        Case("classify:url-token-query-bad-port", hosts["classify"](f"http://127.0.0.1:99999/v1?token={s}"), secret=s)
    )
    s = base.secret()
    c.append(Case("classify:url-userinfo-bad-port", hosts["classify"](f"https://fuzz:{s}@127.0.0.1:0/v1"), secret=s))
    c.append(Case("classify:url-sk-key-in-path", hosts["classify"](f"http://{base.closed}/{key}/v1"), secret=key))
    c.append(
        Case(
            "classify:url-bearer-env",
            hosts["classify"](f"http://{base.closed}/v1"),
            secret=key,
            env={"OPENAI_API_KEY": key},
        )
    )
    s = base.secret()
    c.append(Case("classify:url-bearer-in-url", hosts["classify"](f"http://{base.closed}/v1 Bearer {s}"), secret=s))
    for label, u in (
        ("ftp", "ftp://127.0.0.1/v1"),
        ("no-host", "http://"),
        ("ipv6-unclosed", "http://[::1"),
        ("port-word", "http://127.0.0.1:port/v1"),
        ("host-port-no-scheme", base.closed),
        ("unroutable-name", "http://lcpersona-fuzz.invalid/v1"),
        ("spaces", "http://127.0.0.1 :9/v1"),
    ):
        c.append(Case(f"classify:url-{label}", hosts["classify"](u)))
    s = base.secret()
    c.append(
        Case(
            "classify:ollama-userinfo-closed-port",
            [
                "classify",
                "hurry",
                "--backend",
                "ollama",
                "--base-url",
                f"http://fuzz:{s}@{base.closed}",
                "--timeout",
                "1",
            ],
            secret=s,
        )
    )
    s = base.secret()
    c.append(
        Case(
            "drive:url-fallback-closed-port",
            [*hosts["drive"](f"http://fuzz:{s}@{base.closed}/v1"), "--fallback"],
            secret=s,
            expect="either",
        )
    )
    s = base.secret()
    agent = f"openai:m@http://{base.closed}/v1"
    gen = ["rag", "generate", "--n", "1", "--timeout", "0.5", "--answer-agent", agent, "--validation-agent", agent]
    c.append(
        Case(
            "rag-generate:agent-userinfo-no-scheme",
            [*gen, "--question-agent", f"openai:m@fuzz:{s}@{base.closed}"],
            secret=s,
        )
    )
    s = base.secret()
    c.append(
        Case(
            "rag-generate:agent-unreachable-userinfo",
            [*gen, "--question-agent", f"openai:m@http://fuzz:{s}@{base.closed}/v1"],
            secret=s,
            exits=(1, 2),
            allow_stdout=True,
            allow=("rag-generated", "rag-generated/*"),
        )
    )
    s = base.secret()
    c.append(
        Case(
            "rag-generate:agent-token-query",
            [*gen, "--question-agent", f"openai:m@http://{base.closed}/v1?token={s}"],
            secret=s,
            exits=(1, 2),
            allow_stdout=True,
            allow=("rag-generated", "rag-generated/*"),
        )
    )
    return c


def passenger_cases(base: Base) -> list[Case]:
    """Passenger ids that the id rule (1-64 of ``A-Za-z0-9_.@-``) refuses, on every command."""
    c: list[Case] = []
    bad = (
        ("trailing-newline", "fuzz-{}\n"),
        ("dot-dot", "../fuzz-{}"),
        ("slash", "fuzz/{}"),
        ("unicode", "f\u00fcz\u00df-{}"),
        ("empty", ""),
        ("65-chars", "f{}" + "x" * 64),
        ("leading-space", " fuzz-{}"),
        ("escape", "fuzz-{}\x1b[2J"),
        ("sql", "fuzz-{}';DROP TABLE profiles;--"),
        ("leading-dot", ".fuzz-{}"),
    )
    hosts: dict[str, Callable[[str], list[str]]] = {
        "classify": lambda p: ["classify", "a bit faster please", "--passenger", p],
        "drive": lambda p: ["drive", "--passenger", p],
        "profile-show": lambda p: ["profile", "show", p],
        "profile-reset": lambda p: ["profile", "reset", p],
    }
    for cmd, host in hosts.items():
        for label, template in bad:
            c.append(Case(f"{cmd}:passenger-{label}", host(template.format(cmd))))
    c.append(Case("drive:passenger-and-level", ["drive", "--passenger", "fuzz-ok", "--level", "L2"]))
    c.append(
        Case("drive:passenger-command-trailing-newline", ["drive", "--passenger", "fuzz-dc\n", "--command", "hurry"])
    )
    # the profile store itself damaged (a per-case cache)
    for label, content in (("garbage", b"this is not a database" * 100), ("empty-file", b""), ("folder", None)):
        files: dict[str, bytes | str | None] = {"cache/profiles.sqlite": content}
        c.append(
            Case(
                f"classify:profile-db-{label}",
                ["classify", "hurry up", "--passenger", "fuzz-db"],
                files=files,
                own_cache=True,
                allow=("cache/*.faiss", "cache/*.json", "cache/*.npz", "cache/.*.tmp"),
                expect="either" if label == "empty-file" else "error",
            )
        )
        c.append(
            Case(
                f"profile-show:profile-db-{label}",
                ["profile", "show", "fuzz-db"],
                files=dict(files),
                own_cache=True,
                allow=("cache/*",) if label == "empty-file" else (),
            )
        )
    c.append(
        Case(
            "profile-show:cache-is-a-file",
            ["profile", "show", "fuzz-cf"],
            files={"cachefile": "x\n"},
            env={"LCPERSONA_CACHE": "{case}/cachefile"},
        )
    )
    c.append(
        Case(
            "profile-reset:cache-under-proc",
            ["profile", "reset", "fuzz-cp"],
            env={"LCPERSONA_CACHE": "/proc/lcpersona-fuzz-cache"},
        )
    )
    c.append(
        Case(
            "classify:cache-is-a-file",
            ["classify", "hurry up"],
            files={"cachefile": "x\n"},
            env={"LCPERSONA_CACHE": "{case}/cachefile"},
            expect="either",
            timeout=240,
        )
    )
    c.append(
        Case(
            "classify:cache-index-truncated",
            ["classify", "hurry up"],
            own_cache=True,
            expect="either",
            truncate=("rag_index-*.faiss",),
            allow=("cache/*",),
            timeout=240,
        )
    )
    return c


def file_cases(base: Base) -> list[Case]:
    """Input files with structural faults (each a fixed case)."""
    c: list[Case] = []

    def add(name: str, argv: list[str], files: dict[str, bytes | str | None], **kw: Any) -> None:
        c.append(Case(name, argv, files, **kw))

    table = base.table
    tj = json.dumps(table, indent=1)
    generic: tuple[tuple[str, bytes | str | None], ...] = (
        ("missing", "@missing"),
        ("folder", None),
        ("empty", ""),
        ("whitespace", " \n\t\n"),
        ("binary-nul", b"{\x00}"),
        ("latin1", b'{"name": "caf\xe9"}'),
        ("unreadable", "{}"),
    )
    readers: dict[str, tuple[str, Callable[[str], list[str]]]] = {
        "presets:table": ("t.json", lambda p: ["presets", "--table", p]),
        "drive:params": ("p.json", lambda p: ["drive", "--params", p]),
        "drive:scenario": ("s.yaml", lambda p: ["drive", "--scenario", p]),
        "drive:commonroad": ("c.xml", lambda p: ["drive", "--commonroad", p]),
        "presets:dial": ("d.json", lambda p: ["presets", "--intensity", "--dial", p]),
        "sweep:design": ("d.csv", lambda p: sweep_argv("--design", "file", "--design-file", p)),
        "classify:input": ("c.txt", lambda p: ["classify", "--input", p]),
        "evaluate:net": ("n.net.xml", lambda p: eval_argv("--net", p)),
        "import-apollo:speed-conf": ("ap/" + APOLLO_SPEED, lambda p: ["import", "apollo", "ap"]),
    }
    for reader, (path, host) in readers.items():
        for label, content in generic:
            apollo = reader.startswith("import-apollo")
            if label == "missing" and not apollo:
                continue  # option-level missing files are cases of their own
            files: dict[str, bytes | str | None] = dict(apollo_tree()) if apollo else {}
            modes: dict[str, int] = {}
            if content == "@missing":
                files.pop(path, None)
            else:
                files[path] = content
            if label == "unreadable":
                modes[path] = 0o000
            add(f"{reader}-file-{label}", host(path), files, modes=modes)
    add(
        "presets:table-bom",
        ["presets", "--table", "t.json"],
        {"t.json": b"\xef\xbb\xbf" + tj.encode()},
        expect="either",
    )
    add("presets:table-suffix-yaml", ["presets", "--table", "t.yaml"], {"t.yaml": "rows: []\n"})
    add("presets:table-deep-nesting", ["presets", "--table", "t.json"], {"t.json": "[" * 100_000 + "]" * 100_000})
    add("presets:table-hugeint-5000", ["presets", "--table", "t.json"], {"t.json": '{"rows": [], "x": ' + HUGER + "}"})
    add("presets:table-rows-empty", ["presets", "--table", "t.json"], {"t.json": '{"name": "e", "rows": []}'})
    add("presets:table-rows-not-list", ["presets", "--table", "t.json"], {"t.json": '{"rows": {"a": 1}}'})
    add("presets:table-top-level-list", ["presets", "--table", "t.json"], {"t.json": "[]"})
    t2 = copy.deepcopy(table)
    t2["rows"].append(copy.deepcopy(t2["rows"][0]))
    add("presets:table-duplicate-row", ["presets", "--table", "t.json"], {"t.json": json.dumps(t2)})
    for label, raw in (("hugeint", HUGE), ("nan", "NaN"), ("string", '"fast"')):
        t3 = copy.deepcopy(table)
        t3["rows"][0]["kpis"]["T_lc"] = PLACEHOLDER
        add(
            f"presets:table-kpi-{label}",
            ["presets", "--table", "t.json"],
            {"t.json": json_with(t3, raw)},
            expect="error" if label == "hugeint" else "either",
        )
    t4 = copy.deepcopy(table)
    t4["rows"][0]["style"] = "Aggressive "
    add("presets:table-style-padded", ["presets", "--table", "t.json"], {"t.json": json.dumps(t4)}, expect="either")
    t5 = copy.deepcopy(table)
    t5["rows"][0]["level"] = 4
    add("presets:table-level-4", ["presets", "--table", "t.json"], {"t.json": json.dumps(t5)})
    t6 = copy.deepcopy(table)
    t6["rows"][0]["params"] = [1, 2, 3]
    add("presets:table-params-list", ["presets", "--table", "t.json"], {"t.json": json.dumps(t6)})
    t7 = copy.deepcopy(table)
    t7["rows"] = t7["rows"][:8]
    add(
        "drive:table-missing-row",
        ["drive", "--table", "t.json", "--style", "conservative", "--level", "L3"],
        {"t.json": json.dumps(t7)},
    )
    t8 = copy.deepcopy(table)
    t8["name"] = "n" * LONG
    add("presets:table-name-200k", ["presets", "--table", "t.json"], {"t.json": json.dumps(t8)}, expect="either")
    csv_ok = table_csv(table)
    add(
        "presets:table-csv-field-200k",
        ["presets", "--table", "t.csv"],
        {"t.csv": csv_ok.replace("aggressive", "a" * LONG, 1)},
    )
    add("presets:table-csv-header-only", ["presets", "--table", "t.csv"], {"t.csv": csv_ok.splitlines()[0] + "\n"})
    add("presets:table-csv-semicolons", ["presets", "--table", "t.csv"], {"t.csv": csv_ok.replace(",", ";")})
    add(
        "presets:table-csv-missing-column",
        ["presets", "--table", "t.csv"],
        {"t.csv": "\n".join(",".join(line.split(",")[:-1]) for line in csv_ok.splitlines()) + "\n"},
    )
    add("presets:table-csv-wrong-header", ["presets", "--table", "t.csv"], {"t.csv": csv_ok.replace("w_s", "ws", 1)})
    lines = csv_ok.splitlines()
    add(
        "presets:table-csv-extra-field",
        ["presets", "--table", "t.csv"],
        {"t.csv": "\n".join([lines[0], lines[1] + ",99", *lines[2:]]) + "\n"},
    )
    add(
        "presets:table-csv-short-row",
        ["presets", "--table", "t.csv"],
        {"t.csv": "\n".join([lines[0], ",".join(lines[1].split(",")[:5]), *lines[2:]]) + "\n"},
    )
    add(
        "presets:table-csv-crlf",
        ["presets", "--table", "t.csv"],
        {"t.csv": csv_ok.replace("\n", "\r\n")},
        expect="either",
    )
    add(
        "presets:table-csv-kpi-column-200k",
        ["presets", "--table", "t.csv"],
        {
            "t.csv": "\n".join(
                [
                    lines[0] + ",T_lc",
                    *(ln + ",3" for ln in lines[1:2]),
                    *(ln + "," + "9" * LONG for ln in lines[2:3]),
                    *(ln + ",3" for ln in lines[3:]),
                ]
            )
            + "\n"
        },
    )
    # parameter sets
    p = json.dumps(NORMAL_L2)
    add("drive:params-top-level-list", ["drive", "--params", "p.json"], {"p.json": "[]"})
    add(
        "drive:params-deep-nesting",
        ["drive", "--params", "p.json"],
        {"p.json": '{"params": ' + "[" * 100_000 + "]" * 100_000 + "}"},
    )
    add("drive:params-hugeint-5000", ["drive", "--params", "p.json"], {"p.json": p[:-1] + ', "x": ' + HUGER + "}"})
    add(
        "drive:params-missing-key",
        ["drive", "--params", "p.json"],
        {"p.json": json.dumps({k: v for k, v in NORMAL_L2.items() if k != "w_j"})},
    )
    add("drive:params-unknown-key", ["drive", "--params", "p.json"], {"p.json": json.dumps({**NORMAL_L2, "w_q": 1.0})})
    add("drive:params-params-not-object", ["drive", "--params", "p.json"], {"p.json": '{"params": 5}'})
    add(
        "drive:params-duplicate-key",
        ["drive", "--params", "p.json"],
        {"p.json": p[:-1] + ', "w_s": 0.9}'},
        expect="either",
    )
    add("drive:params-trailing-comma", ["drive", "--params", "p.json"], {"p.json": p[:-1] + ",}"})
    # intensity dials
    dj = base.dial
    add(
        "presets:dial-deep-nesting",
        ["presets", "--intensity", "--dial", "d.json"],
        {"d.json": "[" * 100_000 + "]" * 100_000},
    )
    add(
        "presets:dial-hugeint-5000",
        ["presets", "--intensity", "--dial", "d.json"],
        {"d.json": '{"styles": ' + HUGER + "}"},
    )
    add("presets:dial-no-styles", ["presets", "--intensity", "--dial", "d.json"], {"d.json": '{"styles": {}}'})
    add(
        "presets:dial-style-unknown",
        ["presets", "--intensity", "--dial", "d.json"],
        {"d.json": json.dumps({"styles": {"sporty": dj["styles"]["normal"]}})},
    )
    d2 = copy.deepcopy(dj)
    del d2["styles"]["normal"]["params"]["w_s"]
    add("presets:dial-missing-line", ["presets", "--intensity", "--dial", "d.json"], {"d.json": json.dumps(d2)})
    d3 = copy.deepcopy(dj)
    del d3["styles"]["normal"]
    add(
        "drive:dial-missing-style",
        ["drive", "--intensity", "0.5", "--dial", "d.json", "--style", "normal"],
        {"d.json": json.dumps(d3)},
    )
    # scenarios
    y = scenario_text(SCENARIO, "yaml")
    yaml_cases: tuple[tuple[str, str, str], ...] = (
        ("duplicate-key", y + "duration: 5.0\n", "error"),
        ("anchor-alias", y.replace("ttc: 5.5", "ttc: &t 5.5").replace("trigger_ttc: 8.0", "trigger_ttc: *t"), "either"),
        ("merge-key", y.replace("ego:\n  lane: 0\n", "ego:\n  <<: {lane: 0}\n"), "either"),
        ("alias-bomb-in-traffic", _yaml_bomb("traffic", 9, 9) + y.split("traffic:")[0], "error"),
        ("alias-bomb-in-name", y.replace('name: "fuzz weave"\n', "") + _yaml_bomb("name", 6, 10), "error"),
        ("deep-nesting", "name: " + "[" * 20_000 + "]" * 20_000 + "\n" + y.split("\n", 1)[1], "error"),
        ("two-documents", y + "---\nname: second\n", "error"),
        ("tab-indent", y.replace("  lanes: 2", "\tlanes: 2"), "error"),
        ("python-tag", y.replace('name: "fuzz weave"', "name: !!python/object/apply:os.getcwd []"), "error"),
        ("null-document", "~\n", "error"),
        ("list-document", "- 1\n- 2\n", "error"),
        ("bom", "\ufeff" + y, "either"),
        ("unknown-field", y + "colour: red\n", "error"),
        (
            "missing-ego",
            "\n".join(
                ln
                for ln in y.splitlines()
                if not ln.startswith(("ego:", "  lane: 0", "  s:", "  speed_kmh", "  cruise"))
            )
            + "\n",
            "error",
        ),
        ("traffic-not-a-list", y.split("traffic:")[0] + "traffic: {name: V1}\n", "error"),
        ("traffic-item-string", y.split("traffic:")[0] + "traffic: [V1]\n", "error"),
        ("overlap-with-ego", y.replace("spacing: 1", "s: 1.0"), "error"),
        ("vehicles-overlap", y.replace("lane: 1\n    spacing: 2", "lane: 0\n    spacing: 1.01"), "error"),
        ("same-name-twice", y.replace('"V2"', '"V1"'), "error"),
        ("s-and-spacing", y.replace("spacing: 1", "spacing: 1\n    s: 300.0"), "error"),
        ("driver-unknown", y.replace("spacing: 1", "spacing: 1\n    driver: drunk"), "error"),
        ("name-200k", y.replace('"fuzz weave"', "n" * LONG), "either"),
        ("name-a-mapping", y.replace('"fuzz weave"', "{a: 1}"), "error"),
        ("lane-beyond-road", y.replace("lane: 1", "lane: 5"), "error"),
        ("change-lane-beyond", y.replace("spacing: 2", "spacing: 2\n    change_lane: 3"), "error"),
    )
    for label, text, expect in yaml_cases:
        add(f"drive:scenario-yaml-{label}", ["drive", "--scenario", "s.yaml"], {"s.yaml": text}, expect=expect)
    t = scenario_text(SCENARIO, "toml")
    add("drive:scenario-toml-syntax", ["drive", "--scenario", "s.toml"], {"s.toml": t.replace(" = ", " == ", 1)})
    add(
        "drive:scenario-toml-duplicate-table",
        ["drive", "--scenario", "s.toml"],
        {"s.toml": t + "\n[road]\nlanes = 3\n"},
    )
    j = scenario_text(SCENARIO, "json")
    add("drive:scenario-json-trailing-comma", ["drive", "--scenario", "s.json"], {"s.json": j.rstrip()[:-1] + ",}"})
    add(
        "drive:scenario-json-deep-nesting", ["drive", "--scenario", "s.json"], {"s.json": "[" * 100_000 + "]" * 100_000}
    )
    add(
        "drive:scenario-json-duplicate-key",
        ["drive", "--scenario", "s.json"],
        {"s.json": j.rstrip()[:-1] + ', "duration": 5.0}'},
        expect="either",
    )
    # designs
    rows = [NORMAL_L2, CONSERVATIVE_L2]
    dcsv = design_csv(rows)
    for label, text, expect in (
        ("field-200k", dcsv.replace("0.8", "8" * LONG, 1), "error"),
        ("missing-column", dcsv.replace("w_dddl,", "", 1), "error"),
        ("header-only", dcsv.splitlines()[0] + "\n", "error"),
        ("semicolons", dcsv.replace(",", ";"), "error"),
        ("extra-column", "\n".join(ln + ",x" for ln in dcsv.splitlines()) + "\n", "either"),
        ("short-row", dcsv.splitlines()[0] + "\n0.8,15\n", "error"),
        ("extra-field", dcsv.rstrip("\n") + ",99\n", "error"),
    ):
        add(
            f"sweep:design-csv-{label}",
            sweep_argv("--design", "file", "--design-file", "d.csv"),
            {"d.csv": text},
            expect=expect,
        )
    for label, text in (
        ("deep-nesting", "[" * 100_000 + "]" * 100_000),
        ("empty-list", "[]"),
        ("numbers", "[1, 2, 3]"),
        ("samples-not-list", '{"samples": 5}'),
        ("hugeint-5000", "[" + json.dumps(NORMAL_L2)[:-1] + ', "x": ' + HUGER + "}]"),
        ("million-and-one", "[" + ",".join(["{}"] * 1_000_001) + "]"),
        ("bool", json.dumps([{**NORMAL_L2, "w_s": True}])),
        ("missing-key", json.dumps([{k: v for k, v in NORMAL_L2.items() if k != "a_max"}])),
    ):
        add(f"sweep:design-json-{label}", sweep_argv("--design", "file", "--design-file", "d.json"), {"d.json": text})
    # command files
    command_files: tuple[tuple[str, str, str | bytes, str], ...] = (
        ("5mb-line", "c.txt", "faster " * 720_000 + "\n", "either"),
        ("csv-field-200k", "c.csv", "text\n" + "faster " * (LONG // 7) + "\n", "either"),
        ("csv-no-text-column", "c.csv", "words\nhurry up\n", "error"),
        ("csv-blank-row", "c.csv", 'text\nhurry up\n""\n', "error"),
        ("tsv-no-text-column", "c.tsv", "a\tb\nx\ty\n", "error"),
        ("jsonl-bad-line", "c.jsonl", '{"text": "hurry"}\n{"text": \n', "error"),
        ("jsonl-text-not-string", "c.jsonl", '{"text": 5}\n', "error"),
        ("jsonl-text-nan", "c.jsonl", '{"text": NaN}\n', "error"),
        ("jsonl-array-line", "c.jsonl", '["hurry"]\n', "error"),
        ("jsonl-deep-nesting", "c.jsonl", "[" * 100_000 + "]" * 100_000 + "\n", "error"),
        ("jsonl-hugeint-5000", "c.jsonl", '{"text": "hurry", "n": ' + HUGER + "}\n", "error"),
        ("jsonl-empty-text", "c.jsonl", '{"text": "hurry"}\n{"text": ""}\n', "error"),
        ("nul-in-line", "c.txt", b"hurry\x00up\n", "error"),
        ("control-chars", "c.txt", "\x1b[31mhurry\x1b[0m\n\x07\n", "either"),
    )
    for label, name, body, expect in command_files:
        add(f"classify:input-{label}", ["classify", "--input", name], {name: body}, expect=expect)
    # CommonRoad structure
    cr = base.commonroad
    if cr is not None:
        for label, text in (
            ("truncated", cr[: len(cr) // 2]),
            ("not-xml", "this is not xml\n"),
            ("sumo-net", base.net),
            ("no-planning-problem", cr[: cr.index("<planningProblem")] + "</commonRoad>\n"),
            (
                "no-ego-velocity",
                re.sub(r"(<planningProblem.*?)<velocity>.*?</velocity>", r"\1", cr, count=1, flags=re.S),
            ),
            ("billion-laughs", _xml_bomb()),
            ("version-9999", cr.replace('commonRoadVersion="2018b"', 'commonRoadVersion="9999"')),
            ("attribute-200k", cr.replace('author="', 'author="' + "a" * LONG, 1)),
            (
                "external-entity",
                '<?xml version="1.0"?>\n<!DOCTYPE c [<!ENTITY e SYSTEM "file:///etc/hostname">]>\n'
                + cr.replace('benchmarkID="DEU_A9-3_1_T-1"', 'benchmarkID="&e;"', 1),
            ),
        ):
            fine = label == "attribute-200k"  # a long author is still a valid scenario
            add(
                f"drive:commonroad-{label}",
                ["drive", "--commonroad", "c.xml"],
                {"c.xml": text},
                expect="either" if fine else "error",
            )
    # SUMO networks that are not networks
    road_yaml = (DATA / "roads" / "motorway.yaml").read_text(encoding="utf-8")
    for label, name, text in (
        ("road-description", "m.net.xml", road_yaml),
        ("scenario-yaml", "s.yaml", y),
        ("commonroad", "c.net.xml", cr or "<commonRoad/>"),
        ("empty-net", "e.net.xml", '<net version="1.20"/>\n'),
        ("truncated", "t.net.xml", base.net[: len(base.net) // 2]),
        ("text", "x.net.xml", "hello\n"),
        (
            "no-passenger-lanes",
            "b.net.xml",
            re.sub(r'<lane id="([^:"][^"]*)"', r'<lane id="\1" disallow="passenger"', base.net),
        ),
        ("billion-laughs", "l.net.xml", _xml_bomb("net")),
    ):
        add(f"evaluate:net-{label}", eval_argv("--net", name), {name: text})
    add("evaluate:net-folder", eval_argv("--net", "d.net.xml"), {"d.net.xml": None})
    add("evaluate:start-edge-on-shipped", eval_argv("--net", "motorway", "--start-edge", ":internal"), {})
    # Apollo trees
    apollo_edits: tuple[tuple[str, str, Callable[[str], str]], ...] = (
        ("duplicate-field", APOLLO_SPEED, lambda s: s + "ref_s_weight: 0.9\n"),
        ("unknown-field", APOLLO_SPEED, lambda s: s + "warp_speed: 9\n"),
        ("missing-field", APOLLO_SPEED, lambda s: s.replace("jerk_weight", "# jerk_weight")),
        ("unbalanced-brace", APOLLO_PATH, lambda s: s.replace("}", "")),
        ("flag-garbage-line", APOLLO_FLAGS, lambda s: s + "longitudinal=1\n"),
        ("flag-without-value", APOLLO_FLAGS, lambda s: s.replace("=-2.75", "")),
        ("flag-missing", APOLLO_FLAGS, lambda s: s.splitlines()[1] + "\n"),
        ("flag-twice", APOLLO_FLAGS, lambda s: s + "--longitudinal_acceleration_upper_bound=nan\n"),
        ("flag-line-200k", APOLLO_FLAGS, lambda s: s + "--comment=" + "c" * LONG + "\n"),
        ("latin1-flags", APOLLO_FLAGS, lambda s: s + "# caf\xe9\n"),
    )
    for label, rel, change in apollo_edits:
        tree = apollo_tree()
        key_ = f"ap/{rel}"
        text0 = tree[key_]
        assert isinstance(text0, str)
        new = change(text0)
        tree[key_] = new.encode("latin-1") if label == "latin1-flags" else new
        # docs/reliability.md: a checkout's .pb.txt may carry fields lcpersona's .proto subset lacks (a
        # newer Apollo's), and a stock planning.conf without the two flags gives Apollo's defaults
        expect = "either" if label in ("flag-line-200k", "unknown-field", "flag-missing") else "error"
        add(f"import-apollo:{label}", ["import", "apollo", "ap"], tree, expect=expect)
    tree = apollo_tree()
    tree["ap/lcpersona_export.json"] = "{not json"
    add("import-apollo:manifest-corrupt", ["import", "apollo", "ap"], tree, expect="either")
    tree = apollo_tree()
    tree[f"ap/{APOLLO_FLAGS}"] = None
    add("import-apollo:flags-a-folder", ["import", "apollo", "ap"], tree)
    return c


def _yaml_bomb(key: str, depth: int, width: int) -> str:
    """``key:`` holding ``width``**``depth`` references through anchors (safe YAML, no copies)."""
    lines = [f"{key}:", "  - &a0 [" + ", ".join(["lol"] * width) + "]"]
    for d in range(1, depth):
        lines.append(f"  - &a{d} [" + ", ".join([f"*a{d - 1}"] * width) + "]")
    return "\n".join(lines) + "\n"


def _xml_bomb(root: str = "commonRoad") -> str:
    ents = ['<!ENTITY l0 "lol">'] + [f'<!ENTITY l{i} "{f"&l{i - 1};" * 10}">' for i in range(1, 10)]
    return f'<?xml version="1.0"?>\n<!DOCTYPE {root} [\n' + "\n".join(ents) + f"\n]>\n<{root}>&l9;</{root}>\n"


# ------------------------------------------------------------------------------- random mutations
def m_params(rng: random.Random, base: Base) -> Case:
    name = rng.choice(PARAM_NAMES)
    tok = rng.choice(tokens("json"))
    data = {**NORMAL_L2, name: PLACEHOLDER}
    nested = rng.random() < 0.3
    text = json_with({"params": data} if nested else data, tok.raw["json"])
    where = "nested" if nested else "flat"
    return Case(
        f"drive:params-{where}-{name}={tok.label}",
        ["drive", "--params", "p.json"],
        {"p.json": text},
        expect=param_expect(name, tok, "json"),
    )


def m_table(rng: random.Random, base: Base) -> Case:
    fmt = rng.choice(("json", "csv"))
    tok = rng.choice(tokens(fmt))
    row = rng.randrange(len(base.table["rows"]))
    name = rng.choice(PARAM_NAMES)
    expect = param_expect(name, tok, fmt)
    hosts = [h for h, (_, cheap) in TABLE_HOSTS.items() if cheap or expect == "error"]
    host = rng.choice(hosts)
    if fmt == "json":
        t = copy.deepcopy(base.table)
        t["rows"][row]["params"][name] = PLACEHOLDER
        text = json_with(t, tok.raw["json"])
    else:
        text = table_csv(base.table, (row, name), tok.raw["csv"])
    path = f"t.{fmt}"
    cmd = "export-apollo" if host == "export" else host
    return Case(
        f"{cmd}:table-{fmt}-row{row + 1}-{name}={tok.label}", TABLE_HOSTS[host][0](path), {path: text}, expect=expect
    )


def m_scenario(rng: random.Random, base: Base) -> Case:
    fmt = rng.choice(("yaml", "yaml", "toml", "json"))
    path, lo, hi, integer = rng.choice(SCENARIO_FIELDS)
    tok = rng.choice(tokens(fmt))
    v = tok.value[fmt]
    ok = in_range(v, lo, hi) and not tok.quoted and (not integer or float(v or 0).is_integer())
    sc = scenario_with(path, tok.raw[fmt])
    label = ".".join(str(p) for p in path)
    return Case(
        f"drive:scenario-{fmt}-{label}={tok.label}",
        ["drive", "--scenario", f"s.{fmt}"],
        {f"s.{fmt}": scenario_text(sc, fmt)},
        expect="either" if ok else "error",
    )


def m_design(rng: random.Random, base: Base) -> Case:
    fmt = rng.choice(("json", "csv"))
    tok = rng.choice(tokens(fmt))
    name = rng.choice(PARAM_NAMES)
    row = rng.randrange(2)
    rows = [NORMAL_L2, CONSERVATIVE_L2]
    if fmt == "json":
        data = [dict(r) for r in rows]
        data[row][name] = PLACEHOLDER  # type: ignore[assignment]
        text = json_with({"samples": data} if row else data, tok.raw["json"])
    else:
        text = design_csv(rows, (row, name), tok.raw["csv"])
    return Case(
        f"sweep:design-{fmt}-row{row}-{name}={tok.label}",
        sweep_argv("--design", "file", "--design-file", f"d.{fmt}"),
        {f"d.{fmt}": text},
        expect=param_expect(name, tok, fmt),
    )


def m_dial(rng: random.Random, base: Base) -> Case:
    style = rng.choice(("aggressive", "normal", "conservative"))
    name = rng.choice(PARAM_NAMES)
    key = rng.choice(("a", "b", "low", "high", "log", "n_samples"))
    tok = rng.choice(tokens("json"))
    d = copy.deepcopy(base.dial)
    if key == "n_samples":
        d["styles"][style]["n_samples"] = PLACEHOLDER
        v = tok.value["json"]
        ok = v is not None and not tok.quoted and float(v).is_integer() and v >= 0 and tok.label != "1e308"
        where = f"{style}.n_samples"
    else:
        d["styles"][style]["params"][name][key] = PLACEHOLDER
        ok = tok.label in ("zero", "true") if key == "log" else in_range(tok.value["json"], -1e6, 1e6)
        where = f"{style}.{name}.{key}"
    host = rng.choice(tuple(DIAL_HOSTS))
    cmd = "export-apollo" if host == "export" else host
    return Case(
        f"{cmd}:dial-{where}={tok.label}",
        DIAL_HOSTS[host]("d.json", style),
        {"d.json": json_with(d, tok.raw["json"])},
        expect="either" if ok else "error",
    )


def m_commonroad(rng: random.Random, base: Base) -> Case | None:
    if base.commonroad is None:
        return None
    site = rng.choice(tuple(CR_SITES))
    label, raw = rng.choice(CR_TOKENS)
    anchor, old, new, fine = CR_SITES[site]
    text = sub_after(base.commonroad, anchor, old, new.format(raw))
    return Case(
        f"drive:commonroad-{site}={label}",
        ["drive", "--commonroad", "c.xml"],
        {"c.xml": text},
        expect="either" if label in fine else "error",
    )


def m_net(rng: random.Random, base: Base) -> Case:
    site = rng.choice(tuple(NET_SITES))
    label, raw = rng.choice(NET_TOKENS)
    return Case(
        f"evaluate:net-{site}={label}",
        eval_argv("--net", "m.net.xml"),
        {"m.net.xml": net_with(base.net, site, raw)},
        expect="either" if label in NET_SITES[site][1] else "error",
    )


def m_apollo(rng: random.Random, base: Base) -> Case:
    rel, fld, param = rng.choice(APOLLO_FIELDS)
    fmt = "flag" if rel == APOLLO_FLAGS else "proto"
    tok = rng.choice(tokens(fmt))
    return Case(
        f"import-apollo:{fld}={tok.label}",
        ["import", "apollo", "ap"],
        apollo_tree((fld, tok.raw[fmt])),
        expect=param_expect(param, tok, fmt, quoted_ok=False),
    )


MUTATORS: tuple[Callable[[random.Random, Base], Case | None], ...] = (
    m_params,
    m_table,
    m_scenario,
    m_scenario,
    m_design,
    m_dial,
    m_commonroad,
    m_commonroad,
    m_net,
    m_apollo,
)


#: fixed cases every draw keeps (one per risk the promise names); the rest are drawn per seed
CORE: frozenset[str] = frozenset(
    {
        "classify:passenger-trailing-newline",
        "profile-reset:passenger-trailing-newline",
        "drive:passenger-trailing-newline",
        "classify:url-userinfo-no-scheme",
        "drive:url-userinfo-no-scheme",
        "rag-generate:agent-userinfo-no-scheme",
        "classify:url-bearer-env",
        "classify:url-api-key-query",
        "sweep:scheduler-userinfo",
        "presets:table-csv-field-200k",
        "sweep:design-csv-field-200k",
        "classify:input-csv-field-200k",
        "classify:input-5mb-line",
        "presets:table-hugeint-5000",
        "drive:params-hugeint-5000",
        "sweep:design-json-hugeint-5000",
        "classify:input-jsonl-hugeint-5000",
        "presets:table-kpi-hugeint",
        "presets:dial-deep-nesting",
        "presets:table-rows-empty",
        "presets:table-csv-extra-field",
        "drive:scenario-yaml-duplicate-key",
        "drive:scenario-yaml-alias-bomb-in-name",
        "drive:scenario-yaml-deep-nesting",
        "drive:scenario-yaml-python-tag",
        "drive:commonroad-no-ego-velocity",
        "drive:commonroad-billion-laughs",
        "drive:commonroad-external-entity",
        "evaluate:net-road-description",
        "evaluate:net-text",
        "evaluate:net-empty-net",
        "evaluate:net-no-passenger-lanes",
        "sweep:seed-hugeint",
        "sweep:design-json-million-and-one",
        "sweep:factorial-too-big",
        "sweep:scheduler-closed-port",
        "sweep:out-existing-file",
        "drive:out-proc",
        "evaluate:out-read-only-folder",
        "classify:output-empty-path",
        "demo:cwd-read-only",
        "import-apollo:flag-twice",
        "import-apollo:speed-conf-file-binary-nul",
        "plan:speed-nan",
        "plan:speed-hugeint",
        "classify:profile-db-garbage",
        "classify:cache-is-a-file",
        "rag-generate:agent-unreachable-userinfo",
        "drive:command-100k",
        "classify:text-control-chars",
    }
)


def generate(seed: int, n: int, base: Base) -> list[Case]:
    """``n`` distinct cases: the fixed ones (a seeded, per-command stratified sample when ``n`` is
    smaller), then seeded random one-field mutations of valid files."""
    rng = random.Random(seed)
    fixed = [*option_cases(base), *output_cases(base), *url_cases(base), *passenger_cases(base), *file_cases(base)]
    seen: set[str] = set()
    for case in fixed:
        assert case.name not in seen, f"duplicate case name {case.name}"
        seen.add(case.name)
    assert seen >= CORE or base.commonroad is None, f"unknown core cases: {sorted(CORE - seen)}"
    reserve = min(max(n // 5, 0), n)  # at least a fifth random mutations
    if len(fixed) > n - reserve:
        # round-robin over the commands; within one, over its families (the name's first word)
        queues: dict[str, list[Case]] = {}
        for cmd in sorted({cs.command for cs in fixed}):
            families: dict[str, list[Case]] = collections.defaultdict(list)
            for cs in fixed:
                if cs.command == cmd:
                    families[re.split(r"[-=]", cs.name.split(":", 1)[1])[0]].append(cs)
            groups = [g for _, g in sorted(families.items())]
            for g in groups:
                rng.shuffle(g)
            rng.shuffle(groups)
            queue: list[Case] = []
            while any(groups):
                for g in groups:
                    if g:
                        queue.append(g.pop())
            queues[cmd] = queue
        picked = [cs for cs in fixed if cs.name in CORE][: n - reserve]
        for q in queues.values():
            q[:] = [cs for cs in q if cs.name not in CORE]
        while len(picked) < n - reserve:
            for q in queues.values():
                if q and len(picked) < n - reserve:
                    picked.append(q.pop(0))
        order = {cs.name: i for i, cs in enumerate(fixed)}
        fixed = sorted(picked, key=lambda cs: order[cs.name])
    cases = list(fixed)
    names = {cs.name for cs in cases}
    attempts = 0
    while len(cases) < n and attempts < 200 * n:
        # every mutator once, then at random
        mutate = MUTATORS[attempts] if attempts < len(MUTATORS) else rng.choice(MUTATORS)
        attempts += 1
        made = mutate(rng, base)
        if made is not None and made.name not in names:
            names.add(made.name)
            cases.append(made)
    return cases


# ------------------------------------------------------------------------------------------ runner
def snapshot(root: Path) -> dict[str, tuple[str, int, int]]:
    """Every path under ``root``: (kind, size, mtime_ns) (folders: size and mtime 0)."""
    out: dict[str, tuple[str, int, int]] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = ("dir", 0, 0)
        for f in filenames:
            p = os.path.join(dirpath, f)
            st = os.lstat(p)
            out[os.path.relpath(p, root)] = ("file", st.st_size, st.st_mtime_ns)
    return out


def changes(before: dict[str, tuple[str, int, int]], after: dict[str, tuple[str, int, int]]) -> list[str]:
    out = [f"+{p}" for p in sorted(set(after) - set(before))]
    out += [f"-{p}" for p in sorted(set(before) - set(after))]
    out += [f"~{p}" for p in sorted(set(before) & set(after)) if before[p] != after[p]]
    return out


def setup(case: Case, d: Path, shared_cache: Path) -> Path:
    """Write the case's files under ``d``; the LCPERSONA_CACHE it runs with."""
    cache = shared_cache
    if case.own_cache:
        cache = d / "cache"
        cache.mkdir()
        for f in shared_cache.iterdir():
            if f.is_file() and not f.name.startswith("profiles.sqlite"):
                shutil.copy2(f, cache / f.name)
        for pattern in case.truncate:
            for f in cache.glob(pattern):
                f.write_bytes(f.read_bytes()[:10])
    for rel, content in case.files.items():
        p = d / rel
        if content is None:
            p.mkdir(parents=True, exist_ok=True)
            continue
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
    for rel, mode in case.modes.items():
        os.chmod(d / rel, mode)
    return cache


def _unlock(root: Path) -> None:
    """Make everything under ``root`` removable again (read-only folders, unreadable files)."""
    for dirpath, dirnames, filenames in os.walk(root):
        for name in (*dirnames, *filenames):
            with contextlib.suppress(OSError):
                p = os.path.join(dirpath, name)
                if not os.path.islink(p):
                    os.chmod(p, 0o755)
    with contextlib.suppress(OSError):
        os.chmod(root, 0o755)


def _read(path: Path) -> tuple[str, int]:
    size = path.stat().st_size
    with open(path, "rb") as fh:
        data = fh.read(READ_LIMIT)
    return data.decode("utf-8", errors="replace"), size


_UNCAUGHT = re.compile(r"^(Traceback \(most recent call last\)|Fatal Python error|Segmentation fault)", re.M)


def judge(case: Case, rc: int | None, out: str, err: str, changed: list[str], secret_in_files: bool) -> list[str]:
    """The case's problems (kinds of :data:`SEVERITY`), most severe first; empty when clean."""
    problems: list[str] = []
    if rc is None:
        problems.append("hang")
    if _UNCAUGHT.search(out) or _UNCAUGHT.search(err) or (rc is not None and rc < 0):
        problems.append("traceback")
    if case.secret and (case.secret in out or case.secret in err or secret_in_files):
        problems.append("secret_echoed")
    if rc is None or rc < 0:
        return problems
    if rc == 0:
        if case.expect == "error":
            problems.append("accepted")
        return problems
    if rc not in case.exits:
        problems.append("wrong_exit_code")
    lines = err.rstrip("\n").split("\n") if err.strip() else []
    if len(lines) != 1 or not lines[0].startswith("Error: "):
        problems.append("multi_line_error")
    if out.strip() and not case.allow_stdout:
        problems.append("stdout_on_error")
    if any(not any(fnmatch(ch[1:], pat) for pat in case.allow) for ch in changed):
        problems.append("wrote_files")
    return problems


@dataclass
class Runner:
    python: str
    work: Path
    cache: Path
    models: str
    timeout: float
    keep: bool
    drop_caps: bool

    def env(self, case: Case, cache: Path, d: Path) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k not in _DROPPED_ENV}
        env.update(
            PYTHONPATH=str(ROOT),
            LCPERSONA_CACHE=str(cache),
            LCPERSONA_MODELS=self.models,
            NO_PROXY="*",
            no_proxy="*",
            MPLBACKEND="Agg",
            PYTHONDONTWRITEBYTECODE="1",
            HF_HUB_OFFLINE="1",
            TRANSFORMERS_OFFLINE="1",
        )
        env.update({k: v.replace("{case}", str(d)) for k, v in case.env.items()})
        return env

    def run(self, index: int, case: Case) -> dict[str, Any]:
        slug = re.sub(r"[^A-Za-z0-9_.=-]+", "_", case.name)[:80]
        d = self.work / "cases" / f"{index:03d}-{slug}"
        logs = self.work / "logs"
        d.mkdir(parents=True)
        cache = setup(case, d, self.cache)
        before = snapshot(d)
        cmd = [self.python, "-c", _LAUNCH] if self.drop_caps else [self.python, "-m", "lcpersona"]
        out_path, err_path = logs / f"{index:03d}.out", logs / f"{index:03d}.err"
        limit = case.timeout or self.timeout
        t0 = time.monotonic()
        rc: int | None
        with open(out_path, "wb") as fo, open(err_path, "wb") as fe:
            proc = subprocess.Popen(
                [*cmd, *case.argv],
                cwd=d / case.cwd,
                env=self.env(case, cache, d),
                stdin=subprocess.DEVNULL,
                stdout=fo,
                stderr=fe,
                start_new_session=True,
            )
            try:
                rc = proc.wait(timeout=limit)
            except subprocess.TimeoutExpired:
                rc = None
            finally:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.killpg(proc.pid, signal.SIGKILL)  # the command's own process group: workers left behind
                proc.wait()
        duration = time.monotonic() - t0
        after = snapshot(d)
        changed = changes(before, after)
        secret_in_files = False
        if case.secret:
            for ch in changed:
                p = d / ch[1:]
                if ch[0] != "-" and p.is_file() and p.stat().st_size < 50 << 20:
                    with contextlib.suppress(OSError):
                        secret_in_files |= case.secret.encode() in p.read_bytes()
        out, out_size = _read(out_path)
        err, err_size = _read(err_path)
        problems = judge(case, rc, out, err, changed, secret_in_files)
        outcome = problems[0] if problems else ("ok_accepted" if rc == 0 else "ok_clean_error")
        if not self.keep:
            _unlock(d)
            shutil.rmtree(d, ignore_errors=True)
            out_path.unlink()
            err_path.unlink()
        first = next((ln for ln in err.splitlines() if ln.strip()), "")
        return {
            "index": index,
            "name": case.name,
            "command": case.command,
            "argv": [_short(a, 2000) for a in case.argv],
            "expect": case.expect,
            "exit_code": rc,
            "timed_out": rc is None,
            "duration_s": round(duration, 2),
            "outcome": outcome,
            "problems": problems,
            "stderr_first_line": first,
            "stdout": out[:20_000],
            "stdout_bytes": out_size,
            "stderr": err[:20_000],
            "stderr_bytes": err_size,
            "changed": changed,
            "secret": case.secret,
            "files": sorted(case.files),
            "env": case.env,
            "timeout_s": limit,
        }


def _short(text: str, n: int) -> str:
    """``text`` printable and at most about ``n`` characters (a long one as a head and its length)."""
    shown = text.encode("unicode_escape").decode("ascii") if any(not ch.isprintable() for ch in text) else text
    if len(shown) <= n:
        return shown
    return f"{shown[: n - 30]}...<{len(text):,} chars>"


def warm(runner: Runner) -> None:
    """Fill the run's cache once (the index, the frozen MiniLM's), before the cases share it."""
    for i, argv in enumerate((["classify", "I'm late for my flight"], ["classify", "The capital of France is Paris."])):
        d = runner.work / f"warm-{i}"
        d.mkdir()
        res = subprocess.run(
            [runner.python, "-m", "lcpersona", *argv],
            cwd=d,
            env=runner.env(Case("warm", argv), runner.cache, d),
            capture_output=True,
            text=True,
            timeout=900,
        )
        if res.returncode != 0:
            print(f"warning: warm-up {argv} exited {res.returncode}: {res.stderr.strip()[-300:]}", file=sys.stderr)


def report(records: list[dict[str, Any]]) -> str:
    """Counts per outcome and per command, then every non-clean case."""
    lines = [f"{len(records)} cases"]
    counts = collections.Counter(r["outcome"] for r in records)
    lines += ["", "outcome              cases"] + [f"  {o:<18} {counts[o]:>5}" for o in OUTCOMES if counts[o]]
    cols = [o for o in OUTCOMES if counts[o]]
    short = {o: o.replace("ok_clean_error", "clean").replace("ok_accepted", "ok_acc") for o in cols}
    lines += ["", f"{'command':<16}" + "".join(f"{short[o][:10]:>11}" for o in cols) + f"{'total':>7}"]
    by_cmd: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    for r in records:
        by_cmd[r["command"]][r["outcome"]] += 1
    for cmd in sorted(by_cmd):
        c = by_cmd[cmd]
        lines.append(f"{cmd:<16}" + "".join(f"{c[o] or '.':>11}" for o in cols) + f"{sum(c.values()):>7}")
    bad = [r for r in records if r["outcome"] not in CLEAN]
    lines += ["", f"non-clean cases: {len(bad)}"]
    for r in sorted(bad, key=lambda r: (SEVERITY.index(r["outcome"]), r["name"])):
        argv = " ".join(_short(a, 40) for a in r["argv"])
        extra = f" [{', '.join(r['problems'][1:])}]" if len(r["problems"]) > 1 else ""
        lines.append(f"  {r['outcome']:<16} {r['name']}{extra}")
        lines.append(f"      $ lcpersona {_short(argv, 150)}  (exit {r['exit_code']}, {r['duration_s']} s)")
        lines.append(f"      stderr: {_short(r['stderr_first_line'], 200) or '(none)'}")
        last = r["stderr"].strip().splitlines()[-1:] if r["stderr"].strip() else []
        if "traceback" in r["problems"] and last:
            lines.append(f"      last:   {_short(last[0], 200)}")
        if r["exit_code"] == 0 and r["stdout"].strip():
            lines.append(f"      stdout: {_short(r['stdout'].strip().splitlines()[0], 200)}")
    either = sorted(r["name"] for r in records if r["outcome"] == "ok_accepted")
    lines += ["", f"accepted where defensible (expect=either): {len(either)}", *(f"  {name}" for name in either)]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n", type=int, default=240, help="cases to generate (before --only)")
    ap.add_argument("--only", default=None, help="run only the cases whose name contains this")
    ap.add_argument("--list", action="store_true", help="print the case names and exit")
    ap.add_argument("--out", default="fuzz-out/fuzz.jsonl", help="JSONL records, one per case")
    ap.add_argument("--timeout", type=float, default=120.0, help="wall-clock limit per case [s]")
    ap.add_argument("--jobs", type=int, default=2, help="cases run at once")
    ap.add_argument("--python", default=sys.executable, help="interpreter that runs lcpersona")
    ap.add_argument("--keep", action="store_true", help="keep the case folders and logs")
    args = ap.parse_args()
    base = load_base()
    cases = generate(args.seed, args.n, base)
    if args.only:
        cases = [cs for cs in cases if args.only in cs.name]
    if args.list:
        for i, cs in enumerate(cases):
            print(f"{i:03d} {cs.expect:<6} {cs.command:<14} {cs.name}")
        print(f"{len(cases)} cases", file=sys.stderr)
        return
    if base.commonroad is None:
        print(f"note: {COMMONROAD} is missing: no CommonRoad mutations", file=sys.stderr)
    work = Path(tempfile.mkdtemp(prefix="lcpersona-fuzz-"))
    (work / "logs").mkdir()
    (work / "cache").mkdir()
    models = os.environ.get("LCPERSONA_MODELS") or str(Path.home() / ".cache" / "lcpersona")
    runner = Runner(args.python, work, work / "cache", models, args.timeout, args.keep, os.geteuid() == 0)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    print(f"{len(cases)} cases (seed {args.seed}), {args.jobs} at a time, in {work}", file=sys.stderr)
    t0 = time.monotonic()
    warm(runner)
    print(f"cache warmed in {time.monotonic() - t0:.0f} s", file=sys.stderr)
    records: list[dict[str, Any]] = []
    lock = threading.Lock()
    try:
        with open(out, "w", encoding="utf-8") as fh, ThreadPoolExecutor(max_workers=max(args.jobs, 1)) as pool:
            futures = {pool.submit(runner.run, i, cs): cs for i, cs in enumerate(cases)}
            for fut in as_completed(futures):
                rec = fut.result()
                with lock:
                    records.append(rec)
                    fh.write(json.dumps(rec) + "\n")
                    fh.flush()
                print(
                    f"[{len(records):>3}/{len(cases)}] {rec['outcome']:<16} {rec['duration_s']:>6.1f} s  {rec['name']}",
                    file=sys.stderr,
                    flush=True,
                )
    finally:
        if not args.keep:
            _unlock(work)
            shutil.rmtree(work, ignore_errors=True)
    records.sort(key=lambda r: r["index"])
    print(report(records))
    print(f"\nrecords: {out} ({time.monotonic() - t0:.0f} s)")
    sys.exit(0 if all(r["outcome"] in CLEAN for r in records) else 1)


if __name__ == "__main__":
    main()
