r"""The desired motion tabulated at every RK4 stage time, as the compiled kernels read it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from smarthand._hermite import compiled_hermite
from smarthand.kinematics.reference import JointReference

__all__ = ["reference_table"]


def reference_table(
    reference: JointReference | Callable, times: NDArray[np.float64], n: int, *, out: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """:math:`q_d, \\dot q_d, \\ddot q_d` at ascending `times`, shape (len(times), 3, n) [rad, rad/s, rad/s^2].

    A `JointReference` is evaluated in compiled code from its nodes (the same
    quintic Hermite interpolant, `smarthand._hermite`); any other callable
    ``t -> (q_d, dq_d, ddq_d)`` is called once on `times`.

    Parameters
    ----------
    reference : JointReference or callable
        The desired motion.
    times : ndarray, shape (S,)
        Ascending times [s].
    n : int
        Number of joints.
    out : ndarray, shape (S, 3, n), optional
        C-contiguous array to write into (e.g. a slice of a batch's table); default a new one.
    """
    times = np.ascontiguousarray(times, dtype=float)
    out = np.empty((len(times), 3, n)) if out is None else out
    if isinstance(reference, JointReference):
        compiled_hermite()(*reference.node_values, times, out)
        return out
    q_d, dq_d, ddq_d = (np.asarray(a, dtype=float).reshape(len(times), n) for a in reference(times))
    out[:, 0], out[:, 1], out[:, 2] = q_d, dq_d, ddq_d
    return out
