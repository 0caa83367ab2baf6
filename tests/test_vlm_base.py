"""vlm_social_nav.vlm.base: the backend registry (specs, options models, duplicate schemes)."""

from __future__ import annotations

import pytest

from vlm_social_nav.vlm.base import (
    VLMReply,
    VLMRequest,
    backend_options_model,
    backend_schemes,
    make_backend,
    register_backend,
)
from vlm_social_nav.vlm.faults import FaultConfig
from vlm_social_nav.vlm.oracle import OracleConfig


class EchoVLM:
    """Answers with its spec argument, so the test sees what the factory was given."""

    name = "test_echo"

    def __init__(self, arg: str, **options: object) -> None:
        self.arg, self.options = arg, options

    def query(self, request: VLMRequest) -> VLMReply:
        return VLMReply(text=self.arg, latency_s=0.0)


def make_echo(arg: str = "", **options: object) -> EchoVLM:
    return EchoVLM(arg, **options)


register_backend("test_echo")(make_echo)


def test_every_packaged_backend_is_registered_without_importing_it_first() -> None:
    assert {"faulty", "hf", "openai", "oracle", "replay"} <= set(backend_schemes())


def test_the_spec_splits_at_the_first_colon() -> None:
    backend = make_backend("test_echo:a:b", colour="red")
    assert backend.arg == "a:b" and backend.options == {"colour": "red"}
    assert make_backend("test_echo").arg == ""


def test_an_unknown_scheme_lists_the_allowed_ones() -> None:
    with pytest.raises(ValueError) as error:
        make_backend("gpt:4")
    message = str(error.value)
    assert message.startswith("unknown VLM spec 'gpt:4': the scheme must be one of [")
    assert "'oracle'" in message and "'test_echo'" in message and "\n" not in message


def test_a_scheme_registered_twice_is_an_error() -> None:
    def another_oracle(arg: str = "", **options: object) -> EchoVLM:
        return EchoVLM(arg)

    with pytest.raises(ValueError, match="VLM backend scheme 'oracle' is registered twice"):
        register_backend("oracle")(another_oracle)
    assert make_backend("oracle").name == "oracle"  # the packaged oracle stands


def test_the_same_factory_registered_again_is_allowed() -> None:
    register_backend("test_echo")(make_echo)  # as a re-imported module would
    assert make_backend("test_echo:x").arg == "x"


def test_options_models_are_what_backends_registered() -> None:
    assert backend_options_model("oracle") is OracleConfig
    assert backend_options_model("oracle:left-hand") is OracleConfig
    assert backend_options_model("faulty:oracle?timeout_rate=0.5") is FaultConfig
    assert backend_options_model("test_echo") is None  # registered without one
    assert backend_options_model("replay:log.jsonl") is None
    with pytest.raises(ValueError, match="unknown VLM spec 'nope'"):
        backend_options_model("nope")
