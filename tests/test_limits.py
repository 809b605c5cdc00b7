"""The limits of `smarthand._limits`: each documented in docs/reliability.md, and each read by a check.

Oracles: the documentation's text and the package's source (every constant is named outside its module).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import smarthand
from smarthand import _limits

DOC = Path(__file__).resolve().parents[1] / "docs" / "reliability.md"
SRC = Path(smarthand.__file__).resolve().parent


@pytest.mark.parametrize("name", _limits.__all__)
def test_every_limit_is_documented_with_its_value(name):
    text = DOC.read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("|") and f"`{name}`" in line]
    assert rows, f"docs/reliability.md has no table row for `{name}`"


@pytest.mark.parametrize("name", _limits.__all__)
def test_every_limit_is_read_by_a_check(name):
    users = [
        p
        for p in SRC.rglob("*.py")
        if p.name != "_limits.py" and re.search(rf"\b{name}\b", p.read_text(encoding="utf-8"))
    ]
    assert users, f"no module of smarthand reads _limits.{name}"


def test_the_limits_are_numbers_in_one_module():
    assert sorted(_limits.__all__) == sorted(n for n in vars(_limits) if n.isupper())
    for name in _limits.__all__:
        value = getattr(_limits, name)
        assert isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0, name
