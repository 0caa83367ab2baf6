"""The `openai:` backend against a loopback fault server: retries, timeouts, bad answers.

`FaultServer` is also the hostile server of test_hostile_vlm.py (slow drips, silence, huge
answers, a server that echoes the API key).
"""

from __future__ import annotations

import base64
import contextlib
import json
import socket
import threading
from collections import Counter
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import imageio.v3 as iio
import numpy as np
import pytest

from vlm_social_nav.vlm.base import (
    VLMConnectionError,
    VLMError,
    VLMHTTPError,
    VLMRequest,
    VLMTimeout,
    make_backend,
)

ANSWER = "Move right with slow down"
HUGE_ANSWER = ANSWER + ". " + "x" * 20_000_000  # a 20 MB answer


def completion(text: str) -> dict:
    return {
        "id": "chatcmpl-1",
        "object": "chat.completion",
        "created": 0,
        "model": "fake",
        "choices": [
            {"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}
        ],
    }


HUGE_BODY = json.dumps(completion(HUGE_ANSWER)).encode()  # made once, not by each request


class FaultServer:
    """http.server on 127.0.0.1:0; the first path segment picks the behaviour."""

    def __init__(self) -> None:
        self.hits: Counter[str] = Counter()
        self.bodies: list[dict] = []
        self.keys: list[str] = []  # the API key of each request (Authorization: Bearer KEY)
        self.stop = threading.Event()
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args) -> None:  # keep pytest output clean
                pass

            def reply(self, status: int, body: bytes, headers: dict | None = None) -> None:
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(body)))
                for key, value in (headers or {}).items():
                    self.send_header(key, value)
                self.end_headers()
                self.wfile.write(body)

            def headers_then(self, chunks, every_s: float) -> None:
                """200 headers announcing a body, then `chunks`, one per `every_s`."""
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", "1000000")
                self.end_headers()
                self.wfile.flush()
                for chunk in chunks:
                    if server.stop.wait(every_s):
                        return
                    self.wfile.write(chunk)
                    self.wfile.flush()

            def do_POST(self) -> None:
                mode = self.path.strip("/").split("/")[0]
                length = int(self.headers.get("Content-Length", 0))
                server.bodies.append(json.loads(self.rfile.read(length)))
                server.hits[mode] += 1
                key = self.headers.get("Authorization", "").removeprefix("Bearer ")
                server.keys.append(key)
                error = json.dumps({"error": {"message": f"{mode} injected"}}).encode()
                echo = json.dumps({"error": {"message": f"bad key {key}"}}).encode()
                # the client may stop reading (a capped body, a deadline)
                with contextlib.suppress(BrokenPipeError, ConnectionResetError):
                    self.answer(mode, error, echo, key)

            def answer(self, mode: str, error: bytes, echo: bytes, key: str) -> None:
                if mode == "drip":  # headers, then a byte a second, for a minute
                    self.headers_then((b" " for _ in range(60)), 1.0)
                elif mode == "silent":  # headers, then nothing
                    self.headers_then((), 0.0)
                    server.stop.wait(60.0)
                elif mode == "mute":  # the connection is accepted, no answer at all
                    server.stop.wait(60.0)
                elif mode == "huge":
                    self.reply(200, HUGE_BODY)
                elif mode == "echo":
                    self.reply(200, json.dumps(completion(f"{ANSWER}. Key: {key}")).encode())
                elif mode == "echo500":
                    self.reply(500, echo)
                elif mode == "echo401":
                    self.reply(401, echo)
                elif mode == "echomix":  # an echoed answer, a 500 and a 401 echoing the key
                    turn = server.hits[mode] % 3
                    if turn == 1:
                        self.reply(200, json.dumps(completion(f"{ANSWER}. Key: {key}")).encode())
                    else:
                        self.reply(500 if turn == 2 else 401, echo)
                elif mode == "ok":
                    self.reply(200, json.dumps(completion(ANSWER)).encode())
                elif mode == "e500":
                    self.reply(500, error)
                elif mode == "e429then200":
                    if server.hits[mode] == 1:
                        self.reply(429, error, {"Retry-After": "0"})
                    else:
                        self.reply(200, json.dumps(completion(ANSWER)).encode())
                elif mode == "slow3":  # a real VLM's latency: the answer after 3 s
                    if not server.stop.wait(3.0):
                        self.reply(200, json.dumps(completion(ANSWER)).encode())
                elif mode == "stall":
                    server.stop.wait(5.0)
                    self.reply(200, json.dumps(completion(ANSWER)).encode())
                elif mode == "badjson":
                    self.reply(200, b"{this is not json")
                elif mode == "empty":
                    self.reply(200, json.dumps({**completion(""), "choices": []}).encode())
                elif mode == "e401":
                    self.reply(401, error)
                elif mode == "e404":
                    self.reply(404, error)
                else:
                    self.reply(400, error)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.port = self.httpd.server_address[1]
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def url(self, mode: str) -> str:
        return f"http://127.0.0.1:{self.port}/{mode}/v1"

    def close(self) -> None:
        self.stop.set()
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture(scope="module")
def server():
    s = FaultServer()
    try:
        yield s
    finally:
        s.close()


