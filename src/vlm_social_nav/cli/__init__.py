"""The `vsn` command. Each module of this package adds its commands to `app`.

Commands only parse options and call the library; heavy imports happen inside the commands,
so `vsn --help` stays fast.
"""

from __future__ import annotations

import importlib
import pkgutil

from vlm_social_nav.cli.app import app

for _info in pkgutil.iter_modules(__path__):
    if _info.name != "app":
        importlib.import_module(f"{__name__}.{_info.name}")


def main() -> None:
    app()


__all__ = ["app", "main"]
