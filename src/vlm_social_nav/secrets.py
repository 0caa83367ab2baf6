"""Secrets stay in the process: their values are redacted from everything written or printed.

A secret is the value of an environment variable whose name ends in one of
`SECRET_ENV_SUFFIXES` (`OPENAI_API_KEY`, `HF_TOKEN`, ...) and that is at least
`MIN_SECRET_CHARS` long (shorter values, "1" or "yes", would redact ordinary text). `redact`
replaces each such value with `REDACTED` wherever it occurs, whatever put it there: an error
message, a server's answer that echoes the key, a log line, a record. The environment is read at
each call, so a key exported after import is covered too.

Log records too: `install_log_redaction()` (called when `vlm_social_nav` is imported, so every
entry point has it) wraps the logging record factory, so that every record of every logger,
whatever handler formats it, carries its message (and its exception text) redacted.

This module imports nothing else of vlm_social_nav.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Mapping
from typing import Any

SECRET_ENV_SUFFIXES = ("_API_KEY", "_KEY", "_TOKEN", "_SECRET", "_PASSWORD")
MIN_SECRET_CHARS = 8  # values shorter than this are not treated as secrets [characters]
REDACTED = "***"


def secret_values(environ: Mapping[str, str] | None = None) -> list[str]:
    """The secret values of `environ` (default: os.environ), longest first."""
    env = os.environ if environ is None else environ
    values = {
        value
        for name, value in env.items()
        if name.upper().endswith(SECRET_ENV_SUFFIXES) and len(value) >= MIN_SECRET_CHARS
    }
    return sorted(values, key=len, reverse=True)  # a key that contains another goes first


def redact(text: str, secrets: list[str] | None = None) -> str:
    """`text` with every secret value replaced by `REDACTED`."""
    for secret in secret_values() if secrets is None else secrets:
        if secret in text:
            text = text.replace(secret, REDACTED)
    return text


def redact_data(value: Any, secrets: list[str] | None = None) -> Any:
    """A JSON-like value (dicts, lists, strings) with every string redacted; keys too."""
    secrets = secret_values() if secrets is None else secrets
    if not secrets:
        return value
    if isinstance(value, str):
        return redact(value, secrets)
    if isinstance(value, Mapping):
        return {redact_data(k, secrets): redact_data(v, secrets) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(redact_data(v, secrets) for v in value)
    return value


def redact_log_record(record: logging.LogRecord) -> logging.LogRecord:
    """`record` with its message, arguments merged in, and its exception text redacted."""
    secrets = secret_values()
    if not secrets:
        return record
    try:
        message = record.getMessage()
    except Exception:  # a bad format string: logging reports it later, as it would have
        return record
    record.msg, record.args = redact(message, secrets), ()
    if record.exc_info and not record.exc_text:
        record.exc_text = logging.Formatter().formatException(record.exc_info)
    if record.exc_text:
        record.exc_text = redact(record.exc_text, secrets)
    return record


def install_log_redaction() -> None:
    """Redact every log record made from now on (`redact_log_record`); installed once."""
    factory = logging.getLogRecordFactory()
    if getattr(factory, "vsn_redacts", False):
        return
    wrapped: Callable[..., logging.LogRecord] = factory

    def redacting_factory(*args: Any, **kwargs: Any) -> logging.LogRecord:
        return redact_log_record(wrapped(*args, **kwargs))

    redacting_factory.vsn_redacts = True  # type: ignore[attr-defined]
    logging.setLogRecordFactory(redacting_factory)
