"""Interpretation paths that must fail loudly or recover: unreachable agents stay pending, a torn
JSONL line is redone, a damaged or unwritable index cache is rebuilt, fallback only on request,
credentials never echoed."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import httpx
import pytest
from typer.testing import CliRunner

from lcpersona.cli import app
from lcpersona.errors import LLMError
from lcpersona.interpret.llm.backends import OpenAIBackend
from lcpersona.interpret.llm.generate import Generator, configurations
from lcpersona.interpret.model.classifier import EmbeddedClassifier
from lcpersona.interpret.retrieval.dataset import load_rag_dataset
from lcpersona.interpret.retrieval.embedder import embedder_tag
from lcpersona.interpret.retrieval.index import RagIndex

runner = CliRunner()


def dead_url() -> str:
    """A loopback URL nothing listens on (connection refused)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    return f"http://127.0.0.1:{port}/v1"


def test_unreachable_agents_leave_every_configuration_pending(embedded: EmbeddedClassifier, tmp_path: Path) -> None:
    agent = OpenAIBackend(dead_url(), "m", timeout=2, retries=0)
    gen = Generator([agent], agent, agent, embedded.embedder)
    configs = configurations(3, seed=0)
    counts = gen.run(configs, tmp_path)
    assert counts == {"accepted": 0, "ambiguous": 0, "rejected": 0, "failed": 3, "skipped": 0}
    failed = [json.loads(x) for x in (tmp_path / "failed.jsonl").read_text().splitlines()]
    assert [r["config"] for r in failed] == [0, 1, 2] and all("cannot connect" in r["error"] for r in failed)
    again = gen.run(configs, tmp_path)  # nothing was marked done: all three are tried again
    assert again["failed"] == 3 and again["skipped"] == 0
    agent.close()


def test_a_torn_last_line_is_dropped_and_its_configuration_redone(embedded: EmbeddedClassifier, tmp_path: Path) -> None:
    whole = {"config": 0, "text": "floor it", "outcome": "accepted", "style": "aggressive"}
    (tmp_path / "accepted.jsonl").write_text(json.dumps(whole) + "\n" + '{"config": 1, "text": "gen')
    agent = OpenAIBackend(dead_url(), "m", timeout=2, retries=0)
    counts = Generator([agent], agent, agent, embedded.embedder).run(configurations(2, seed=0), tmp_path)
    assert counts["skipped"] == 1 and counts["failed"] == 1  # config 1 was redone (and failed: no server)
    assert (tmp_path / "accepted.jsonl").read_text() == json.dumps(whole) + "\n"
    agent.close()


def test_a_damaged_line_in_the_middle_is_an_error(embedded: EmbeddedClassifier, tmp_path: Path) -> None:
    from lcpersona.errors import RagError

    (tmp_path / "accepted.jsonl").write_text('{"config": 0}\nnot json\n{"config": 2}\n')
    agent = OpenAIBackend(dead_url(), "m", timeout=2, retries=0)
    with pytest.raises(RagError, match=r"accepted.jsonl line 2: not a generation record"):
        Generator([agent], agent, agent, embedded.embedder).run(configurations(3), tmp_path)
    agent.close()


def test_cli_generate_exits_non_zero_when_agents_fail(embedded: EmbeddedClassifier, tmp_path: Path) -> None:
    url = dead_url()
    spec = f"openai:m@{url}"
    res = runner.invoke(
        app, ["rag", "generate", "--question-agent", spec, "--answer-agent", spec, "--validation-agent", spec,
              "--n", "2", "--out", str(tmp_path), "--timeout", "2", "--json"],
    )  # fmt: skip
    assert res.exit_code == 1
    assert json.loads(res.stdout)["failed"] == 2
    assert "Error: 2 of 2 configuration(s) failed" in res.stderr and "they stay pending" in res.stderr


def test_a_truncated_index_cache_is_rebuilt(embedded: EmbeddedClassifier, tmp_path: Path) -> None:
    items = load_rag_dataset()
    first = RagIndex.load_or_build(items, embedded.embedder, tmp_path)
    assert first.rebuilt
    faiss_file = tmp_path / f"rag_index-{embedder_tag(embedded.embedder)}.faiss"
    faiss_file.write_bytes(faiss_file.read_bytes()[:1000])  # torn
    second = RagIndex.load_or_build(items, embedded.embedder, tmp_path)
    assert second.rebuilt and second.vectors.shape == first.vectors.shape
    third = RagIndex.load_or_build(items, embedded.embedder, tmp_path)
    assert not third.rebuilt  # the rebuilt cache is whole again
    assert float(abs(third.vectors - first.vectors).max()) < 1e-6


def test_an_unwritable_cache_still_classifies(embedded: EmbeddedClassifier) -> None:
    idx = RagIndex.load_or_build(load_rag_dataset()[:20], embedded.embedder, "/proc/lcpersona-cache")
    assert idx.rebuilt and len(idx.items) == 20


def test_drive_command_with_a_dead_llm_fails_unless_fallback_is_asked(index_dir: Path) -> None:
    env = {"LCPERSONA_CACHE": str(index_dir)}
    url = dead_url()
    base = ["drive", "--command", "I'm late for my flight", "--backend", "openai", "--base-url", url]
    res = runner.invoke(app, base, env=env)
    assert res.exit_code == 2
    assert res.stderr.strip().startswith("Error: openai:default@") and "cannot connect" in res.stderr
    assert res.stderr.strip().count("\n") == 0
    res = runner.invoke(app, [*base, "--fallback"], env=env)
    assert res.exit_code == 0, res.output
    lines = res.stdout.splitlines()
    assert lines[0].startswith('"I\'m late for my flight" -> aggressive')
    assert lines[1].startswith(f"  (fell back from openai:default@{url}")


def test_credentials_in_urls_and_server_bodies_are_masked() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        return httpx.Response(401, text='{"error": "invalid api_key=sk-live-abcdef123456 for user"}')

    backend = OpenAIBackend("http://bob:hunter2@127.0.0.1:9/v1", "m", transport=httpx.MockTransport(handler))
    assert backend.id == "openai:m@http://***@127.0.0.1:9/v1"
    with pytest.raises(LLMError) as info:
        backend.chat([{"role": "user", "content": "hi"}])
    text = f"{info.value} {info.value.cause}"
    assert "hunter2" not in text and "abcdef123456" not in text
    assert "HTTP 401" in text and "api_key=***" in text
