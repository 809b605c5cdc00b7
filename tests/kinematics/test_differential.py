"""Tests of joint rates from fingertip rates (eqs. 14-15): identities with the Jacobian, differences of IK, errors."""

from __future__ import annotations

import numpy as np
import pytest

from smarthand import Finger, SmarthandError, default_scenario, paper_index, paper_thumb
from smarthand.kinematics import (
    SingularConfigurationError,
    inverse_kinematics,
    jacobian,
    jacobian_dot,
    joint_accelerations,
    joint_velocities,
)
from smarthand.trajectory import cubic_trajectory

#: J dq = v and J ddq + Jdot dq = a hold to rounding amplified by the Jacobian's condition number:
#: 1e-14 cond(J S) relative to |v| and |a|.
RTOL_ID = 1e-14


def _interior(f, rng, m):
    """`m` joint configurations inside the joint limits, 2 degrees away from every bound [rad]."""
    box = f.independent_limits + np.radians([2.0, -2.0])
    return rng.uniform(box[:, 0], box[:, 1], (m, f.n_independent)) @ f.coupling_matrix.T


FINGERS = [pytest.param(paper_thumb(), id="thumb"), pytest.param(paper_index(), id="index")]


@pytest.mark.parametrize("f", FINGERS)
def test_velocities_reproduce_the_fingertip_velocity(f):
    rng = np.random.default_rng(1)
    q = _interior(f, rng, 200)
    v = rng.uniform(-0.05, 0.05, (200, 2))
    dq = joint_velocities(f, q, v)
    assert dq.shape == (200, f.n_joints)
    cond = np.linalg.cond(jacobian(f, q) @ f.coupling_matrix)
    err = np.linalg.norm((jacobian(f, q) @ dq[..., None])[..., 0] - v, axis=-1)
    assert np.all(err <= RTOL_ID * cond * np.linalg.norm(v, axis=-1))
    # the rates respect the coupling (index: dq3 = 0.7 dq2) to rounding, 1e-15 relative
    S = f.coupling_matrix
    np.testing.assert_allclose(dq, dq @ np.linalg.pinv(S).T @ S.T, rtol=1e-15, atol=1e-15 * np.abs(dq).max())


@pytest.mark.parametrize("f", FINGERS)
def test_accelerations_reproduce_the_fingertip_acceleration(f):
    rng = np.random.default_rng(2)
    q = _interior(f, rng, 200)
    dq = joint_velocities(f, q, rng.uniform(-0.05, 0.05, (200, 2)))
    a = rng.uniform(-0.05, 0.05, (200, 2))
    ddq = joint_accelerations(f, q, dq, a)
    J, dJ = jacobian(f, q), jacobian_dot(f, q, dq)
    got = (J @ ddq[..., None] + dJ @ dq[..., None])[..., 0]
    cond = np.linalg.cond(J @ f.coupling_matrix)
    scale = np.linalg.norm(a, axis=-1) + np.linalg.norm((dJ @ dq[..., None])[..., 0], axis=-1)
    assert np.all(np.linalg.norm(got - a, axis=-1) <= RTOL_ID * cond * scale)


def test_thumb_velocities_are_the_inverse_jacobian_eq_14():
    f = paper_thumb()
    q = np.array([0.7, -0.9])
    v = np.array([0.01, -0.02])
    np.testing.assert_allclose(joint_velocities(f, q, v), np.linalg.inv(jacobian(f, q)) @ v, rtol=1e-14)
    dq = joint_velocities(f, q, v)
    a = np.array([0.003, 0.004])
    want = np.linalg.inv(jacobian(f, q)) @ (a - jacobian_dot(f, q, dq) @ dq)  # eq. 15
    np.testing.assert_allclose(joint_accelerations(f, q, dq, a), want, rtol=1e-14)


