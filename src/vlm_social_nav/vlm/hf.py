"""`hf:PATH`: a local Hugging Face vision-language model directory, loaded once.

`AutoProcessor` + `AutoModelForImageTextToText` from the directory (never from the hub: the
path must exist, and `local_files_only` is set), the processor's chat template with the image
and the prompt as one user turn, greedy decoding, on CPU or GPU (`device="auto"` picks CUDA
when there is one). Works with LLaVA, Idefics3/SmolVLM, Qwen2-VL and others that
`AutoModelForImageTextToText` knows. Queries are serialised by a lock (one model, one query
at a time); the advisor runs them off the control thread.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any, Literal

from pydantic import ConfigDict, Field

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.vlm.base import VLMError, VLMReply, VLMRequest, register_backend


class HFConfig(FiniteModel):
    """Options of the `hf:` backend."""

    model_config = ConfigDict(extra="forbid")

    device: str = Field("auto", description="'auto' (CUDA when available), 'cpu', 'cuda', 'cuda:1'")
    dtype: Literal["auto", "float32", "float16", "bfloat16"] = Field(
        "auto", description="weights dtype; 'auto': float16 on CUDA, float32 on CPU"
    )
    max_new_tokens: int = Field(32, gt=0, description="longest answer [tokens]")


class HFVLM:
    """A local model directory; see the module docstring."""

    def __init__(self, path: str, **options: Any) -> None:
        self.config = HFConfig(**options)
        directory = Path(path).expanduser()
        if not path or not directory.is_dir():
            raise ValueError(f"VLM spec 'hf:{path}': the model directory {path!r} does not exist")
        if not (directory / "config.json").is_file():
            raise ValueError(f"VLM spec 'hf:{path}': no config.json in {path!r}")
        import torch
        from transformers import AutoModelForImageTextToText, AutoProcessor

        self.name = f"hf:{path}"
        device = self.config.device
        if device == "auto":
            device = "cuda" if torch.cuda.is_available() else "cpu"
        dtype_name = self.config.dtype
        if dtype_name == "auto":
            dtype_name = "float16" if device.startswith("cuda") else "float32"
        self.device = device
        self._torch = torch
        try:
            self.processor = AutoProcessor.from_pretrained(directory, local_files_only=True)
            self.model = AutoModelForImageTextToText.from_pretrained(
                directory, dtype=getattr(torch, dtype_name), local_files_only=True
            )
        except (OSError, ValueError, KeyError) as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ValueError(f"VLM spec 'hf:{path}': cannot load the model: {first}") from None
        self.model.to(device).eval()
        self._lock = threading.Lock()

    def _inputs(self, request: VLMRequest) -> Any:
        from PIL import Image

        content: list[dict[str, Any]] = []
        if request.image is not None:
            content.append({"type": "image"})
        content.append({"type": "text", "text": request.prompt})
        messages = [{"role": "user", "content": content}]
        text = self.processor.apply_chat_template(
            messages, add_generation_prompt=True, tokenize=False
        )
        images = None if request.image is None else Image.fromarray(request.image)
        inputs = self.processor(images=images, text=text, return_tensors="pt")
        return inputs.to(self.device, dtype=self.model.dtype)

    def query(self, request: VLMRequest) -> VLMReply:
        start = time.perf_counter()
        with self._lock:
            try:
                inputs = self._inputs(request)
                with self._torch.inference_mode():
                    output = self.model.generate(
                        **inputs, do_sample=False, max_new_tokens=self.config.max_new_tokens
                    )
            except (RuntimeError, ValueError, TypeError) as exc:
                first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise VLMError(f"{self.name}: generation failed: {first}") from None
        new_tokens = output[0, inputs["input_ids"].shape[1] :]
        text = self.processor.decode(new_tokens, skip_special_tokens=True)
        return VLMReply(text=text, latency_s=time.perf_counter() - start)


@register_backend("hf", options=HFConfig)
def make_hf(arg: str, **options: Any) -> HFVLM:
    """`hf:PATH`, options: the fields of `HFConfig`."""
    return HFVLM(arg, **options)
