"""LLM backends: error paths (server down, timeout, non-JSON answers, rejected requests) on real
sockets where possible and httpx's MockTransport where a misbehaving server is needed."""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Iterator

import httpx
import pytest

from lcpersona.errors import LLMError
from lcpersona.interpret.llm.backends import OllamaBackend, OpenAIBackend
from lcpersona.interpret.llm.classifier import LLMClassifier
from lcpersona.interpret.llm.prompts import ANSWER_SCHEMA, build_messages, parse_answer
from lcpersona.interpret.model.classifier import EmbeddedClassifier


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture()
def silent_server() -> Iterator[int]:
    """A real socket that accepts connections and never answers."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    port = int(srv.getsockname()[1])
    conns: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conns.append(srv.accept()[0])
            except TimeoutError:
                continue
            except OSError:
                return

    t = threading.Thread(target=accept, daemon=True)
    t.start()
    yield port
    stop.set()
    t.join(timeout=2)
    for c in conns:
        c.close()
    srv.close()


def chat_reply(content: str) -> httpx.MockTransport:
    def handler(request: httpx.Request) -> httpx.Response:
        return httpx.Response(200, json={"choices": [{"message": {"role": "assistant", "content": content}}]})

    return httpx.MockTransport(handler)


def test_server_down_is_an_llm_error_after_retries() -> None:
    b = OpenAIBackend(f"http://127.0.0.1:{free_port()}/v1", "m", retries=2, backoff=0.01)
    t0 = time.perf_counter()
    with pytest.raises(LLMError) as info:
        b.chat([{"role": "user", "content": "hi"}])
    assert info.value.backend == b.id
    assert "cannot connect" in info.value.cause and "(after 3 attempts)" in str(info.value)
    assert time.perf_counter() - t0 < 5


def test_timeout_on_a_silent_server(silent_server: int) -> None:
    b = OpenAIBackend(f"http://127.0.0.1:{silent_server}/v1", "m", timeout=0.3, retries=1, backoff=0.01)
    t0 = time.perf_counter()
    with pytest.raises(LLMError, match=r"timed out after 0.3 s \(after 2 attempts\)"):
        b.chat([{"role": "user", "content": "hi"}])
    assert 0.5 <= time.perf_counter() - t0 < 5


def test_non_json_answer_gets_one_repair_then_a_clear_error(embedded: EmbeddedClassifier) -> None:
    calls = []

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(json.loads(request.content))
        return httpx.Response(200, json={"choices": [{"message": {"content": "I think it is fast, probably."}}]})

    b = OpenAIBackend("http://llm.test/v1", "m", transport=httpx.MockTransport(handler), schema_format="json_object")
    clf = LLMClassifier(b, index=embedded.index)
    with pytest.raises(LLMError, match="unusable answer after one repair") as info:
        clf.classify("I'm late for my flight")
    assert len(calls) == 2 and calls[1]["messages"][-1]["role"] == "user"
    assert "non-JSON answer" in info.value.cause
    # asked to, it falls back to the embedded backend and says so
    res = LLMClassifier(b, index=embedded.index, fallback=embedded).classify("I'm late for my flight")
    assert res.backend == "embedded (supervised)" and res.fallback_from == b.id and "unusable answer" in res.error
    assert res.style == "aggressive"
    # the fallback's whole answer comes back: its finer intensity, and an abstention stays one (zero-shot,
    # without an index, the LLM path has no domain checks of its own, so the fallback's refuse)
    zs = LLMClassifier(b, mode="zero-shot", fallback=embedded)
    fine = zs.classify("Drive extremely carefully.")
    assert fine.fallback_from == b.id and (fine.style, fine.level, fine.intensity) == ("conservative", "L3", 0.9)
    off = zs.classify("The capital of France is Paris.")
    assert off.fallback_from == b.id and off.uncertain and off.reason.startswith("outside the domain")
    assert (off.style, off.level, off.intensity, off.confidence) == ("normal", "L2", 0.5, 0.0)


def test_repair_succeeds_on_the_second_answer(embedded: EmbeddedClassifier) -> None:
    answers = iter(
        ["nope", '```json\n{"style": "Conservative", "level": "3", "confidence": 0.8, "rationale": "baby"}\n```']
    )

    def handler(request: httpx.Request) -> httpx.Response:
        return httpx.Response(200, json={"choices": [{"message": {"content": next(answers)}}]})

    b = OpenAIBackend("http://llm.test/v1", "m", transport=httpx.MockTransport(handler), schema_format="json_object")
    res = LLMClassifier(b, index=embedded.index).classify("My baby is asleep")
    assert (res.style, res.level, res.confidence) == ("conservative", "L3", 0.8)


def test_rejected_request_is_not_retried_and_auto_format_switches() -> None:
    seen = []

    def handler(request: httpx.Request) -> httpx.Response:
        body = json.loads(request.content)
        seen.append(body["response_format"]["type"])
        if body["response_format"]["type"] == "json_schema":
            return httpx.Response(500, text="1 validation error: response_format type should be 'json_object'")
        answer = '{"style": "normal", "level": "L2", "confidence": 0.7, "rationale": "x"}'
        return httpx.Response(200, json={"choices": [{"message": {"content": answer}}]})

    b = OpenAIBackend("http://llm.test/v1", "m", transport=httpx.MockTransport(handler))
    out = b.chat(build_messages("just the usual", None), schema=ANSWER_SCHEMA)
    assert parse_answer(out).style == "normal"
    assert seen == ["json_schema", "json_object"] and b.schema_format == "json_object"
    b.chat(build_messages("again", None), schema=ANSWER_SCHEMA)
    assert seen[-1] == "json_object"

    def bad_key(request: httpx.Request) -> httpx.Response:
        seen.append("401")
        return httpx.Response(401, text="invalid api key")

    b2 = OpenAIBackend("http://llm.test/v1", "m", transport=httpx.MockTransport(bad_key), retries=3)
    with pytest.raises(LLMError, match="HTTP 401: invalid api key"):
        b2.chat([{"role": "user", "content": "x"}])
    assert seen.count("401") == 1


def test_ollama_request_shape() -> None:
    got = {}

    def handler(request: httpx.Request) -> httpx.Response:
        got.update(json.loads(request.content))
        assert request.url.path == "/api/chat"
        return httpx.Response(200, json={"message": {"role": "assistant", "content": '{"style": "aggressive"}'}})

    b = OllamaBackend("http://ollama.test", "qwen2.5:7b", transport=httpx.MockTransport(handler))
    assert parse_answer(b.chat(build_messages("hurry", None), schema=ANSWER_SCHEMA)).style == "aggressive"
    assert got["format"] == ANSWER_SCHEMA and got["stream"] is False and got["model"] == "qwen2.5:7b"


def test_parse_answer_variants() -> None:
    assert parse_answer('Sure! {"style": "sporty", "level": "high", "confidence": 2}').level == "L3"
    assert parse_answer('{"style": "cautious"}').style == "conservative"
    with pytest.raises(Exception, match="no allowed style in the answer"):
        parse_answer('{"style": "purple"}')
    with pytest.raises(Exception, match="no JSON object"):
        parse_answer("fast")


def test_batch_keeps_order_with_bounded_concurrency(embedded: EmbeddedClassifier) -> None:
    lock = threading.Lock()
    active = [0, 0]

    def handler(request: httpx.Request) -> httpx.Response:
        with lock:
            active[0] += 1
            active[1] = max(active[1], active[0])
        time.sleep(0.05)
        text = json.loads(request.content)["messages"][-1]["content"]
        style = "aggressive" if "late" in text else "conservative"
        with lock:
            active[0] -= 1
        return httpx.Response(200, json={"choices": [{"message": {"content": json.dumps({"style": style})}}]})

    b = OpenAIBackend("http://llm.test/v1", "m", transport=httpx.MockTransport(handler), schema_format="json_object")
    clf = LLMClassifier(b, mode="zero-shot", concurrency=3)
    texts = ["late", "baby", "late", "baby", "late", "baby", "late"]
    res = clf.classify_batch(texts)
    assert [r.style for r in res] == ["aggressive" if t == "late" else "conservative" for t in texts]
    assert 1 < active[1] <= 3
