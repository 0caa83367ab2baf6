"""The advisor's query log: one JSONL record per finished query (the input of `replay:`).

The record names the prompt, the frame's hash (and PNG, with `log_images`), the answer or the
failure, and the latency; `vlm.replay.QueryLog` appends it from its own writer thread, so the
control tick never waits on disk. The log must never stop the robot: a failed write is
dropped. Every string of a record is redacted (`secrets.redact_data`: a server may echo the
API key); the answer is the advisor's capped text, `dropped_chars` how much of it was cut.
"""

from __future__ import annotations

import contextlib
import math

from vlm_social_nav.secrets import redact_data
from vlm_social_nav.social.execution import Query
from vlm_social_nav.types import Behavior
from vlm_social_nav.vlm.replay import QueryLog, image_sha256, query_key


class AdvisorQueryLog:
    """Writes the advisor's finished (or cut-off) queries to a `QueryLog`."""

    def __init__(self, path: str, images: bool, backend_name: str) -> None:
        self._log = QueryLog(path, images)
        self.backend_name = backend_name

    def write(
        self,
        query: Query,
        t_done: float,
        behavior: Behavior | None,
        kind: str | None,
        message: str | None,
    ) -> None:
        """Log one query's outcome: its behaviour, or its failure `kind` and `message` (the
        keys read by `vlm.replay`)."""
        # The worker hashed the frame (unless it was cut off first).
        image_hash = query.image_hash
        if image_hash is None and query.request.image is not None:
            image_hash = image_sha256(query.request.image)
        reply = query.reply
        latency = reply.latency_s if reply is not None else None
        if latency is None and query.error is not None:
            latency = getattr(query.error, "latency_s", None)
        if latency is not None and not math.isfinite(latency):
            latency = None
        record = {
            "t": query.t_start,
            "t_done": t_done,
            "backend": self.backend_name,
            "prompt": query.prompt,
            "image_sha256": image_hash,
            "image_file": self._log.image_file(image_hash),
            "key": query_key(query.prompt, image_hash),
            "answer": reply.text if reply is not None else None,
            "dropped_chars": reply.dropped_chars if reply is not None else 0,
            "behavior": None
            if behavior is None
            else {"direction": behavior.direction, "speed": behavior.speed},
            "latency_s": latency,
            "error": kind,
            "message": message,
        }
        with contextlib.suppress(Exception):  # the log must never stop the robot
            self._log.write(redact_data(record), query.request.image)

    def close(self) -> None:
        self._log.close()
