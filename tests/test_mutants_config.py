"""The mutation-testing table and accepted list stay valid (tests/mutants.py; make mutants)."""

from __future__ import annotations

import hashlib

import mutants  # tests/mutants.py, the runner of `make mutants` (tests/ is on the path)


def test_the_table_names_existing_modules_and_test_files() -> None:
    modules, pytest_args = mutants.load_table()  # raises SystemExit on a missing file
    assert "eval/judge.py" in modules and "social/answer.py" in modules
    assert all(tests for tests in modules.values())
    assert set(pytest_args) <= set(modules)


def test_the_env_table_names_modules_of_the_table() -> None:
    """[env]: each module's variables, for a module the table has (SystemExit otherwise); the
    kernels run with numba's JIT off, so mutmut's trampolines replace plain functions."""
    modules, _ = mutants.load_table()
    env = mutants.load_env()
    assert set(env) <= set(modules)
    assert env["planner/kernels.py"] == {"NUMBA_DISABLE_JIT": "1"}


def test_every_accepted_survivor_belongs_to_a_module_of_the_table() -> None:
    modules, _ = mutants.load_table()
    for name, (mark, reason) in mutants.load_accepted().items():
        module = name.removeprefix("vlm_social_nav.").rsplit(".", 1)[0].replace(".", "/") + ".py"
        assert module in modules, name
        assert len(mark) == 8 and int(mark, 16) >= 0 and reason.strip(), name


def test_the_fingerprint_reads_only_the_changed_lines() -> None:
    diff = "--- a.py\n+++ a.py\n@@ -1,3 +1,3 @@\n x = 1\n-    y = a < b\n+    y = a <= b\n z\n"
    expected = hashlib.sha1(b"y = a < b\ny = a <= b").hexdigest()[:8]
    assert mutants.fingerprint(diff) == expected
    moved = diff.replace("@@ -1,3 +1,3 @@", "@@ -40,3 +40,3 @@").replace(" x = 1", " x = 2")
    assert mutants.fingerprint(moved) == expected
