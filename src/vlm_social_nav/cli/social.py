"""`vsn ask`: one question to a VLM about one camera frame, as the advisor would ask it."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from vlm_social_nav.cli.app import app, fail


def read_image(path: Path) -> Any:
    """An HxWx3 uint8 RGB frame from an image file (alpha dropped, grey expanded)."""
    import imageio.v3 as iio
    import numpy as np

    if not path.is_file():
        fail(f"image file {str(path)!r} not found")
    try:
        with warnings.catch_warnings():  # imageio tries every plugin on a bad file, noisily
            warnings.simplefilter("ignore")
            image = np.asarray(iio.imread(path))
    except Exception as exc:
        fail(f"image file {str(path)!r} cannot be read as an image: {' '.join(str(exc).split())}")
    if image.ndim == 2:
        image = np.stack([image] * 3, axis=-1)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        fail(f"image file {str(path)!r}: expected an RGB image, got shape {image.shape}")
    if image.dtype != np.uint8:
        fail(f"image file {str(path)!r}: expected 8-bit pixels, got {image.dtype}")
    return np.ascontiguousarray(image[:, :, :3])


def ask_image(backend: Any, image: Any, prompt: str, velocity: float) -> dict[str, Any]:
    """Ask `backend` about one frame; the JSON object of `vsn ask --json`.

    Raises `VLMError` when the backend fails. The answer is redacted and capped as the
    advisor's (`vlm.base.bound_reply`, AdvisorConfig.max_answer_chars); `dropped_chars` counts
    what was cut.
    """
    from vlm_social_nav.social.advisor import AdvisorConfig
    from vlm_social_nav.social.answer import parse_answer
    from vlm_social_nav.social.scoring import preferred_action
    from vlm_social_nav.vlm.base import VLMRequest, bound_reply

    reply = backend.query(VLMRequest(prompt=prompt, image=image))
    reply = bound_reply(reply, AdvisorConfig().max_answer_chars)
    behavior = parse_answer(reply.text)
    preferred = None
    if behavior is not None:
        v_h, w_h = preferred_action(behavior, velocity)
        preferred = {"v": v_h, "w": w_h}
    return {
        "prompt": prompt,
        "answer": reply.text,
        "behavior": None
        if behavior is None
        else {"direction": behavior.direction, "speed": behavior.speed},
        "preferred": preferred,
        "latency_s": reply.latency_s,
        "dropped_chars": reply.dropped_chars,
    }


def print_result(result: dict[str, Any]) -> None:
    from rich.console import Console

    console = Console(highlight=False, soft_wrap=True, emoji=False)
    console.rule("prompt")
    console.print(result["prompt"], markup=False)
    console.rule("answer")
    console.print(result["answer"], markup=False)
    console.rule()
    behavior, preferred = result["behavior"], result["preferred"]
    if behavior is None:
        console.print("behavior:  none (the answer names no single 'Move X with Y')")
        console.print("preferred: none (no social cost)")
    else:
        console.print(f"behavior:  Move {behavior['direction']} with {behavior['speed']}")
        console.print(
            f"preferred: v_h = {preferred['v']:.3f} m/s, w_h = {preferred['w']:.3f} rad/s"
        )
    console.print(f"latency:   {result['latency_s']:.3f} s")
    if result["dropped_chars"]:
        console.print(f"dropped:   {result['dropped_chars']} characters of the answer (cap)")


@app.command("ask")
def ask(
    image: Annotated[
        Optional[Path],  # noqa: UP045 (typer reads Optional)
        typer.Argument(help="camera frame (PNG, JPEG, ...) to ask about", show_default=False),
    ] = None,
    vlm: Annotated[
        str,
        typer.Option(
            "--vlm", help="backend spec: openai:MODEL, hf:PATH, replay:FILE.jsonl, faulty:..."
        ),
    ] = "",
    velocity: Annotated[
        float, typer.Option("--velocity", help="current linear velocity (m/s)")
    ] = 0.28,
    angular: Annotated[
        float, typer.Option("--angular", help="current angular velocity (rad/s), > 0 left")
    ] = 0.0,
    rules: Annotated[
        str, typer.Option("--rules", help="rule set: right-hand, left-hand, or a YAML file")
    ] = "right-hand",
    base_url: Annotated[
        Optional[str],  # noqa: UP045
        typer.Option("--base-url", help="openai: server URL (default: OPENAI_BASE_URL)"),
    ] = None,
    timeout_s: Annotated[
        Optional[float],  # noqa: UP045
        typer.Option("--timeout", help="openai: total deadline of the query (s)"),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
    video: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--video", help="a video instead of IMAGE: YOLO gating + VLM timeline"),
    ] = None,
    every: Annotated[
        float, typer.Option("--every", help="--video: one frame every SECONDS (0: all)")
    ] = 0.5,
    weights: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--weights", help="--video: YOLO detection weights for people (.pt)"),
    ] = None,
    pose_weights: Annotated[
        Optional[Path],  # noqa: UP045
        typer.Option("--pose-weights", help="--video: YOLO pose weights (stop gestures)"),
    ] = None,
    out: Annotated[
        Path, typer.Option("--out", help="--video: output dir (timeline.jsonl, annotated.mp4)")
    ] = Path("out/ask-video"),
) -> None:
    """Ask a VLM the paper's question about IMAGE; print the prompt, the answer, the parsed
    behaviour, the preferred (v_h, w_h) and the latency."""
    from vlm_social_nav.secrets import redact
    from vlm_social_nav.social.prompt import PromptConfig, build_prompt, load_rules
    from vlm_social_nav.vlm.base import VLMError, make_backend

    if not vlm:
        fail("--vlm SPEC is required, e.g. --vlm openai:gpt-4o (schemes: openai, hf, replay, ...)")
    numbers = {"--velocity": velocity, "--angular": angular, "--every": every}
    for flag, value in {**numbers, "--timeout": timeout_s}.items():
        if value is not None and not math.isfinite(value):
            fail(f"{flag} {value}: expected a finite number")
    if timeout_s is not None and timeout_s <= 0:
        fail(f"--timeout {timeout_s}: expected a number of seconds > 0")
    if image is None and video is None:
        fail("an IMAGE file is required (a camera frame, e.g. frame.png), or --video FILE")
    frame = read_image(image) if video is None else None
    try:
        load_rules(rules)  # a plain one-line ValueError, before pydantic wraps it
    except ValueError as exc:
        fail(f"--rules: {' '.join(str(exc).split())}")
    prompt = build_prompt(velocity, angular, PromptConfig(rules=rules))
    options: dict[str, Any] = {}
    if base_url is not None or timeout_s is not None:
        if not vlm.startswith("openai:"):
            fail("--base-url and --timeout apply to openai:MODEL specs only")
        if base_url is not None:
            options["base_url"] = base_url
        if timeout_s is not None:
            options["timeout_s"] = timeout_s
    try:
        backend = make_backend(vlm, **options)
    except (ValueError, TypeError, ImportError) as exc:
        fail(f"--vlm {vlm}: {' '.join(str(exc).split())}")
    if video is not None:  # the video timeline (engineer Y, cli/perception.py)
        from vlm_social_nav.cli.perception import ask_video

        ask_video(video, backend, every, weights, pose_weights, out, velocity, angular, rules,
                  as_json)  # fmt: skip
        return
    try:
        result = ask_image(backend, frame, prompt, velocity)
    except VLMError as exc:
        fail(redact(f"{exc.kind}: {' '.join(str(exc).split())}"))
    if as_json:
        typer.echo(json.dumps(result))
    else:
        print_result(result)
