"""Every CLI command fed malformed files, bytes and values: no traceback, exit code 2, one line on
stderr naming the problem, nothing on stdout. Runs the real entry point (``lcpersona.cli.run``)."""

from __future__ import annotations

import json
import random
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from lcpersona.cli import run
from lcpersona.params import PAPER_TABLE

Case = tuple[str, Callable[[Path], list[str]], str]


def _file(tmp: Path, name: str, content: bytes) -> str:
    p = tmp / name
    p.write_bytes(content)
    return str(p)


BINARY = bytes(range(256)) * 4
LATIN1 = "vitesse élevée, s'il vous plaît\n".encode("latin-1")
_P = PAPER_TABLE[("normal", "L2")].to_dict()


def _params(**over: object) -> bytes:
    return json.dumps({**_P, **over}).encode()


def _scenario(body: str) -> bytes:
    return body.encode()


SCENARIO_OK_HEAD = "ego: {lane: 0, s: 0, speed_kmh: 100}\n"


def _sparse(path: Path, size: int) -> str:
    with open(path, "wb") as fh:
        fh.truncate(size)  # a sparse file: no disk used
    return str(path)


def _dial(**line: object) -> bytes:
    from lcpersona.intensity import derived_dial

    data = json.loads(json.dumps(derived_dial().to_dict()))
    first = next(iter(data["styles"].values()))["params"]["w_s"]
    first.update(line)
    return json.dumps(data).encode()


def _big_int_table() -> bytes:
    rows = [{"style": s.value, "level": lv.value, "params": p.to_dict()} for (s, lv), p in PAPER_TABLE.items()]
    rows[0]["params"]["w_s"] = int("9" * 400)
    return json.dumps({"rows": rows}).encode()


LONG_FIELD = "x" * 200_000  # the csv module's field limit is 131,072 characters
HUGE = "9" * 400
_CSV_HEAD = "style,level," + ",".join(_P) + "\n"
_CSV_ROW = "normal,L2," + ",".join(str(v) for v in _P.values()) + "\n"