@pytest.mark.parametrize(("name", "method"), [("thumb", "analytic"), ("thumb", "newton"), ("index", "newton")])
def test_rates_match_finite_differences_of_inverse_kinematics_along_a_path(name, method):
    # the paper's fingertip path (Table 1) traversed in 1 s; IK at t + k h, k = -2..2, and five-point
    # stencils with h = 1e-3 s: truncation h^4 |q^(5)| / 30 ~ 1e-12, rounding eps |q| / h^2 ~ 1e-10 in ddq
    setup = default_scenario().fingers[name]
    f, path = setup.finger, setup.path
    traj = cubic_trajectory(0.0, path.start, path.start_velocity, 1.0, path.end, path.end_velocity)
    h = 1e-3
    for t in (0.1, 0.5, 0.9):
        p, v, a = traj.evaluate(t + h * np.arange(-2, 3))
        res = inverse_kinematics(f, p, method=method)
        assert res.success
        q = res.q
        dq_fd = (q[0] - 8 * q[1] + 8 * q[3] - q[4]) / (12 * h)
        ddq_fd = (-q[0] + 16 * q[1] - 30 * q[2] + 16 * q[3] - q[4]) / (12 * h**2)
        dq = joint_velocities(f, q[2], v[2])
        ddq = joint_accelerations(f, q[2], dq, a[2])
        np.testing.assert_allclose(dq, dq_fd, rtol=0, atol=1e-9 * (1 + np.abs(dq).max()))
        np.testing.assert_allclose(ddq, ddq_fd, rtol=0, atol=1e-7 * (1 + np.abs(ddq).max()))


def test_batches_and_single_points_agree():
    f = paper_index()
    rng = np.random.default_rng(4)
    q = _interior(f, rng, 12).reshape(3, 4, 3)
    v = rng.uniform(-1, 1, (3, 4, 2))
    a = rng.uniform(-1, 1, (3, 4, 2))
    dq = joint_velocities(f, q, v)
    ddq = joint_accelerations(f, q, dq, a)
    assert dq.shape == ddq.shape == (3, 4, 3)
    for idx in np.ndindex(3, 4):
        np.testing.assert_allclose(dq[idx], joint_velocities(f, q[idx], v[idx]), rtol=1e-14)
        np.testing.assert_allclose(ddq[idx], joint_accelerations(f, q[idx], dq[idx], a[idx]), rtol=1e-14)


def test_near_singular_but_regular_configuration_is_accepted():
    # q2 = 1e-6 rad: singular-value ratio ~ 2.5e-7, above the 1e-8 threshold
    dq = joint_velocities(paper_thumb(), [0.5, -1e-6], [0.0, 1e-3])
    assert np.all(np.isfinite(dq))


# --- bad input -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("f", "q"), [(paper_thumb(), [0.3, 0.0]), (paper_index(), [0.2, 0.0, 0.0])], ids=["thumb", "index"]
)
def test_straight_finger_is_singular(f, q):
    msg = (
        rf"the Jacobian of finger '{f.name}' is singular at q = \[0\.\d+, 0\.0(, 0\.0)?\] rad "
        r"\(singular-value ratio .* < 1e-08\); the fingertip velocity does not determine the joint rates there"
    )
    with pytest.raises(SingularConfigurationError, match=msg):
        joint_velocities(f, q, [0.0, 0.01])
    with pytest.raises(SingularConfigurationError, match=msg):
        joint_accelerations(f, q, np.zeros(f.n_joints), [0.0, 0.01])
    assert issubclass(SingularConfigurationError, SmarthandError)


def test_singular_error_names_the_singular_configuration_of_a_batch():
    f = paper_thumb()
    q = np.array([[0.5, -0.5], [0.25, 0.0], [0.5, -1.0]])
    with pytest.raises(SingularConfigurationError, match=r"singular at q = \[0\.25, 0\.0\] rad"):
        joint_velocities(f, q, np.zeros((3, 2)))


@pytest.mark.parametrize("n", [1, 3])
def test_uncoupled_finger_without_two_coordinates(n):
    f = Finger(name="odd", lengths=(0.04,) * n, masses=(1.0,) * n, inertias=(1.0,) * n, joint_limits=((0, 1),) * n)
    msg = (
        rf"finger 'odd' has {n} independent coordinates; joint rates from fingertip rates need exactly 2 "
        r"\(use a coupling\)"
    )
    with pytest.raises(SmarthandError, match=msg):
        joint_velocities(f, np.full(n, 0.3), [0.0, 0.01])
    with pytest.raises(SmarthandError, match=msg):
        joint_accelerations(f, np.full(n, 0.3), np.zeros(n), [0.0, 0.01])


def test_wrong_shape_of_q_or_dq():
    f = paper_index()
    with pytest.raises(SmarthandError, match=r"`q` must have shape \(\.\.\., 3\) for finger 'index', got \(2,\)"):
        joint_velocities(f, [0.1, 0.2], [0.0, 0.0])
    with pytest.raises(SmarthandError, match=r"`dq` must have shape \(\.\.\., 3\) for finger 'index', got \(2,\)"):
        joint_accelerations(f, [0.1, 0.2, 0.1], [0.0, 0.0], [0.0, 0.0])