@pytest.fixture(autouse=True)
def no_env_key(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)


def backend(server, mode, **options):
    options.setdefault("backoff_s", 0.0)
    return make_backend("openai:fake-model", base_url=server.url(mode), **options)


IMAGE = np.arange(8 * 10 * 3, dtype=np.uint8).reshape(8, 10, 3)
REQUEST = VLMRequest(prompt="Where to?", image=IMAGE)


def test_success_sends_prompt_image_low_detail_temperature_zero(server):
    reply = backend(server, "ok").query(REQUEST)
    assert reply.text == ANSWER and reply.latency_s > 0
    body = server.bodies[-1]
    assert body["model"] == "fake-model" and body["temperature"] == 0
    text, image = body["messages"][0]["content"]
    assert text == {"type": "text", "text": "Where to?"}
    assert image["image_url"]["detail"] == "low"
    url = image["image_url"]["url"]
    assert url.startswith("data:image/png;base64,")
    decoded = iio.imread(base64.b64decode(url.split(",", 1)[1]))
    assert np.array_equal(decoded, IMAGE)


def test_500_is_retried_then_an_http_error(server):
    with pytest.raises(VLMHTTPError, match="HTTP 500 after 3 attempt"):
        backend(server, "e500", max_retries=2).query(REQUEST)
    assert server.hits["e500"] == 3


def test_429_then_success(server):
    reply = backend(server, "e429then200", max_retries=2).query(REQUEST)
    assert reply.text == ANSWER
    assert server.hits["e429then200"] == 2


def test_stall_past_the_timeout(server):
    with pytest.raises(VLMTimeout, match=r"within 0\.5 s"):
        backend(server, "stall", timeout_s=0.5).query(REQUEST)
    assert server.hits["stall"] == 1  # timeouts are not retried


def test_invalid_json(server):
    with pytest.raises(VLMError, match="invalid response") as info:
        backend(server, "badjson").query(REQUEST)
    assert info.value.kind == "error"


def test_empty_choice_list(server):
    with pytest.raises(VLMError, match="empty choice list"):
        backend(server, "empty").query(REQUEST)


def test_401_and_404_are_clear_and_not_retried(server):
    with pytest.raises(VLMHTTPError, match=r"401.*OPENAI_API_KEY"):
        backend(server, "e401").query(REQUEST)
    with pytest.raises(VLMHTTPError, match=r"404.*unknown model 'fake-model'"):
        backend(server, "e404").query(REQUEST)
    assert server.hits["e401"] == server.hits["e404"] == 1


def test_connection_refused():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    vlm = make_backend("openai:m", base_url=f"http://127.0.0.1:{port}/v1", backoff_s=0.0)
    with pytest.raises(VLMConnectionError, match=rf"127\.0\.0\.1:{port}.*server running"):
        vlm.query(REQUEST)


def test_key_from_environment_is_never_in_messages(server, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-secret-value-42")
    vlm = make_backend("openai:fake-model", base_url=server.url("e500"), max_retries=0)
    with pytest.raises(VLMHTTPError) as info:
        vlm.query(REQUEST)
    assert "sk-secret" not in str(info.value)
    assert "sk-secret" not in repr(vars(vlm.config))


def test_base_url_from_environment(server, monkeypatch):
    monkeypatch.setenv("OPENAI_BASE_URL", server.url("ok"))
    assert make_backend("openai:fake-model").query(REQUEST).text == ANSWER


def test_missing_key_without_base_url_and_missing_model_are_clear():
    with pytest.raises(ValueError, match="OPENAI_API_KEY is not set"):
        make_backend("openai:gpt-4o")
    with pytest.raises(ValueError, match="needs a model name"):
        make_backend("openai:")
