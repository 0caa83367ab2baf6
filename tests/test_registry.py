"""vlm_social_nav.registry: named plug-ins, duplicates rejected, packages imported lazily."""

from __future__ import annotations

import sys
import textwrap

import pytest

from vlm_social_nav.registry import Registry


def first() -> str:
    return "first"


def second() -> str:
    return "second"


def test_register_and_get() -> None:
    things: Registry = Registry("thing")
    assert things.register("a")(first) is first  # the decorator returns what it decorates
    things.add("b", second)
    assert things.get("a") is first and things.get("b") is second
    assert things.names() == ["a", "b"]
    assert list(things) == ["a", "b"] and len(things) == 2
    assert "a" in things and "c" not in things


def test_unknown_name_lists_the_allowed_ones() -> None:
    things: Registry = Registry("thing")
    things.add("b", second)
    things.add("a", first)
    with pytest.raises(ValueError) as error:
        things.get("c")
    assert str(error.value) == "unknown thing 'c': allowed are ['a', 'b']"


def test_a_name_registered_twice_is_an_error() -> None:
    things: Registry = Registry("thing")
    things.add("a", first)
    with pytest.raises(ValueError) as error:
        things.add("a", second)
    here = first.__module__  # test_registry, or tests.test_registry by the import mode
    assert str(error.value) == f"thing 'a' is registered twice ({here}.first and {here}.second)"
    assert things.get("a") is first  # the first registration stands


def test_the_same_object_again_is_not_a_second_plugin() -> None:
    things: Registry = Registry("thing")
    things.add("a", first)
    things.add("a", first)  # a module imported twice (a reload) registers the same object
    assert things.names() == ["a"]


@pytest.mark.parametrize("name", ["", None, 3])
def test_a_name_must_be_a_non_empty_string(name: object) -> None:
    with pytest.raises(ValueError, match="non-empty string"):
        Registry("thing").add(name, first)  # type: ignore[arg-type]


def test_a_plugin_package_is_imported_on_the_first_look_up(tmp_path, monkeypatch) -> None:
    package = tmp_path / "vsn_test_plugins"
    package.mkdir()
    (package / "__init__.py").write_text(
        "from vlm_social_nav.registry import Registry\n"
        'THINGS = Registry("thing", package="vsn_test_plugins")\n'
    )
    for name in ("alpha", "beta", "_private"):
        (package / f"{name}.py").write_text(
            textwrap.dedent(f"""
                from vsn_test_plugins import THINGS

                @THINGS.register("{name.strip("_")}")
                def make():
                    return "{name}"
            """)
        )
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        import vsn_test_plugins

        assert "vsn_test_plugins.alpha" not in sys.modules  # nothing imported yet
        assert vsn_test_plugins.THINGS.names() == ["alpha", "beta"]  # `_private` is skipped
        assert vsn_test_plugins.THINGS.get("beta")() == "beta"
    finally:
        for module in [m for m in sys.modules if m.startswith("vsn_test_plugins")]:
            del sys.modules[module]


def test_a_broken_plugin_fails_every_look_up_not_just_the_first(tmp_path, monkeypatch) -> None:
    package = tmp_path / "vsn_broken_plugins"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "bad.py").write_text("raise RuntimeError('broken plug-in')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    things: Registry = Registry("thing", package="vsn_broken_plugins")
    try:
        for _ in range(2):
            with pytest.raises(RuntimeError, match="broken plug-in"):
                things.names()
    finally:
        for module in [m for m in sys.modules if m.startswith("vsn_broken_plugins")]:
            del sys.modules[module]