# fmt: off
CASES: list[Case] = [
    # ---------------------------------------------------------------- presets
    ("binary table", lambda t: ["presets", "--table", _file(t, "t.csv", BINARY)], "is a binary file"),
    ("latin-1 table", lambda t: ["presets", "--table", _file(t, "t.csv", LATIN1)], "is not UTF-8 text"),
    ("binary json table", lambda t: ["presets", "--table", _file(t, "t.json", BINARY)], "is a binary file"),
    ("empty table", lambda t: ["presets", "--table", _file(t, "t.json", b"")], "is empty"),
    ("table is a folder", lambda t: ["presets", "--table", str(t / "dir.json")], "it is a folder"),
    ("table wrong json", lambda t: ["presets", "--table", _file(t, "t.json", b"[1, 2]")], "'rows' list"),
    ("table 400-digit integer", lambda t: ["presets", "--table", _file(t, "t.json", _big_int_table())],
     "must be a float; too large for a float. Got an integer of 400 digits instead."),
    ("table 5000-digit integer", lambda t: ["presets", "--table", _file(t, "t.json", b'{"rows": [' + b"9" * 5000
                                                                       + b"]}")], "Exceeds the limit (4300 digits)"),
    ("table csv long field", lambda t: ["presets", "--table", _file(t, "t.csv", (_CSV_HEAD + "normal,L2,"
                                                                                 + LONG_FIELD).encode())],
     "line 2: not a valid CSV (a field is longer than 131,072 characters)"),
    ("table csv huge number", lambda t: ["presets", "--table", _file(t, "t.csv", (_CSV_HEAD + _CSV_ROW.replace(
        "normal,L2,0.", "normal,L2," + HUGE + ".", 1)).encode())], "Got inf instead."),
    ("table duplicate key", lambda t: ["presets", "--table", _file(t, "t.json", b'{"rows": [], "rows": []}')],
     "not valid JSON (duplicate key 'rows')"),
    ("table over 512 MiB", lambda t: ["presets", "--table", _sparse(t / "t.json", 600 << 20)],
     "has 600 MiB; at most 512 MiB are read."),
    ("table no rows", lambda t: ["presets", "--table", _file(t, "t.json", b'{"rows": []}')], "has no rows"),
    ("table csv extra field", lambda t: ["presets", "--table", _file(t, "t.csv", (_CSV_HEAD + _CSV_ROW.rstrip()
                                                                                 + ",7\n").encode())],
     "line 2: 15 fields; the header names 14."),
    ("dial nested", lambda t: ["presets", "--intensity", "--dial", _file(t, "d.json", b"[" * 100_000)],
     "not valid JSON (nested too deeply)"),
    ("dial line overflow", lambda t: ["presets", "--intensity", "--dial", _file(t, "d.json", _dial(b=1e13))],
     "'b' must be a finite number within 1e12"),
    ("dial quoted number", lambda t: ["presets", "--intensity", "--dial", _file(t, "d.json", _dial(a="1.0"))],
     "'a' must be a number; a quoted string"),
    # ------------------------------------------------------------------- plan
    ("nan speed", lambda t: ["plan", "--speed", "nan"], "Invalid value for '--speed'"),
    ("inf speed", lambda t: ["plan", "--speed", "inf"], "Invalid value for '--speed'"),
    ("negative speed", lambda t: ["plan", "--speed", "-35"], "Invalid value for '--speed'"),
    ("unknown option", lambda t: ["plan", "--velocity", "3"], "No such option: --velocity"),
    ("bad level", lambda t: ["plan", "--level", "L9"], "Unknown level 'L9'"),
    ("nan speed says nan", lambda t: ["plan", "--speed", "nan"], "nan is not a finite number; allowed: a finite "
                                                                  "number in [1, 60]."),
    # ------------------------------------------------------------------ drive
    ("params bool", lambda t: ["drive", "--params", _file(t, "p.json", _params(w_s=True))], "'w_s' parameter"),
    ("params nan", lambda t: ["drive", "--params", _file(t, "p.json", _params(w_l="nan"))], "'w_l' parameter"),
    ("params 400-digit integer", lambda t: ["drive", "--params", _file(t, "p.json", _params(w_v=int(HUGE)))],
     "'w_v' parameter of StyleParams must be a float; too large for a float"),
    ("params quoted number", lambda t: ["drive", "--params", _file(t, "p.json", _params(w_s="1.0"))],
     "'w_s' parameter of StyleParams must be a float; a quoted string is not a number"),
    ("params 1e300", lambda t: ["drive", "--params", _file(t, "p.json", _params(w_v=1e300))],
     "'w_v' parameter of StyleParams must be a float in the range [0.1, 3000] or 0. Got 1e+300 instead."),
    ("params 1e-300", lambda t: ["drive", "--params", _file(t, "p.json", _params(w_dddl=1e-300))],
     "'w_dddl' parameter of StyleParams must be a float in the range [30, 5e+06] or 0. Got 1e-300 instead."),
    ("params no curvature weight", lambda t: ["drive", "--params", _file(t, "p.json", _params(w_ddl=0, w_dddl=0))],
     "'w_ddl' and 'w_dddl' parameters of StyleParams cannot both be 0"),
    ("params NaN literal", lambda t: ["drive", "--params", _file(t, "p.json", re.sub(
        rb'"w_s": [0-9.]+', b'"w_s": NaN', _params()))],
     "not valid JSON (NaN is not a JSON number)"),
    ("drive table 400 digits", lambda t: ["drive", "--table", _file(t, "t.json", _big_int_table())],
     "Got an integer of 400 digits instead."),
    ("scenario huge length", lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
        f"road: {{length: {HUGE}}}\n" + SCENARIO_OK_HEAD))], "'road.length' must be a number in [100, 1e+06]. "
                                                              "Got an integer of 400 digits instead."),
    ("scenario huge lanes", lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
        f"road: {{lanes: {HUGE}}}\n" + SCENARIO_OK_HEAD))], "'road.lanes' must be an integer in [1, 8]"),
    ("scenario hex duration", lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
        "duration: 0x14\n" + SCENARIO_OK_HEAD))], "'duration' must be a number in [1, 3600]. Got '0x14' instead."),
    ("scenario duplicate key", lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
        "duration: 20\n" + SCENARIO_OK_HEAD + "duration: 30\n"))], "duplicate key 'duration' (first on line 1)"),
    ("scenario yes is not a bool", lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
        "ego: {lane: 0, s: 0, speed_kmh: no}\n"))], "'ego.speed_kmh' must be a number in [0, 250]. Got 'no' instead."),
    ("scenario 200k-digit integer", lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
        "duration: " + "9" * 200_000 + "\n" + SCENARIO_OK_HEAD))], "an integer of 200,000 digits is too long"),
    ("toml 200k-digit integer", lambda t: ["drive", "--scenario", _file(t, "s.toml", _scenario(
        "duration = " + "9" * 200_000 + "\n"))], "not a valid TOML file (Exceeds the limit (4300 digits)"),
    ("scenario name is a list", lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
        "name: &a [[x, x], [x, x]]\n" + SCENARIO_OK_HEAD))], "'name' must be a string of 1 to 200 characters"),
    ("scenario name is a mapping", lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
        "name: {a: 1}\n" + SCENARIO_OK_HEAD))], "'name' must be a string of 1 to 200 characters"),
    ("params binary", lambda t: ["drive", "--params", _file(t, "p.json", BINARY)], "is a binary file"),
    ("params latin-1", lambda t: ["drive", "--params", _file(t, "p.json", LATIN1)], "is not UTF-8 text"),
    ("scenario binary", lambda t: ["drive", "--scenario", _file(t, "s.yaml", BINARY)], "is a binary file"),
    ("scenario empty", lambda t: ["drive", "--scenario", _file(t, "s.yaml", b"\n")], "is empty"),
    ("scenario not yaml", lambda t: ["drive", "--scenario", _file(t, "s.yaml", b"a: [1, 2\n")], "not a valid YAML"),
    ("scenario bad suffix", lambda t: ["drive", "--scenario", _file(t, "s.txt", b"x")], "unsupported scenario"),
    (
        "scenario overlap",
        lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
            SCENARIO_OK_HEAD + "traffic: [{lane: 0, s: 60, speed_kmh: 80}, {lane: 0, s: 62, speed_kmh: 80}]\n"))],
        "overlap at the start",
    ),
    (
        "car on the ego",
        lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
            SCENARIO_OK_HEAD + "traffic: [{lane: 0, s: 1, speed_kmh: 80}]\n"))],
        "vehicles the ego and 'V1' overlap",
    ),
    (
        "scenario bool",
        lambda t: ["drive", "--scenario", _file(t, "s.yaml", _scenario(
            "ego: {lane: 0, s: 0, speed_kmh: true}\n"))],
        "'ego.speed_kmh' must be a number",
    ),
    ("out under /proc", lambda t: ["drive", "--out", "/proc/lcpersona/x"], "cannot create the output folder"),
    ("out is a file", lambda t: ["drive", "--out", _file(t, "f", b"x")], "is an existing file, not a folder"),
    (
        "llm backend bad url",
        lambda t: ["drive", "--command", "hurry", "--backend", "openai", "--base-url", "http://[::1"],
        "is not a valid URL",
    ),
    # ------------------------------------------------------------------ sweep
    ("design binary", lambda t: ["sweep", "--design", "file", "--design-file", _file(t, "d.csv", BINARY),
                                 "--out", str(t / "o")], "is a binary file"),
    ("design latin-1", lambda t: ["sweep", "--design", "file", "--design-file", _file(t, "d.csv", LATIN1),
                                  "--out", str(t / "o")], "is not UTF-8 text"),
    ("design empty", lambda t: ["sweep", "--design", "file", "--design-file", _file(t, "d.json", b""),
                                "--out", str(t / "o")], "is empty"),
    ("design 400-digit integer", lambda t: ["sweep", "--design", "file", "--design-file", _file(
        t, "d.json", json.dumps([{**_P, "w_a": int(HUGE)}]).encode()), "--out", str(t / "o")],
     "sample 0: The 'w_a' parameter of StyleParams must be a float; too large for a float"),
    ("design quoted number", lambda t: ["sweep", "--design", "file", "--design-file", _file(
        t, "d.json", json.dumps([{**_P, "w_a": "0.5"}]).encode()), "--out", str(t / "o")], "a quoted string"),
    ("design csv long field", lambda t: ["sweep", "--design", "file", "--design-file", _file(
        t, "d.csv", (",".join(_P) + "\n" + LONG_FIELD + "\n").encode()), "--out", str(t / "o")],
     "line 2: not a valid CSV (a field is longer than 131,072 characters)"),
    ("unreachable scheduler leaves no store", lambda t: ["sweep", "--n", "1", "--out", str(t / "o"),
                                                         "--scheduler", "::nonsense::"], "bad Dask scheduler"),
    ("design csv extra field", lambda t: ["sweep", "--design", "file", "--design-file", _file(
        t, "d.csv", (",".join(_P) + "\n" + ",".join(str(v) for v in _P.values()) + ",1\n").encode()),
        "--out", str(t / "o")], "line 2: 13 fields; the header names 12."),
    ("scheduler password", lambda t: ["sweep", "--n", "1", "--out", str(t / "o"), "--scheduler",
                                      "tcp://bob:hunter2@127.0.0.1:9 x"], "bad Dask scheduler address"),
    ("huge factorial", lambda t: ["sweep", "--design", "factorial", "--factors",
                                  "w_s,w_v,w_a,w_j,a_min,a_max,w_l,w_dl,w_ddl,w_dddl,delta_adc,dl_max",
                                  "--out", str(t / "o")], "at most 1,000,000 are allowed"),
    ("huge n", lambda t: ["sweep", "--n", "50000000", "--out", str(t / "o")], "Invalid value for '--n'"),
    ("unknown factor", lambda t: ["sweep", "--design", "factorial", "--factors", "w_q", "--out", str(t / "o")],
     "Unknown parameter(s) w_q"),
    ("sweep out is a file", lambda t: ["sweep", "--n", "1", "--out", _file(t, "f", b"x")], "not a folder"),
    ("sweep out in /proc", lambda t: ["sweep", "--n", "1", "--out", "/proc/lcp/x"], "cannot create"),
    ("bad scheduler", lambda t: ["sweep", "--n", "1", "--out", str(t / "o"), "--scheduler", "::nonsense::"],
     "bad Dask scheduler address"),
    # --------------------------------------------------------------- classify
    ("input binary", lambda t: ["classify", "--input", _file(t, "c.txt", BINARY)], "is a binary file"),
    ("input latin-1", lambda t: ["classify", "--input", _file(t, "c.txt", LATIN1)], "is not UTF-8 text"),
    ("input empty", lambda t: ["classify", "--input", _file(t, "c.txt", b"")], "is empty"),
    ("input blank lines", lambda t: ["classify", "--input", _file(t, "c.txt", b"\n \n")], "is empty"),
    ("input jsonl garbage", lambda t: ["classify", "--input", _file(t, "c.jsonl", b"{oops\n")],
     "not valid JSON (line 1"),
    ("input missing", lambda t: ["classify", "--input", str(t / "none.txt")], "No such file or directory"),
    ("output in /proc", lambda t: ["classify", "--input", _file(t, "c.txt", b"hurry up\n"), "--output",
                                   "/proc/lcp/out.jsonl"], "does not exist"),
    ("empty output path", lambda t: ["classify", "--input", _file(t, "c.txt", b"hurry up\n"), "--output", ""],
     "--output is empty; give a file path"),
    ("output is a folder", lambda t: ["classify", "--input", _file(t, "c.txt", b"hurry up\n"), "--output",
                                      str(t / "dir.json")], "is an existing folder"),
    ("bad base url", lambda t: ["classify", "hurry", "--backend", "openai", "--base-url", "http://[::1"],
     "is not a valid URL"),
    ("url with password", lambda t: ["classify", "hurry", "--backend", "openai", "--base-url",
                                     "http://bob:hunter2@host:99999/v1"], "http://***@host:99999/v1"),
    ("unknown backend", lambda t: ["classify", "hurry", "--backend", "gpt"], "Unknown backend 'gpt'"),
    ("nan timeout", lambda t: ["classify", "hurry", "--timeout", "nan"], "Invalid value for '--timeout'"),
    ("empty command", lambda t: ["classify", "   "], "The command is empty"),
    ("command too long", lambda t: ["classify", "hurry " * 400], "The command has 2,400 characters; at most 1,000"),
    ("10 MB command in a file", lambda t: ["classify", "--input", _file(t, "c.txt", b"go " * 3_500_000)],
     "c.txt line 1: The command has 10,500,000 characters; at most 1,000 are allowed"),
    ("csv command long field", lambda t: ["classify", "--input", _file(t, "c.csv", ("text\n" + LONG_FIELD).encode())],
     "line 2: not a valid CSV (a field is longer than 131,072 characters)"),
    ("passenger id with a newline", lambda t: ["classify", "--passenger", "ann\n", "hurry"],
     "Bad passenger id 'ann\\n'"),
    ("profile show id with a newline", lambda t: ["profile", "show", "ann\n"], "Bad passenger id 'ann\\n'"),
    ("profile reset id with a newline", lambda t: ["profile", "reset", "ann\n"], "Bad passenger id 'ann\\n'"),
    ("password without a scheme", lambda t: ["classify", "hurry", "--backend", "openai", "--base-url",
                                             "bob:hunter2@host:8080"], "'***@host:8080' is not a valid URL"),
    ("drive password without a scheme", lambda t: ["drive", "--command", "hurry", "--backend", "openai",
                                                   "--base-url", "bob:hunter2@host:8080"], "'***@host:8080'"),
    # ------------------------------------------------------------------- eval
    ("no sets", lambda t: ["accuracy", "--sets", ",", "--out", str(t / "e")], "names no set"),
    ("no modes", lambda t: ["accuracy", "--modes", " , ", "--out", str(t / "e")], "names no mode"),
    ("unknown set leaves no folder", lambda t: ["accuracy", "--sets", "foo", "--out", str(t / "e" / "f")],
     "Unknown evaluation set 'foo'"),
    ("eval out is a file", lambda t: ["accuracy", "--out", _file(t, "f", b"x")], "is an existing file"),
    # -------------------------------------------------------------------- rag
    ("export into /proc", lambda t: ["rag", "export", "--out", "/proc/lcp/r.jsonl"], "does not exist"),
    ("export onto a folder", lambda t: ["rag", "export", "--out", str(t / "dir.json")], "is an existing folder"),
    ("agent password", lambda t: ["rag", "generate", "--question-agent", "openai:m@bob:hunter2@host:9",
                                  "--answer-agent", "openai:m@http://h", "--validation-agent", "openai:m@http://h",
                                  "--out", str(t / "g")], "'***@host:9' is not a valid URL"),
    ("bad agent", lambda t: ["rag", "generate", "--question-agent", "gpt4", "--answer-agent", "openai:m@http://h",
                             "--validation-agent", "openai:m@http://h", "--out", str(t / "g")], "Bad agent 'gpt4'"),
    ("agent bad url", lambda t: ["rag", "generate", "--question-agent", "openai:m@http://[::1", "--answer-agent",
                                 "openai:m@http://h", "--validation-agent", "openai:m@http://h",
                                 "--out", str(t / "g")], "is not a valid URL"),
    ("generate out is a file", lambda t: ["rag", "generate", "--question-agent", "openai:m@http://h",
                                          "--answer-agent", "openai:m@http://h", "--validation-agent",
                                          "openai:m@http://h", "--out", _file(t, "f", b"x")], "not a folder"),
]
# fmt: on


