"""Where benchmark numbers came from: the processor, read once the same way everywhere.

Imports nothing of the package, so any benchmark (the planner's included) may use it.
"""

from __future__ import annotations

import platform


def cpu_model() -> str:
    """The processor's model name (Linux /proc/cpuinfo), else what `platform` knows."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()
