"""Tests of the compiled cubic evaluation (`smarthand.trajectory.cubic_kernels`, behind `CubicTrajectory.evaluate`).

Oracle: eqs. 1-3 written with NumPy, as `evaluate` computed them before it was compiled; the two must agree bit
for bit (signs of zeros and NaN included).
"""

from __future__ import annotations

import numpy as np
import pytest

from smarthand.trajectory import cubic_trajectory
from smarthand.trajectory.cubic import CubicTrajectory


def _numpy_evaluate(path, t):
    t = np.asarray(t, dtype=float)
    tc = (np.clip(t, path.t0, path.tf) - path.t0)[..., None]
    inside = ((t >= path.t0) & (t <= path.tf))[..., None]
    A0, A1, A2, A3 = path.coefficients
    p = A0 + tc * (A1 + tc * (A2 + tc * A3))
    v = (A1 + tc * (2 * A2 + 3 * A3 * tc)) * inside
    a = (2 * A2 + 6 * A3 * tc) * inside
    if path.boundary is not None:
        for where, (pb, vb) in ((t == path.t0, path.boundary[:2]), (t == path.tf, path.boundary[2:])):
            p = np.where(where[..., None], pb, p)
            v = np.where(where[..., None], vb, v)
    return p, v, a


PATHS = [
    pytest.param(cubic_trajectory(0.0, (0.1, -0.02), (0.0, 0.0), 20.0, (0.05, 0.03), (0.0, 0.0)), id="paper-like"),
    pytest.param(
        cubic_trajectory(-3.0, (1.0, 2.0, 3.0), (0.1, -0.2, 0.0), 2.5, (0.0, 1.0, -1.0), (0.0, 0.3, 0.0)), id="3d"
    ),
    pytest.param(cubic_trajectory(1.0, 0.5, -1.0, 4.0, 2.0, 0.0), id="1d"),
]


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("boundary", [True, False])
def test_compiled_evaluation_equals_the_numpy_formulas_bit_for_bit(path, boundary):
    if not boundary:
        path = CubicTrajectory(path.coefficients, path.t0, path.tf)
    rng = np.random.default_rng(2)
    span = path.tf - path.t0
    times = [
        path.t0, path.tf, -0.0, 0.0, np.nan, np.inf, -np.inf, path.t0 - 1.0, path.tf + 1.0,
        rng.uniform(path.t0 - span, path.tf + span, 500), np.linspace(path.t0, path.tf, 401),
        np.array([[path.t0, path.tf], [path.tf + 3.0, path.t0 - 1.0]]), np.empty(0),
    ]  # fmt: skip
    for t in times:
        for got, want in zip(path.evaluate(t), _numpy_evaluate(path, t)):
            assert got.shape == want.shape
            np.testing.assert_array_equal(got, want)
            np.testing.assert_array_equal(np.signbit(got), np.signbit(want))
