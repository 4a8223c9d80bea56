"""Passenger profiles: the documented steps, SQLite persistence across processes, concurrent
updates, and the three-turn session of the issue through the CLI."""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from lcpersona.cli import app
from lcpersona.errors import ProfileError
from lcpersona.intensity import derived_dial
from lcpersona.params import Style
from lcpersona.profiles import DEFAULT_STATE, ProfileStore, apply_turn

A, N, C = Style.AGGRESSIVE, Style.NORMAL, Style.CONSERVATIVE
runner = CliRunner()


@pytest.mark.parametrize(
    ("state", "kind", "delta", "after"),
    [
        ((A, 0.5), "calmer", 0.2, (A, 0.3)),
        ((A, 0.3), "more", 0.1, (A, 0.4)),
        ((A, 0.9), "livelier", 0.4, (A, 1.0)),  # the top of the style
        ((A, 0.1), "calmer", 0.2, (N, 0.5)),  # past the mild end: normal
        ((A, 0.1), "less", 0.2, (N, 0.5)),
        ((N, 0.5), "livelier", 0.1, (A, 0.0)),
        ((N, 0.5), "livelier", 0.4, (A, 0.2)),
        ((N, 0.5), "calmer", 0.2, (C, 0.0)),
        ((N, 0.5), "more", 0.2, (N, 0.7)),
        ((N, 0.1), "less", 0.2, (N, 0.0)),  # normal stays normal
        ((C, 0.5), "livelier", 0.2, (C, 0.3)),
        ((C, 0.5), "calmer", 0.4, (C, 0.9)),
        ((C, 0.5), "more", 0.2, (C, 0.7)),  # more conservative
        ((C, 0.1), "livelier", 0.2, (N, 0.5)),
        ((C, 0.7), "keep", 0.0, (C, 0.7)),
    ],
)
def test_turns_move_the_profile_by_the_documented_steps(
    state: tuple[Style, float], kind: str, delta: float, after: tuple[Style, float]
) -> None:
    assert apply_turn(state[0], state[1], kind, delta) == (after[0], pytest.approx(after[1]))


def test_a_request_sets_the_interpreted_intensity(tmp_path: Path) -> None:
    env = {"LCPERSONA_CACHE": str(tmp_path)}
    cases = [("cat", "Drive extremely carefully.", "conservative", 0.9),
             ("dan", "I'm late for my flight.", "aggressive", 0.5)]  # fmt: skip
    for who, text, style, x in cases:
        res = runner.invoke(app, ["classify", text, "--passenger", who, "--json"], env=env)
        assert res.exit_code == 0, res.output
        out = json.loads(res.stdout)
        assert out["passenger"]["turn"]["kind"] == "request" and out["intensity"] == pytest.approx(x)
        assert out["passenger"]["after"] == {"style": style, "intensity": pytest.approx(x)}
    with ProfileStore(tmp_path / "profiles.sqlite") as store:
        # the finer X is kept; without one a request takes its level's position; out of range is clipped
        assert store.record("eve", "x", "request", style="aggressive", level="L1", intensity=0.1).after == (
            "aggressive", pytest.approx(0.1))  # fmt: skip
        assert store.record("eve", "x", "request", style="aggressive", level="L3").after == ("aggressive", 0.8)
        assert store.record("eve", "x", "request", style="aggressive", intensity=1.7).after == ("aggressive", 1.0)


def test_store_records_resets_and_refuses_bad_input(tmp_path: Path) -> None:
    db = tmp_path / "p.sqlite"
    with ProfileStore(db) as store:
        assert store.get("bob") is None and store.state("bob") == DEFAULT_STATE
        store.record("bob", "I'm in a hurry", "request", style="aggressive", level="L3")
        e = store.record("bob", "too abrupt", "calmer", step="n", delta=0.2)
        assert e.before == ("aggressive", 0.8) and e.after == ("aggressive", pytest.approx(0.6))
        prof = store.get("bob")
        assert prof is not None and (prof.style, prof.intensity) == (A, pytest.approx(0.6))
        assert [h.kind for h in prof.history] == ["request", "calmer"]
        with pytest.raises(ProfileError, match=r"^Bad passenger id 'a b'; allowed: 1-64 letters"):
            store.state("a b")
        with pytest.raises(ProfileError, match="Unknown turn kind 'faster'"):
            store.record("bob", "x", "faster", delta=0.1)
        assert len(store.get("bob").history) == 2  # type: ignore[union-attr]  # the refused turn left nothing
        assert store.reset("bob") is True and store.reset("bob") is False and store.get("bob") is None
    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"not a database" * 100)
    with pytest.raises(ProfileError, match=r"bad.sqlite: not a profile database"):
        ProfileStore(bad)


