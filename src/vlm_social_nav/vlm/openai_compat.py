"""`openai:MODEL`: any OpenAI-compatible chat-completions server, over HTTP (httpx).

Works with OpenAI, Azure OpenAI (its v1 endpoint, `https://RESOURCE.openai.azure.com/openai/v1/`),
vLLM, SGLang, Ollama (`http://127.0.0.1:11434/v1`), llama.cpp server, LM Studio and
`transformers serve`. The base URL comes from the `base_url` option or `OPENAI_BASE_URL`; the
key only from `OPENAI_API_KEY` (a local server without one gets a placeholder). The key is
never logged and is scrubbed from every error message and answer (`secrets.redact`).

One request per query: the prompt and the frame as a base64 PNG data URI (`detail` low by
default), temperature 0. 429 and 5xx answers are retried with exponential backoff
(`backoff_s`, doubled each time, or the server's Retry-After when shorter than
`max_backoff_s`); nothing else is retried. Failures become `VLMError`s with one-line messages:
401 (check OPENAI_API_KEY), 404 (unknown model or wrong base URL), connection refused (is the
server running at ...?), timeout, invalid JSON, an empty choice list.

Bounded whatever the server does. `timeout_s` is a total deadline per query: connecting,
every read and every retry (with its backoff) of one `query()` end by it, or by the request's
own `VLMRequest.timeout_s` (the advisor's `query_timeout_s`) when that is sooner. The request
runs on a worker thread and `query()` waits for it until the deadline, then raises
`VLMTimeout`, so a server that accepts the connection and never answers, or sends its headers
and then one byte a second, cannot hold the caller longer. The abandoned worker stops at its
next chunk (it checks the deadline between chunks) or at its read timeout (the deadline's
length per read), so it never outlives the deadline by more than that length. At most
`max_response_bytes` of a response body are read (no compression is accepted, so bytes read
are bytes held); a longer body is cut there and the answer text recovered from what was read,
the unread part counted in `VLMReply.dropped_chars` when the server announced its length.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import re
import threading
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.secrets import redact
from vlm_social_nav.vlm.base import (
    VLMConnectionError,
    VLMError,
    VLMHTTPError,
    VLMReply,
    VLMRequest,
    VLMTimeout,
    register_backend,
)

LOCAL_PLACEHOLDER_KEY = "not-needed"  # servers like vLLM or `transformers serve` ignore the key


class OpenAIConfig(FiniteModel):
    """Options of the `openai:` backend."""

    model_config = ConfigDict(extra="forbid")

    base_url: str | None = Field(
        None, description="server URL ending in /v1; default: OPENAI_BASE_URL, else OpenAI's"
    )
    timeout_s: float = Field(
        30.0,
        gt=0,
        description="total deadline per query: connect, all reads and all retries [s]",
    )
    max_retries: int = Field(2, ge=0, description="retries on 429 and 5xx answers")
    backoff_s: float = Field(0.5, ge=0, description="first retry delay, doubled each time [s]")
    max_backoff_s: float = Field(8.0, ge=0, description="longest retry delay [s]")
    detail: Literal["low", "high", "auto"] = Field("low", description="image detail level")
    max_tokens: int = Field(48, gt=0, description="longest answer [tokens]")
    max_tokens_param: Literal["max_tokens", "max_completion_tokens"] = Field(
        "max_tokens",
        description="request field for max_tokens (newer OpenAI models: max_completion_tokens)",
    )
    temperature: float = Field(0.0, ge=0, description="sampling temperature (0: greedy)")
    max_response_bytes: int = Field(
        65536,
        ge=1024,
        description="response body read at most; the rest is not read (answer and JSON "
        "envelope, a few times the advisor's 4096-character answer cap) [bytes]",
    )


def image_data_uri(image: np.ndarray) -> str:
    """The frame as a base64 PNG data URI."""
    import imageio.v3 as iio

    png = iio.imwrite("<bytes>", np.asarray(image, dtype=np.uint8), extension=".png")
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def chat_messages(request: VLMRequest, detail: str) -> list[dict[str, Any]]:
    content: list[dict[str, Any]] = [{"type": "text", "text": request.prompt}]
    if request.image is not None:
        content.append(
            {
                "type": "image_url",
                "image_url": {"url": image_data_uri(request.image), "detail": detail},
            }
        )
    return [{"role": "user", "content": content}]


@dataclass(frozen=True)
class _Body:
    """A response read within the caps: status, headers we use, the bytes read."""

    status: int
    data: bytes
    truncated: bool  # the body had more than max_response_bytes
    unread: int  # bytes announced by Content-Length and not read (0 when unknown)
    retry_after: str | None


class _Late(Exception):
    """The deadline passed while the worker was reading."""


_CONTENT = re.compile(r'"content"\s*:\s*"')
# the body of a JSON string up to its end or to where it was cut: whole escapes only
_STRING_BODY = re.compile(r'(?:[^"\\]|\\["\\/bfnrt]|\\u[0-9a-fA-F]{4})*')


def salvage_content(data: bytes) -> str | None:
    """The first `"content"` string of a cut-off chat-completions body, as far as it was read
    (None when the body was cut before it)."""
    text = data.decode("utf-8", errors="ignore")
    match = _CONTENT.search(text)
    if match is None:
        return None
    prefix = _STRING_BODY.match(text, match.end())
    assert prefix is not None  # the pattern matches the empty string
    return json.loads('"' + prefix.group(0) + '"', strict=False)


class OpenAICompatibleVLM:
    """A chat-completions client for one model; see the module docstring."""

    def __init__(self, model: str, **options: Any) -> None:
        if not model:
            raise ValueError("VLM spec 'openai:MODEL' needs a model name, e.g. 'openai:gpt-4o'")
        import httpx

        self.config = OpenAIConfig(**options)
        self.model = model
        self.name = f"openai:{model}"
        self.base_url = self.config.base_url or os.environ.get("OPENAI_BASE_URL") or None
        key = os.environ.get("OPENAI_API_KEY")
        if not key:
            if self.base_url is None:
                raise ValueError(
                    "OPENAI_API_KEY is not set: export it, or point base_url / OPENAI_BASE_URL "
                    "at a local OpenAI-compatible server"
                )
            key = LOCAL_PLACEHOLDER_KEY
        self._secret = key
        self._httpx = httpx
        self._url = self._where().rstrip("/") + "/chat/completions"

    def _where(self) -> str:
        return self.base_url or "https://api.openai.com/v1"

    def _clean(self, text: object) -> str:
        """One line, with the key (and every env secret) scrubbed, at most 300 characters."""
        line = redact(" ".join(str(text).split()))
        if self._secret and self._secret != LOCAL_PLACEHOLDER_KEY:
            line = line.replace(self._secret, "***")
        return line[:300]

    def _timeout(self, seconds: float) -> VLMTimeout:
        return VLMTimeout(f"{self.name}: no answer from {self._where()} within {seconds:g} s")

    def _retry_delay(self, attempt: int, retry_after: str | None) -> float:
        delay = self.config.backoff_s * 2**attempt
        with contextlib.suppress(ValueError):
            delay = float(retry_after) if retry_after is not None else delay
        return min(max(delay, 0.0), self.config.max_backoff_s)

    # -- on the worker thread ----------------------------------------------------------------
    def _post(self, client: Any, payload: dict[str, Any], deadline: float) -> _Body:
        """One POST, its body read up to max_response_bytes; _Late past the deadline."""
        cap = self.config.max_response_bytes
        headers = {"Authorization": f"Bearer {self._secret}", "Accept-Encoding": "identity"}
        with client.stream("POST", self._url, json=payload, headers=headers) as response:
            data = bytearray()
            truncated = False
            for chunk in response.iter_raw():
                if time.perf_counter() > deadline:
                    raise _Late
                room = cap - len(data)
                data += chunk[:room]
                if len(chunk) > room:
                    truncated = True
                    break
            unread = 0
            with contextlib.suppress(ValueError, TypeError):
                unread = max(int(response.headers.get("content-length")) - len(data), 0)
            return _Body(
                response.status_code,
                bytes(data),
                truncated,
                unread if truncated else 0,
                response.headers.get("retry-after"),
            )

    def _exchange(self, payload: dict[str, Any], deadline: float, limit: float) -> _Body:
        """The request with its retries on 429 and 5xx; errors mapped to VLMError kinds."""
        httpx = self._httpx
        c = self.config
        # each connect / read / write waits at most `limit`; the deadline bounds the total
        with httpx.Client(timeout=limit, trust_env=True) as client:
            for attempt in range(c.max_retries + 1):
                try:
                    body = self._post(client, payload, deadline)
                except (_Late, httpx.TimeoutException):
                    raise self._timeout(limit) from None
                except httpx.ConnectError:
                    raise VLMConnectionError(
                        f"{self.name}: cannot connect to {self._where()} (is the server running?)"
                    ) from None
                except httpx.HTTPError as exc:
                    raise VLMConnectionError(
                        f"{self.name}: connection to {self._where()} failed: {self._clean(exc)}"
                    ) from None
                status = body.status
                if status == 429 or status >= 500:
                    if attempt < c.max_retries:
                        delay = self._retry_delay(attempt, body.retry_after)
                        if time.perf_counter() + delay >= deadline:
                            raise self._timeout(limit)
                        time.sleep(delay)
                        continue
                    raise VLMHTTPError(
                        f"{self.name}: HTTP {status} after {attempt + 1} attempt(s): "
                        f"{self._error_message(body)}"
                    )
                if status == 401:
                    raise VLMHTTPError(
                        f"{self.name}: HTTP 401 unauthorized at {self._where()}: "
                        "check OPENAI_API_KEY"
                    )
                if status == 404:
                    raise VLMHTTPError(
                        f"{self.name}: HTTP 404 at {self._where()}: unknown model "
                        f"{self.model!r} or wrong base URL (it usually ends in /v1)"
                    )
                if status >= 300:
                    raise VLMHTTPError(f"{self.name}: HTTP {status}: {self._error_message(body)}")
                return body
        raise AssertionError("unreachable")

    def _error_message(self, body: _Body) -> str:
        """The server's error message (`{"error": {"message": ...}}`), else its text."""
        text = body.data.decode("utf-8", errors="replace")
        with contextlib.suppress(ValueError, TypeError, AttributeError):
            error = json.loads(text)["error"]
            text = str(error["message"] if isinstance(error, dict) else error)
        return self._clean(text) or "(empty body)"

    # -- on the caller's thread --------------------------------------------------------------
    def query(self, request: VLMRequest) -> VLMReply:
        """The answer, by the deadline (module docstring); a failure is a `VLMError` whose
        `latency_s` is the time it took [s] (the simulated clock releases it then)."""
        start = time.perf_counter()
        c = self.config
        limit = c.timeout_s if request.timeout_s is None else min(c.timeout_s, request.timeout_s)
        payload = {
            "model": self.model,
            "messages": chat_messages(request, c.detail),
            "temperature": c.temperature,
            c.max_tokens_param: c.max_tokens,
        }
        try:
            text, dropped = self._answer(self._within(payload, start + limit, limit))
        except VLMError as exc:
            exc.latency_s = time.perf_counter() - start  # type: ignore[attr-defined]
            raise
        return VLMReply(text=text, latency_s=time.perf_counter() - start, dropped_chars=dropped)

    def _within(self, payload: dict[str, Any], deadline: float, limit: float) -> _Body:
        """`_exchange` on a worker thread, waited for until the deadline at most."""
        outcome: dict[str, Any] = {}
        finished = threading.Event()

        def work() -> None:
            try:
                outcome["body"] = self._exchange(payload, deadline, limit)
            except BaseException as exc:  # handed to the caller
                outcome["error"] = exc
            finally:
                finished.set()

        threading.Thread(target=work, name="vsn-openai-query", daemon=True).start()
        if not finished.wait(max(deadline - time.perf_counter(), 0.0)):
            raise self._timeout(limit)  # the worker stops by itself (module docstring)
        if "error" in outcome:
            raise outcome["error"]
        return outcome["body"]

    def _answer(self, body: _Body) -> tuple[str, int]:
        """The first choice's text (redacted) and the characters known to be dropped."""
        if body.truncated:
            text = salvage_content(body.data)
            if text is None:
                raise VLMError(
                    f"{self.name}: the response body is longer than max_response_bytes="
                    f"{self.config.max_response_bytes} and has no answer text before the cut"
                )
            return redact(text), body.unread
        try:
            response = json.loads(body.data)
        except ValueError as exc:
            raise VLMError(
                f"{self.name}: invalid response (not chat-completions JSON): {self._clean(exc)}"
            ) from None
        choices = response.get("choices") if isinstance(response, dict) else None
        if not isinstance(choices, list) or not choices:
            raise VLMError(f"{self.name}: the response has an empty choice list")
        message = choices[0].get("message") if isinstance(choices[0], dict) else None
        text = message.get("content") if isinstance(message, dict) else None
        if not isinstance(text, str):
            raise VLMError(f"{self.name}: the first choice has no text content")
        return redact(text), 0


@register_backend("openai", options=OpenAIConfig)
def make_openai(arg: str, **options: Any) -> OpenAICompatibleVLM:
    """`openai:MODEL`, options: the fields of `OpenAIConfig`."""
    return OpenAICompatibleVLM(arg, **options)