@pytest.mark.parametrize(("name", "argv", "needle"), CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_exit_2(
    name: str, argv: Callable[[Path], list[str]], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "dir.json").mkdir()
    args = argv(tmp_path)
    before = _tree(tmp_path)
    code = run(args)
    out, err = capsys.readouterr()
    assert _tree(tmp_path) == before, "a failed command wrote or changed files"
    assert code == 2, (out, err)
    assert "Traceback" not in out + err
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), err
    assert needle in lines[0], lines[0]
    assert "hunter2" not in err


def _tree(root: Path) -> dict[str, tuple[bool, int, int]]:
    return {str(p.relative_to(root)): (p.is_dir(), p.stat().st_size, p.stat().st_mtime_ns) for p in root.rglob("*")}


def test_random_bytes_never_give_a_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rng = random.Random(0)
    for i in range(30):
        blob = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
        suffix = rng.choice([".json", ".csv", ".yaml", ".toml", ".txt", ".jsonl"])
        path = _file(tmp_path, f"f{i}{suffix}", blob)
        for argv in (
            ["presets", "--table", path],
            ["drive", "--params", path],
            ["drive", "--scenario", path],
            ["sweep", "--design", "file", "--design-file", path, "--out", str(tmp_path / "o")],
        ):
            code = run(argv)
            out, err = capsys.readouterr()
            assert code == 2 and out == "" and "Traceback" not in err, (argv, err)
            assert len(err.strip().splitlines()) == 1 and err.startswith("Error: "), (argv, err)
