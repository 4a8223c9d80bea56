"""LLM backends over HTTP (httpx): any OpenAI-compatible chat-completions server and Ollama.

Both retry connection errors, timeouts, HTTP 429 and 5xx with exponential back-off, and raise
:class:`~lcpersona.errors.LLMError` (carrying the backend id and the cause) when they give up.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Any, Protocol

import httpx

from lcpersona.errors import LLMError, RagError
from lcpersona.files import check_url, mask_secrets, mask_url

__all__ = ["ChatBackend", "OllamaBackend", "OpenAIBackend", "make_backend"]


class ChatBackend(Protocol):
    """Sends chat messages, returns the assistant's text."""

    id: str
    model: str

    def chat(self, messages: list[dict[str, str]], *, schema: dict[str, Any] | None = None) -> str: ...


class _HttpBackend:
    kind = "http"

    def __init__(
        self,
        base_url: str,
        model: str,
        *,
        timeout: float = 30.0,
        retries: int = 2,
        backoff: float = 0.5,
        transport: httpx.BaseTransport | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        self.base_url = check_url(base_url, what="the server URL", error=RagError).rstrip("/")
        self.model = model
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self.id = f"{self.kind}:{model}@{mask_url(self.base_url)}"  # printable: credentials masked
        self._client = httpx.Client(timeout=timeout, transport=transport, headers=headers or {})

    def close(self) -> None:
        """Close the HTTP connections."""
        self._client.close()

    def __enter__(self) -> _HttpBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _post(self, path: str, payload: dict[str, Any]) -> dict[str, Any]:
        url = self.base_url + path
        last = ""
        for attempt in range(self.retries + 1):
            try:
                r = self._client.post(url, json=payload)
            except httpx.TimeoutException:
                last = f"timed out after {self.timeout:g} s"
            except httpx.TransportError as exc:
                last = f"cannot connect ({type(exc).__name__})"
            else:
                if r.status_code == 200:
                    try:
                        data = r.json()
                    except ValueError:
                        raise LLMError(f"{self.id}: the server answered with non-JSON HTTP body", backend=self.id,
                                       cause="non-JSON HTTP body") from None  # fmt: skip
                    if not isinstance(data, dict):
                        raise LLMError(f"{self.id}: unexpected response", backend=self.id, cause="bad response")
                    return data
                last = f"HTTP {r.status_code}: {mask_secrets(r.text[:300])}"
                # a request the server rejects (some servers answer 500 to a validation error) is not retried
                rejected = r.status_code not in (408, 409, 429) and r.status_code < 500
                if rejected or "validation error" in r.text:
                    raise LLMError(f"{self.id}: {last}", backend=self.id, cause=last)
            if attempt < self.retries:
                time.sleep(self.backoff * (2**attempt))
        raise LLMError(f"{self.id}: {last} (after {self.retries + 1} attempts)", backend=self.id, cause=last)


class OpenAIBackend(_HttpBackend):
    """An OpenAI-compatible ``/chat/completions`` endpoint (vLLM, llama.cpp server, LM Studio,
    hosted APIs). ``base_url`` ends in ``/v1``; the API key comes from ``api_key`` or the
    environment variable named by ``api_key_env`` (default ``OPENAI_API_KEY``)."""

    kind = "openai"

    def __init__(
        self,
        base_url: str,
        model: str,
        *,
        api_key: str | None = None,
        api_key_env: str = "OPENAI_API_KEY",
        schema_format: str = "auto",
        **kw: Any,
    ) -> None:
        key = api_key if api_key is not None else os.environ.get(api_key_env, "")
        headers = {"Authorization": f"Bearer {key}"} if key else {}
        super().__init__(base_url, model, headers=headers, **kw)
        # "json_schema" (OpenAI, vLLM), "json_object" (llama.cpp's {"type": "json_object", "schema": ...}),
        # or "auto": try the first, fall back to the second when the server rejects it.
        self.schema_format = schema_format
        self._detect_lock = threading.Lock()

    def _format(self, schema: dict[str, Any], kind: str) -> dict[str, Any]:
        if kind == "json_object":
            return {"type": "json_object", "schema": schema}
        return {"type": "json_schema", "json_schema": {"name": "interpretation", "schema": schema, "strict": True}}

    def chat(self, messages: list[dict[str, str]], *, schema: dict[str, Any] | None = None) -> str:
        payload: dict[str, Any] = {"model": self.model, "messages": messages, "temperature": 0.0, "max_tokens": 200}
        data: dict[str, Any] | None
        if schema is None:
            data = self._post("/chat/completions", payload)
        elif self.schema_format != "auto":
            payload["response_format"] = self._format(schema, self.schema_format)
            data = self._post("/chat/completions", payload)
        else:
            with self._detect_lock:  # the first schema request decides the format; concurrent ones wait
                data = self._detect(payload, schema) if self.schema_format == "auto" else None
            if data is None:
                payload["response_format"] = self._format(schema, self.schema_format)
                data = self._post("/chat/completions", payload)
        try:
            return str(data["choices"][0]["message"]["content"] or "")
        except (KeyError, IndexError, TypeError):
            raise LLMError(f"{self.id}: no choices in the response", backend=self.id, cause="bad response") from None

    def _detect(self, payload: dict[str, Any], schema: dict[str, Any]) -> dict[str, Any]:
        """Send ``payload`` with json_schema; on a rejection of response_format, with json_object.
        Sets :attr:`schema_format` to what the server took."""
        payload["response_format"] = self._format(schema, "json_schema")
        try:
            data = self._post("/chat/completions", payload)
        except LLMError as exc:
            if "response_format" not in exc.cause:
                raise
            payload["response_format"] = self._format(schema, "json_object")
            data = self._post("/chat/completions", payload)
            self.schema_format = "json_object"
        else:
            self.schema_format = "json_schema"
        return data


class OllamaBackend(_HttpBackend):
    """Ollama's native ``/api/chat`` (``format`` carries the JSON schema)."""

    kind = "ollama"

    def chat(self, messages: list[dict[str, str]], *, schema: dict[str, Any] | None = None) -> str:
        payload: dict[str, Any] = {
            "model": self.model,
            "messages": messages,
            "stream": False,
            "options": {"temperature": 0},
        }
        if schema is not None:
            payload["format"] = schema
        data = self._post("/api/chat", payload)
        try:
            return str(data["message"]["content"])
        except (KeyError, TypeError):
            raise LLMError(f"{self.id}: no message in the response", backend=self.id, cause="bad response") from None


def make_backend(kind: str, *, base_url: str | None = None, model: str | None = None, timeout: float = 30.0,
                 retries: int = 2) -> ChatBackend:  # fmt: skip
    """``kind``: "openai" (base URL default ``$LCPERSONA_BASE_URL`` or http://127.0.0.1:8080/v1) or
    "ollama" (default http://127.0.0.1:11434); model default ``$LCPERSONA_MODEL`` or "default"."""
    from lcpersona.errors import RagError

    m = model or os.environ.get("LCPERSONA_MODEL", "default")
    if kind == "openai":
        url = base_url or os.environ.get("LCPERSONA_BASE_URL", "http://127.0.0.1:8080/v1")
        return OpenAIBackend(url, m, timeout=timeout, retries=retries)
    if kind == "ollama":
        return OllamaBackend(base_url or "http://127.0.0.1:11434", m, timeout=timeout, retries=retries)
    raise RagError(f"Unknown backend {kind!r}; allowed: embedded, openai, ollama.")
