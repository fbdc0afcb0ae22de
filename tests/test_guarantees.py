"""docs/guarantees.md is checked against the code: every test it cites exists (a promise held
by a test that was renamed or removed is no longer held), every constant it quotes
(`` `module.NAME` = value ``) has that value, and every command it tells the reader to run names
a real file."""
from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "guarantees.md"
FAULTS = ROOT / "tests" / "faults"

#: packages in which a quoted ``module.NAME`` is looked up, in this order
PACKAGES = ("adhesio.dem", "adhesio.powder", "adhesio.study", "adhesio")


def _text() -> str:
    return DOC.read_text(encoding="utf-8")


def _tests_of(module: str) -> set[str]:
    """The test functions defined in tests/faults/<module>.py."""
    path = FAULTS / f"{module}.py"
    assert path.is_file(), f"guarantees.md cites {module}, which is not in tests/faults"
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("test")}


def cited_tests(text: str) -> list[tuple[str, str]]:
    """(module, name pattern) of every test the page cites: ``test_mod::test_name`` and the
    elided ``..._part_...`` that refers to the module cited just before it (a regex)."""
    out, last = [], None
    for m in re.finditer(r"`(?:(test_\w+?)(?:\.py)?::(test_\w+)|(\.\.\.\w*?\.\.\.|\.\.\.\w+))`", text):
        if m.group(1):
            last = m.group(1)
            out.append((last, "^" + re.escape(m.group(2)) + "$"))
        else:
            assert last is not None, f"{m.group(0)} follows no cited test"
            part = m.group(3).strip(".")
            out.append((last, "^test_.*" + re.escape(part) + ".*$"))
    return out


def quoted_constants(text: str) -> list[tuple[str, str, float]]:
    """(module or class, name, value) of every `` `module.NAME` = value`` (a trailing % is a
    fraction in percent)."""
    out = []
    for m in re.finditer(r"`([A-Za-z_]\w*)\.([A-Za-z_]\w*)` = (-?[0-9][0-9.e+-]*)(\s*%)?", text):
        v = float(m.group(3).rstrip("."))
        out.append((m.group(1), m.group(2), v / 100 if m.group(4) else v))
    return out


def _resolve(owner: str, name: str):
    for pkg in PACKAGES:
        try:
            mod = importlib.import_module(f"{pkg}.{owner}")
        except ImportError:
            mod = importlib.import_module(pkg)
            if not hasattr(mod, owner):
                continue
            return getattr(getattr(mod, owner), name)
        return getattr(mod, name)
    raise LookupError(f"{owner}.{name} is in none of {PACKAGES}")


def test_every_cited_test_exists():
    cited = cited_tests(_text())
    assert len(cited) >= 10, cited          # the page cites its tests
    for module, pattern in cited:
        names = _tests_of(module)
        assert any(re.match(pattern, n) for n in names), \
            f"guarantees.md cites {module}::{pattern.strip('^$')}, which tests/faults/{module}.py lacks"


def test_every_quoted_constant_has_its_value():
    quoted = quoted_constants(_text())
    assert len(quoted) >= 4, quoted
    for owner, name, value in quoted:
        assert _resolve(owner, name) == pytest.approx(value, rel=1e-12), f"{owner}.{name}"


def test_every_cited_test_file_exists():
    files = set(re.findall(r"`(test_\w+\.py)`", _text()))
    assert files
    for f in files:
        assert (FAULTS / f).is_file(), f


def test_the_checks_can_fail():
    """The parsers find what a wrong page would get wrong."""
    bad = ("held by `test_damage::test_no_such_test`, `..._nothing_like_it_...`; "
           "`operations.BALANCE_LIMIT` = 20 % and `Simulation.max_move` = 0.5")
    (m1, p1), (m2, p2) = cited_tests(bad)
    assert not any(re.match(p, n) for p in (p1, p2) for n in _tests_of(m1))
    for owner, name, value in quoted_constants(bad):
        assert _resolve(owner, name) != pytest.approx(value)
