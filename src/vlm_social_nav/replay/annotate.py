"""Drawing detections and the VLM's advice onto RGB frames (Pillow, matplotlib's DejaVu font)."""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vlm_social_nav.types import Detection

if TYPE_CHECKING:
    from PIL import ImageFont

KIND_COLORS = {  # RGB
    "person": (40, 200, 60),
    "gesture": (230, 40, 40),
    "door": (40, 120, 240),
}
CAPTION_COLOR = (255, 255, 255)
CAPTION_BACKGROUND = (0, 0, 0)
LINE_WIDTH = 2  # [px]


@lru_cache(maxsize=4)
def _font(size: int) -> ImageFont.FreeTypeFont:
    import matplotlib
    from PIL import ImageFont

    path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
    return ImageFont.truetype(str(path), size)


def draw_detections(
    image: np.ndarray, detections: Sequence[Detection], caption: str | None = None
) -> np.ndarray:
    """A copy of `image` with one labelled box per detection and an optional top-left caption."""
    from PIL import Image, ImageDraw

    canvas = Image.fromarray(np.ascontiguousarray(np.asarray(image, dtype=np.uint8)[:, :, :3]))
    draw = ImageDraw.Draw(canvas)
    size = max(10, canvas.height // 24)
    font = _font(size)
    for det in detections:
        color = KIND_COLORS.get(det.kind, (255, 255, 0))
        x1, y1, x2, y2 = det.box
        draw.rectangle([x1, y1, x2, y2], outline=color, width=LINE_WIDTH)
        label = f"{det.kind} {det.score:.2f}"
        left, top, right, bottom = draw.textbbox((x1, y1), label, font=font)
        dy = bottom - top + 2
        ty = y1 - dy if y1 - dy >= 0 else y1
        draw.rectangle([x1, ty, x1 + (right - left) + 4, ty + dy], fill=color)
        draw.text((x1 + 2, ty), label, fill=(0, 0, 0), font=font)
    if caption:
        left, top, right, bottom = draw.multiline_textbbox((4, 4), caption, font=font)
        draw.rectangle([0, 0, right + 4, bottom + 4], fill=CAPTION_BACKGROUND)
        draw.multiline_text((4, 4), caption, fill=CAPTION_COLOR, font=font)
    return np.asarray(canvas)
