"""Tests of the compiled planar joint rates (`smarthand.kinematics.rates_kernels`, behind `joint_rates`).

Oracles: the NumPy Jacobian and its derivative (`smarthand.kinematics.forward`) solved by `numpy.linalg.solve`,
finite differences of inverse kinematics along a path, and the singular and shape errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from smarthand import SmarthandError, paper_index, paper_thumb
from smarthand.kinematics import (
    SingularConfigurationError,
    coupled_jacobian,
    forward_kinematics,
    inverse_kinematics,
    jacobian_dot,
    joint_accelerations,
    joint_velocities,
)
from smarthand.kinematics.differential import joint_rates

FINGERS = [pytest.param(paper_thumb(), id="thumb"), pytest.param(paper_index(), id="index")]


def _interior(f, rng, shape):
    box = f.independent_limits + np.radians([2.0, -2.0])
    return rng.uniform(box[:, 0], box[:, 1], shape + (f.n_independent,)) @ f.coupling_matrix.T


def _lstsq_rates(f, q, v, a):
    """The rates by `numpy.linalg.solve` on the NumPy Jacobian: an independent implementation."""
    S = f.coupling_matrix
    Jt = coupled_jacobian(f, q)
    dq = np.linalg.solve(Jt, v[..., None])[..., 0] @ S.T
    dJq = (jacobian_dot(f, q, dq) @ dq[..., None])[..., 0]
    return dq, np.linalg.solve(Jt, (a - dJq)[..., None])[..., 0] @ S.T


@pytest.mark.parametrize("f", FINGERS)
@pytest.mark.parametrize("shape", [(), (1,), (300,), (4, 5)])
def test_compiled_rates_equal_a_linear_solve_of_the_numpy_jacobian(f, shape):
    rng = np.random.default_rng(7)
    q = _interior(f, rng, shape)
    v = rng.uniform(-0.05, 0.05, shape + (2,))
    a = rng.uniform(-0.5, 0.5, shape + (2,))
    dq, ddq = joint_rates(f, q, v, a)
    dq_ref, ddq_ref = _lstsq_rates(f, q, v, a)
    assert dq.shape == ddq.shape == q.shape
    np.testing.assert_allclose(dq, dq_ref, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(ddq, ddq_ref, rtol=1e-11, atol=1e-12)
    # the separate entry points run the same kernel: the same numbers
    np.testing.assert_array_equal(joint_velocities(f, q, v), dq)
    np.testing.assert_array_equal(joint_accelerations(f, q, dq, a), ddq)


@pytest.mark.parametrize("f", FINGERS)
def test_rates_are_the_derivative_of_inverse_kinematics_along_a_path(f):
    # a circle through an interior configuration: q(t) by IK, its central differences against the rates
    rng = np.random.default_rng(3)
    centre = forward_kinematics(f, _interior(f, rng, ()))
    w, r, h = 0.7, 0.002, 1e-4
    t = np.linspace(0.0, 1.0, 11)

    def tip(t):
        return centre + r * np.stack([np.cos(w * t), np.sin(w * t)], axis=-1)

    def q_of(t):
        return inverse_kinematics(f, tip(t), method="newton").q

    v = r * w * np.stack([-np.sin(w * t), np.cos(w * t)], axis=-1)
    a = -(w**2) * (tip(t) - centre)
    dq, ddq = joint_rates(f, q_of(t), v, a)
    q_plus, q0, q_minus = q_of(t + h), q_of(t), q_of(t - h)
    np.testing.assert_allclose(dq, (q_plus - q_minus) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(ddq, (q_plus - 2 * q0 + q_minus) / h**2, atol=2e-4)


@pytest.mark.parametrize("f", FINGERS)
def test_a_straight_finger_is_singular_and_reported_at_its_worst_configuration(f):
    rng = np.random.default_rng(0)
    q = _interior(f, rng, (5,))
    q[3] = 0.0  # straight: J S has rank 1
    v = np.full((5, 2), 0.01)
    for call in (
        lambda: joint_rates(f, q, v, v),
        lambda: joint_velocities(f, q, v),
        lambda: joint_accelerations(f, q, np.zeros_like(q), v),
    ):
        with pytest.raises(SingularConfigurationError, match=r"singular at q = \[0\.0, 0\.0.*ratio 0\.00e\+00 < 1e-08"):
            call()


def test_shape_errors_name_the_argument():
    f = paper_index()
    q = np.zeros((4, 3)) + [0.1, -0.5, -0.35]
    with pytest.raises(SmarthandError, match=r"`q` must have shape \(\.\.\., 3\)"):
        joint_rates(f, q[:, :2], np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(SmarthandError, match=r"`v` must have shape \(4, 2\) to match `q`, got \(4, 3\)"):
        joint_rates(f, q, np.zeros((4, 3)), np.zeros((4, 2)))
    with pytest.raises(SmarthandError, match=r"`a` must have shape \(4, 2\) to match `q`, got \(3, 2\)"):
        joint_rates(f, q, np.zeros((4, 2)), np.zeros((3, 2)))
    with pytest.raises(SmarthandError, match=r"`a` must have shape \(4, 2\) to match `q`, got \(2,\)"):
        joint_accelerations(f, q, np.zeros((4, 3)), np.zeros(2))
    with pytest.raises(SmarthandError, match=r"`dq` must have shape \(\.\.\., 3\)"):
        joint_accelerations(f, q, np.zeros((4, 2)), np.zeros((4, 2)))
