"""`openai:MODEL`: any OpenAI-compatible chat-completions server, through the `openai` client.

Works with OpenAI, Azure OpenAI (its v1 endpoint, `https://RESOURCE.openai.azure.com/openai/v1/`),
vLLM, SGLang, Ollama (`http://127.0.0.1:11434/v1`), llama.cpp server, LM Studio and
`transformers serve`. The base URL comes from the `base_url` option or `OPENAI_BASE_URL`; the
key only from `OPENAI_API_KEY` (a local server without one gets a placeholder). The key is
never logged and is scrubbed from every error message.

One request per query: the prompt and the frame as a base64 PNG data URI (`detail` low by
default), temperature 0, a client-side timeout. 429 and 5xx answers are retried with
exponential backoff (`backoff_s`, doubled each time, or the server's Retry-After when shorter
than `max_backoff_s`); nothing else is retried. Failures become `VLMError`s with one-line
messages: 401 (check OPENAI_API_KEY), 404 (unknown model or wrong base URL), connection
refused (is the server running at ...?), timeout, invalid JSON, an empty choice list.
"""

from __future__ import annotations

import base64
import contextlib
import os
import time
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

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


class OpenAIConfig(BaseModel):
    """Options of the `openai:` backend."""

    model_config = ConfigDict(extra="forbid")

    base_url: str | None = Field(
        None, description="server URL ending in /v1; default: OPENAI_BASE_URL, else OpenAI's"
    )
    timeout_s: float = Field(30.0, gt=0, description="client-side timeout per request [s]")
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


class OpenAICompatibleVLM:
    """A chat-completions client for one model; see the module docstring."""

    def __init__(self, model: str, **options: Any) -> None:
        if not model:
            raise ValueError("VLM spec 'openai:MODEL' needs a model name, e.g. 'openai:gpt-4o'")
        import openai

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
        self._openai = openai
        self._client = openai.OpenAI(
            api_key=key, base_url=self.base_url, max_retries=0, timeout=self.config.timeout_s
        )

    def _where(self) -> str:
        return self.base_url or "https://api.openai.com/v1"

    def _clean(self, text: object) -> str:
        """One line, with the key scrubbed."""
        line = " ".join(str(text).split())
        if self._secret and self._secret != LOCAL_PLACEHOLDER_KEY:
            line = line.replace(self._secret, "***")
        return line[:300]

    def _retry_delay(self, attempt: int, exc: Exception) -> float:
        delay = self.config.backoff_s * 2**attempt
        response = getattr(exc, "response", None)
        header = response.headers.get("retry-after") if response is not None else None
        with contextlib.suppress(ValueError):
            delay = float(header) if header is not None else delay
        return min(max(delay, 0.0), self.config.max_backoff_s)

    def _create(self, messages: list[dict[str, Any]]) -> Any:
        """One completion, with retries on 429 and 5xx; errors mapped to VLMError kinds."""
        o = self._openai
        c = self.config
        for attempt in range(c.max_retries + 1):
            try:
                return self._client.chat.completions.create(
                    model=self.model,
                    messages=messages,
                    temperature=c.temperature,
                    **{c.max_tokens_param: c.max_tokens},
                )
            except (o.RateLimitError, o.InternalServerError) as exc:
                if attempt < c.max_retries:
                    time.sleep(self._retry_delay(attempt, exc))
                    continue
                raise VLMHTTPError(
                    f"{self.name}: HTTP {exc.status_code} after {attempt + 1} attempt(s): "
                    f"{self._clean(exc.message)}"
                ) from None
            except o.AuthenticationError:
                raise VLMHTTPError(
                    f"{self.name}: HTTP 401 unauthorized at {self._where()}: check OPENAI_API_KEY"
                ) from None
            except o.NotFoundError:
                raise VLMHTTPError(
                    f"{self.name}: HTTP 404 at {self._where()}: unknown model {self.model!r} or "
                    "wrong base URL (it usually ends in /v1)"
                ) from None
            except o.APIStatusError as exc:
                raise VLMHTTPError(
                    f"{self.name}: HTTP {exc.status_code}: {self._clean(exc.message)}"
                ) from None
            except o.APITimeoutError:
                raise VLMTimeout(
                    f"{self.name}: no answer from {self._where()} within {c.timeout_s:g} s"
                ) from None
            except o.APIConnectionError:
                raise VLMConnectionError(
                    f"{self.name}: cannot connect to {self._where()} (is the server running?)"
                ) from None
            except (o.APIResponseValidationError, ValueError) as exc:
                raise VLMError(
                    f"{self.name}: invalid response (not chat-completions JSON): {self._clean(exc)}"
                ) from None
        raise AssertionError("unreachable")

    def query(self, request: VLMRequest) -> VLMReply:
        start = time.perf_counter()
        response = self._create(chat_messages(request, self.config.detail))
        choices = getattr(response, "choices", None)
        if not choices:
            raise VLMError(f"{self.name}: the response has an empty choice list")
        message = getattr(choices[0], "message", None)
        text = getattr(message, "content", None)
        if not isinstance(text, str):
            raise VLMError(f"{self.name}: the first choice has no text content")
        return VLMReply(text=text, latency_s=time.perf_counter() - start)


@register_backend("openai", options=OpenAIConfig)
def make_openai(arg: str, **options: Any) -> OpenAICompatibleVLM:
    """`openai:MODEL`, options: the fields of `OpenAIConfig`."""
    return OpenAICompatibleVLM(arg, **options)
