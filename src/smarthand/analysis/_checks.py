"""Argument checks shared by the studies of this stage (messages name the argument, the value and the expectation)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from smarthand._validation import SmarthandError


def positive_int(value, name: str) -> int:
    """`value` if it is an integer >= 1 (not a bool), else a `SmarthandError` naming `name`."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise SmarthandError(f"`{name}` must be a positive integer, got {value!r}")
    return value


def choice(values: Sequence[str], allowed: Sequence[str], name: str) -> list[str]:
    """`values` as a list if it is non-empty and each is one of `allowed`, else a `SmarthandError` naming `name`."""
    values = list(values)
    bad = [v for v in values if v not in allowed]
    if not values or bad:
        raise SmarthandError(f"`{name}` must be a non-empty list of {sorted(allowed)}, got {values!r}")
    return values
