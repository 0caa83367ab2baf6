"""The `hf:` backend on a tiny random LLaVA built locally: real loading and greedy decoding."""

from __future__ import annotations

import numpy as np
import pytest

from tiny_vlm import build_tiny_llava
from vlm_social_nav.social.advisor import AdvisorConfig, SocialAdvisor
from vlm_social_nav.social.answer import parse_answer
from vlm_social_nav.social.prompt import build_prompt
from vlm_social_nav.types import Detection, Observation, RobotState
from vlm_social_nav.vlm.base import VLMRequest, make_backend


@pytest.fixture(scope="module")
def vlm(tmp_path_factory):
    path = build_tiny_llava(tmp_path_factory.mktemp("tiny-llava"))
    return make_backend(f"hf:{path}", device="cpu", max_new_tokens=12)


IMAGE = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)


def test_generates_deterministic_text_which_parses_to_nothing(vlm):
    request = VLMRequest(prompt=build_prompt(0.28, 0.0), image=IMAGE)
    first = vlm.query(request)
    second = vlm.query(request)
    assert isinstance(first.text, str) and first.latency_s > 0
    assert first.text == second.text  # greedy decoding
    assert parse_answer(first.text) is None  # a random model answers nonsense


def test_text_only_request(vlm):
    assert isinstance(vlm.query(VLMRequest(prompt="hello")).text, str)


def test_advisor_with_the_hf_backend_gives_no_advice_and_no_crash(vlm):
    advisor = SocialAdvisor(vlm, AdvisorConfig(), mode="simulated")
    person = Detection("person", (100, 20, 160, 200))
    for i in range(600):  # simulated time: the answer lands after its measured latency
        obs = Observation(
            t=i * 0.1, state=RobotState(0, 0, 0, 0.3, 0.0), goal=(4.0, 0.0), render=lambda: IMAGE
        )
        assert advisor.observe(obs, [person], obs.state) is None
        if advisor.stats()["failures"]["unparseable"]:
            break
    assert advisor.stats()["failures"]["unparseable"] == 1
    assert advisor.stats()["answered"] == 0


def test_missing_directory_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        make_backend(f"hf:{tmp_path / 'nope'}")
    with pytest.raises(ValueError, match=r"no config\.json"):
        make_backend(f"hf:{tmp_path}")
