"""Ultralytics without a network: offline flags, a private config dir, a local font.

Ultralytics reads its environment once, when it is first imported: `YOLO_OFFLINE` makes its
online check answer "offline" without a DNS lookup, `YOLO_AUTOINSTALL=0` stops it from pip
installing packages, and `YOLO_CONFIG_DIR` moves its settings file. Its plotting code looks for
`Arial.ttf` in that config dir and downloads it when missing, so a copy of matplotlib's
DejaVuSans is put there under that name. Call `setup_ultralytics_offline()` (or use
`import_yolo()`) before anything imports ultralytics.

Weights are never downloaded: `require_weights(path, role)` turns a missing file into one
clear message that says which file to obtain and where to put it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
from pathlib import Path
from typing import Any

from vlm_social_nav.io import atomic_path

CACHE_ENV = "VSN_CACHE_DIR"  # overrides the project's cache dir
FONT_NAMES = ("Arial.ttf", "Arial.Unicode.ttf")  # the fonts ultralytics' plotting asks for
WEIGHTS_URL = "https://github.com/ultralytics/assets/releases"  # where official weights live


class MissingWeightsError(FileNotFoundError):
    """A weights file named in the configuration does not exist (nothing is downloaded)."""


def project_cache_dir() -> Path:
    """The project's cache dir: $VSN_CACHE_DIR, else $XDG_CACHE_HOME/vlm-social-nav."""
    if env := os.environ.get(CACHE_ENV):
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "vlm-social-nav"


def _matplotlib_font() -> Path:
    import matplotlib

    return Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"


def _install_fonts(folder: Path) -> None:
    """Copy DejaVuSans into `folder` as the font names ultralytics looks for (atomically)."""
    folder.mkdir(parents=True, exist_ok=True)
    source = _matplotlib_font()
    for name in FONT_NAMES:
        target = folder / name
        if target.exists():
            continue
        with atomic_path(target) as tmp:
            shutil.copyfile(source, tmp)


def setup_ultralytics_offline(cache_dir: str | Path | None = None) -> Path:
    """Make ultralytics run offline; return its config dir (holding settings and fonts).

    Forces YOLO_OFFLINE=1 and YOLO_AUTOINSTALL=0; YOLO_VERBOSE defaults to False (its info
    lines, "Creating new Ultralytics Settings ...", would come before a command's one error
    line; its warnings still show). YOLO_CONFIG_DIR is set to
    `<cache>/ultralytics` unless the user has set it already. Safe to call many times. If
    ultralytics was imported before this call, its config dir is fixed by then: the fonts are
    put into that dir instead, and analytics are switched off in its settings.
    """
    os.environ["YOLO_OFFLINE"] = "1"
    os.environ["YOLO_AUTOINSTALL"] = "0"
    os.environ.setdefault("YOLO_VERBOSE", "False")  # its info lines (a new settings file) off
    if cache_dir is not None or "YOLO_CONFIG_DIR" not in os.environ:
        root = Path(cache_dir) if cache_dir is not None else project_cache_dir()
        os.environ["YOLO_CONFIG_DIR"] = str(root / "ultralytics")
    config_dir = Path(os.environ["YOLO_CONFIG_DIR"]).expanduser() / "Ultralytics"
    if "ultralytics" in sys.modules:
        from ultralytics.utils import USER_CONFIG_DIR

        config_dir = Path(USER_CONFIG_DIR)
    _install_fonts(config_dir)
    return config_dir


def import_yolo() -> Any:
    """Set ultralytics up offline, then return its `YOLO` class (its log goes to stderr)."""
    setup_ultralytics_offline()
    try:
        # its logger binds to the sys.stdout of import time: send it to stderr, keep stdout clean
        with contextlib.redirect_stdout(sys.stderr):
            from ultralytics import YOLO
    except ModuleNotFoundError as exc:
        raise ModuleNotFoundError(
            f"YOLO perception needs ultralytics ({exc}): pip install 'vlm-social-nav[yolo]'"
        ) from exc
    from ultralytics.utils import SETTINGS

    if SETTINGS.get("sync", False):
        SETTINGS.update({"sync": False})  # no analytics events
    return YOLO


def require_weights(path: str | Path, role: str, option: str = "weights") -> Path:
    """Return `path` if the weights file exists, else raise MissingWeightsError saying what to do.

    `role` says what the model is for ("person detection", "pose", ...), `option` names the
    config field / CLI option that points at it.
    """
    p = Path(path).expanduser()
    if p.is_file():
        return p
    raise MissingWeightsError(
        f"{role} weights not found: {p} does not exist, and nothing is downloaded. Obtain "
        f"{p.name} (official YOLO weights: {WEIGHTS_URL}) on a machine with network, put it at "
        f"{p.resolve()}, or point `{option}` at the file you have"
    )