def _hammer(db: str, n: int) -> None:
    with ProfileStore(db) as store:
        for _ in range(n):
            store.record("shared", "a bit more", "more", step="s", delta=0.01)


def test_two_processes_updating_one_passenger_lose_no_turn(tmp_path: Path) -> None:
    db = str(tmp_path / "p.sqlite")
    with ProfileStore(db) as store:
        store.record("shared", "calm", "request", style="conservative", level="L1")  # 0.2
    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=_hammer, args=(db, 20)) for _ in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    with ProfileStore(db) as store:
        prof = store.get("shared")
    assert prof is not None and len(prof.history) == 41
    assert prof.intensity == pytest.approx(0.6)  # 0.2 + 40 x 0.01, every turn applied once


@pytest.mark.slow
def test_the_three_turn_session_and_a_fresh_process_reads_it_back(tmp_path: Path) -> None:
    env = {"LCPERSONA_CACHE": str(tmp_path)}
    seen = []
    for text in ("I'm in a hurry", "too abrupt", "a bit more"):
        res = runner.invoke(app, ["classify", text, "--passenger", "alice", "--json"], env=env)
        assert res.exit_code == 0, res.output
        seen.append(json.loads(res.stdout)["passenger"])
    assert seen[0]["turn"]["kind"] == "request" and seen[0]["after"] == {"style": "aggressive", "intensity": 0.5}
    assert seen[1]["turn"] == {"kind": "calmer", "step": "n", "delta": 0.2, "confidence": seen[1]["turn"]["confidence"]}
    assert seen[1]["after"] == {"style": "aggressive", "intensity": pytest.approx(0.3)}
    assert seen[2]["turn"]["kind"] == "more" and seen[2]["turn"]["delta"] == 0.1
    assert seen[2]["after"] == {"style": "aggressive", "intensity": pytest.approx(0.4)}
    out = subprocess.run(
        [sys.executable, "-m", "lcpersona", "profile", "show", "alice", "--json"],
        env={**os.environ, **env}, capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    prof = json.loads(out.stdout)
    assert (prof["style"], prof["intensity"], prof["turns"]) == ("aggressive", pytest.approx(0.4), 3)
    assert [h["text"] for h in prof["history"]] == ["I'm in a hurry", "too abrupt", "a bit more"]
    assert prof["history"][0]["interpretation"]["style"] == "aggressive"
    # a drive of the passenger uses the dial at the stored intensity
    res = runner.invoke(app, ["drive", "--passenger", "alice", "--json"], env=env)
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["params"] == derived_dial().params("aggressive", 0.4).to_dict() and data["intensity"] == pytest.approx(
        0.4
    )
    res = runner.invoke(app, ["profile", "reset", "alice"], env=env)
    assert res.exit_code == 0 and res.stdout.strip() == "passenger alice: profile deleted"
    res = runner.invoke(app, ["profile", "show", "alice"], env=env)
    assert res.exit_code == 2
    assert res.stderr.strip() == "Error: No profile for passenger 'alice'; a command with --passenger alice starts one."


def test_passenger_conflicts_are_one_line(tmp_path: Path) -> None:
    env = {"LCPERSONA_CACHE": str(tmp_path)}
    res = runner.invoke(app, ["drive", "--passenger", "p1", "--intensity", "0.3"], env=env)
    assert res.exit_code == 2
    assert res.stderr.strip() == (
        "Error: --passenger and --intensity exclude each other: the passenger's profile gives the style and intensity."
    )
    res = runner.invoke(app, ["classify", "--passenger", "p1", "--input", str(tmp_path / "x.txt")], env=env)
    assert res.exit_code == 2 and "--passenger takes one command at a time" in res.stderr
