"""Boundary checks shared by the public API.

Every message names the argument, the value it got and what was expected, so
that a user can fix the call from the message alone.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["as_array", "check_finite", "check_square_symmetric", "SmarthandError"]


class SmarthandError(ValueError):
    """Base class of the errors raised for invalid input to smarthand."""


def as_array(value: ArrayLike, name: str, shape: tuple[int | None, ...] | None = None) -> NDArray[np.float64]:
    """Return `value` as a finite float array, checking its shape.

    Parameters
    ----------
    value : array_like
        The input.
    name : str
        The argument's name, used in the error message.
    shape : tuple of int or None, optional
        Expected shape; ``None`` entries match any length. A leading ``...`` is
        not supported: pass the full shape.

    Raises
    ------
    SmarthandError
        If the value is not numeric, not finite, or of the wrong shape.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise SmarthandError(f"`{name}` must be numeric, got {value!r}") from None
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape))
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
            raise SmarthandError(f"`{name}` must have shape {want}, got {arr.shape}")
    check_finite(arr, name)
    return arr


def check_finite(arr: NDArray[np.float64], name: str, *, locate: bool = False) -> None:
    """Raise `SmarthandError` naming `name` if `arr` holds NaN or infinity.

    With `locate`, the message also gives the index of the first such entry (in C order).
    """
    if not np.all(np.isfinite(arr)):
        if locate:
            index = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            raise SmarthandError(f"`{name}` must be finite (no NaN or inf), got {arr[index]} at index {index}")
        bad = arr[~np.isfinite(arr)].flat[0]
        raise SmarthandError(f"`{name}` must be finite, got {bad}")


def check_square_symmetric(arr: NDArray[np.float64], name: str, size: int, *, rtol: float = 1e-12) -> None:
    """Check that `arr` is a ``size x size`` symmetric matrix."""
    if arr.shape != (size, size):
        raise SmarthandError(f"`{name}` must have shape ({size}, {size}), got {arr.shape}")
    asym = float(np.max(np.abs(arr - arr.T)))
    if asym > rtol * max(1.0, float(np.max(np.abs(arr)))):
        raise SmarthandError(f"`{name}` must be symmetric; max |{name} - {name}.T| is {asym:.3g}")