# --- messages the rest of this module does not match (from the message audit, tests/test_messages.py) ----

Q3 = np.array([0.3, 0.5, 0.35])  # an index-finger configuration (q3 = 0.7 q2)


def test_joint_velocities_refuse_v_of_the_wrong_shape():
    with pytest.raises(SmarthandError, match=r"`v` must have shape \(2,\) to match `q`, got \(3,\)"):
        joint_velocities(paper_index(), Q3, [0.1, 0.0, 0.0])


def test_joint_accelerations_refuse_a_of_the_wrong_shape():
    with pytest.raises(SmarthandError, match=r"`a` must have shape \(2,\) to match `q`, got \(4, 2\)"):
        joint_accelerations(paper_index(), Q3, np.zeros(3), np.zeros((4, 2)))


def test_joint_accelerations_broadcast_q_against_dq_or_name_both():
    # one posture, five rates: each row is the call on that row alone; shapes that do not broadcast are refused
    dq = np.linspace(-0.2, 0.3, 15).reshape(5, 3)
    a = np.linspace(-0.01, 0.02, 10).reshape(5, 2)
    ddq = joint_accelerations(paper_index(), Q3, dq, a)
    for i in range(5):
        np.testing.assert_array_equal(ddq[i], joint_accelerations(paper_index(), Q3, dq[i], a[i]))
    with pytest.raises(SmarthandError, match=r"`dq` of shape \(5, 3\) must broadcast against `q` of shape \(4, 3\)"):
        joint_accelerations(paper_index(), np.tile(Q3, (4, 1)), dq, np.zeros((4, 2)))
    with pytest.raises(SmarthandError, match=r"`a` must have shape \(5, 2\) to match `q`, got \(2,\)"):
        joint_accelerations(paper_index(), Q3, dq, np.zeros(2))


def test_joint_velocities_at_a_straight_finger_name_the_configuration():
    with pytest.raises(
        SingularConfigurationError,
        match=r"the Jacobian of finger 'thumb' is singular at q = \[0\.3, 0\.0\] rad "
        r"\(singular-value ratio .* < 1e-08\)",
    ):
        joint_velocities(paper_thumb(), [0.3, 0.0], [0.01, 0.0])


# --- spatial fingers ------------------------------------------------------------------------------------------


def test_spatial_joint_rates_reproduce_the_fingertip_rates():
    # oracle: the Jacobian itself, J dq = v and J ddq + dJ dq = a, for rates in its range
    from smarthand.kinematics.spatial import fingertip_jacobian, jacobian_dot_times_rate
    from smarthand.models.hand_presets import load_hand_preset

    rng = np.random.default_rng(5)
    for preset in ("five-finger", "anatomical"):
        for finger in load_hand_preset(preset).hand.fingers:
            S = finger.coupling_matrix
            theta = rng.uniform(0.2, 0.6, (9, S.shape[1]))
            q = theta @ S.T
            J = fingertip_jacobian(finger, q)
            v = np.einsum("mij,mj->mi", J @ S, rng.normal(size=theta.shape))  # in the range, by construction
            a = np.einsum("mij,mj->mi", J @ S, rng.normal(size=theta.shape))
            dq = joint_velocities(finger, q, v)
            np.testing.assert_allclose(np.einsum("mij,mj->mi", J, dq), v, atol=1e-12)
            ddq = joint_accelerations(finger, q, dq, a)
            lhs = np.einsum("mij,mj->mi", J, ddq) + jacobian_dot_times_rate(finger, q, dq)
            np.testing.assert_allclose(lhs, a, atol=1e-11)


def test_a_spatial_velocity_the_fingertip_cannot_have_is_refused():
    from smarthand.models.hand_presets import load_hand_preset

    middle = load_hand_preset("five-finger").hand.finger("middle")  # flexes in its own plane, z = 0
    q = middle.coupling_matrix @ np.array([0.3, 0.5])
    with pytest.raises(SmarthandError, match="points where the fingertip cannot move"):
        joint_velocities(middle, q, [0.0, 0.0, 0.01])


def test_a_redundant_spatial_chain_is_refused():
    from tests.spatial_chains import random_finger

    finger = random_finger(np.random.default_rng(0), 4)
    with pytest.raises(
        SmarthandError, match="4 independent coordinates; joint rates from fingertip rates need at most 3"
    ):
        joint_velocities(finger, np.zeros(4), np.zeros(3))
