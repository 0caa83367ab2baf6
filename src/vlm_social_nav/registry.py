"""One registry for every kind of plug-in: critics, VLM backends, detectors, policies.

    CRITICS: Registry[type[Critic]] = Registry("critic", package="vlm_social_nav.planner.critics")

    @CRITICS.register("obstacle")
    class ObstacleCritic(Critic): ...

    CRITICS.get("obstacle")   # the class; ValueError naming the registered ones otherwise

Registering a name twice is an error (IR-SIM's registry factory does the same): two plug-ins
can never silently replace each other (the same object registered again, as a module reload
does, is not a second plug-in and is allowed). `package`, when given, is imported module by
module on the first look-up, so a plug-in is one file in that package and nobody has to import
it first.
This module imports nothing else of vlm_social_nav.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Iterator
from typing import Generic, TypeVar

T = TypeVar("T")


class Registry(Generic[T]):
    """Named plug-ins of one kind; `kind` is the word errors use ("critic", "policy", ...)."""

    def __init__(self, kind: str, package: str | None = None) -> None:
        self.kind = kind
        self.package = package
        self._entries: dict[str, T] = {}
        self._loaded = package is None

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator: register the decorated object under `name`; a taken name is an error."""

        def decorate(entry: T) -> T:
            self.add(name, entry)
            return entry

        return decorate

    def add(self, name: str, entry: T) -> None:
        """Register `entry` under `name` (ValueError when the name is taken or empty)."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"{self.kind} name must be a non-empty string, got {name!r}")
        if name in self._entries and _where(self._entries[name]) != _where(entry):
            raise ValueError(
                f"{self.kind} {name!r} is registered twice "
                f"({_where(self._entries[name])} and {_where(entry)})"
            )
        self._entries[name] = entry

    def get(self, name: str) -> T:
        """The entry registered as `name`; ValueError naming the allowed names otherwise."""
        self._load()
        if name not in self._entries:
            raise ValueError(f"unknown {self.kind} {name!r}: allowed are {self.names()}")
        return self._entries[name]

    def names(self) -> list[str]:
        self._load()
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        self._load()
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        self._load()
        return len(self._entries)

    def _load(self) -> None:
        if self._loaded:
            return
        self._loaded = True  # first: a plug-in module that looks itself up must not recurse
        try:
            package = importlib.import_module(self.package)  # type: ignore[arg-type]
            for info in pkgutil.iter_modules(package.__path__):
                if not info.name.startswith("_"):
                    importlib.import_module(f"{package.__name__}.{info.name}")
        except BaseException:
            self._loaded = False
            raise


def _where(entry: object) -> str:
    module = getattr(entry, "__module__", None) or type(entry).__module__
    name = getattr(entry, "__qualname__", None) or type(entry).__qualname__
    return f"{module}.{name}"
