"""The `vsn` command. Each module of this package adds its commands to `app`.

Commands only parse options and call the library; heavy imports happen inside the commands,
so `vsn --help` stays fast.
"""

from __future__ import annotations

import importlib
import pkgutil

from vlm_social_nav.cli.app import app
from vlm_social_nav.errors import run_main
from vlm_social_nav.gl import choose_backend

for _info in pkgutil.iter_modules(__path__):
    if _info.name != "app":
        importlib.import_module(f"{__name__}.{_info.name}")


def main() -> None:
    """The `vsn` console script: rendering backend first (before mujoco is imported), then the
    app under the error policy of `vlm_social_nav.errors`."""
    choose_backend()
    run_main(lambda: app(prog_name="vsn"), "vsn")


__all__ = ["app", "main"]
