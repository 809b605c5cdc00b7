"""Read-only containers that compare and hash by value, for the frozen dataclasses of `smarthand.models`.

A frozen dataclass compares and hashes by its fields, which fails for a field that is a dict (it does not
hash) or an ndarray (its ``==`` is an array). Such fields are stored instead as

* a `FrozenMap`: a read-only mapping, equal to any mapping with the same items (in any order, as for dicts),
  hashed by its items;
* a read-only ndarray (`read_only_array`: a copy with ``flags.writeable = False``), compared through
  `array_key`: shape, dtype and bytes, so two arrays are equal when they are bit for bit the same.

Values of either kind can then serve as keys of `functools.lru_cache`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["FrozenMap", "array_key", "freeze", "read_only_array"]

K = TypeVar("K")
V = TypeVar("V")


class FrozenMap(Mapping[K, V]):
    """A read-only mapping that hashes by its items; it keeps the order of `items`.

    Parameters
    ----------
    items : mapping or iterable of (key, value) pairs
        Copied; values must be hashable for `hash` to work.
    """

    __slots__ = ("_data", "_hash")

    def __init__(self, items: Mapping[K, V] | Any = ()) -> None:
        self._data: dict[K, V] = dict(items)
        self._hash: int | None = None

    def __getitem__(self, key: K) -> V:
        return self._data[key]

    def __iter__(self) -> Iterator[K]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, FrozenMap):
            return self._data == other._data
        if isinstance(other, Mapping):
            return self._data == dict(other.items())
        return NotImplemented

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(frozenset(self._data.items()))
        return self._hash

    def __repr__(self) -> str:
        return f"FrozenMap({self._data!r})"

    def __reduce__(self):
        return (type(self), (self._data,))


def freeze(value: Any) -> Any:
    """`value` with every mapping in it made a `FrozenMap` and every list a tuple, recursively."""
    if isinstance(value, Mapping):
        return FrozenMap({k: freeze(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(freeze(v) for v in value)
    return value


def read_only_array(value: ArrayLike) -> NDArray[Any]:
    """A read-only copy of `value` (the caller's array is neither frozen nor shared)."""
    out = np.array(value, copy=True)
    out.flags.writeable = False
    return out


def array_key(a: NDArray[Any]) -> tuple[tuple[int, ...], str, bytes]:
    """What identifies an array's value: its shape, dtype and bytes (C order)."""
    return a.shape, a.dtype.str, a.tobytes()
