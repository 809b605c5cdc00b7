"""Tests of forward kinematics and Jacobians (eqs. 8-9, 12, 15, 17-19): closed forms, finite differences, invariants."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarthand import Finger, SmarthandError, paper_index, paper_thumb
from smarthand.kinematics import coupled_jacobian, forward_kinematics, jacobian, jacobian_dot, link_points

#: Closed forms agree to rounding of a few terms of size <= reach (0.1 m): 1e-15 m.
ATOL_CLOSED = 1e-15
#: Central differences with step H [rad or s]: truncation H^2 |p'''| / 6 ~ 1e-13 reach, rounding eps size / H
#: ~ 1e-10 size (size = reach + |base|, the magnitude of the positions differenced); we allow 1e-8 size.
H = 1e-6
FD_RTOL = 1e-8


N_LINKS = st.integers(1, 4)


@st.composite
def fingers(draw, n=N_LINKS):
    """Random valid fingers (only the kinematic data matters here) with a base offset."""
    k = draw(n)
    lengths = tuple(draw(st.lists(st.floats(1e-3, 1.0), min_size=k, max_size=k)))
    return Finger(
        name="random",
        lengths=lengths,
        masses=(1.0,) * k,
        inertias=(1.0,) * k,
        joint_limits=((-np.pi, np.pi),) * k,
        base=(draw(st.floats(-1, 1)), draw(st.floats(-1, 1))),
    )


angles = st.floats(-2 * np.pi, 2 * np.pi)


def _q(draw_list, n):
    return np.array(draw_list[:n])


def _size(f):
    """Largest coordinate a point of `f` can have [m]: rounding errors of positions scale with it."""
    return f.reach + np.abs(f.base).max()


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)


# --- closed forms ---------------------------------------------------------------------------------


def test_thumb_is_eqs_8_9(rng):
    f = paper_thumb()
    L1, L2 = f.lengths
    q = rng.uniform(-np.pi, np.pi, (200, 2))
    q1, q2 = q.T
    X = L1 * np.cos(q1) + L2 * np.cos(q1 + q2)
    Y = L1 * np.sin(q1) + L2 * np.sin(q1 + q2)
    np.testing.assert_allclose(forward_kinematics(f, q), np.stack([X, Y], -1), rtol=0, atol=ATOL_CLOSED)
    J = np.empty((200, 2, 2))
    J[:, 0, 0] = -L1 * np.sin(q1) - L2 * np.sin(q1 + q2)
    J[:, 0, 1] = -L2 * np.sin(q1 + q2)
    J[:, 1, 0] = L1 * np.cos(q1) + L2 * np.cos(q1 + q2)
    J[:, 1, 1] = L2 * np.cos(q1 + q2)
    np.testing.assert_allclose(jacobian(f, q), J, rtol=0, atol=ATOL_CLOSED)


def test_index_is_eq_17_with_offset_d(rng):
    d = 0.012  # the paper's base offset along x
    f0 = paper_index()
    f = Finger(f0.name, f0.lengths, f0.masses, f0.inertias, f0.joint_limits, base=(d, 0.0), coupling=f0.coupling)
    L1, L2, L3 = f.lengths
    q = rng.uniform(-np.pi, np.pi, (200, 3))
    q1, q2, q3 = q.T
    X = d + L1 * np.cos(q1) + L2 * np.cos(q1 + q2) + L3 * np.cos(q1 + q2 + q3)
    Y = L1 * np.sin(q1) + L2 * np.sin(q1 + q2) + L3 * np.sin(q1 + q2 + q3)
    np.testing.assert_allclose(forward_kinematics(f, q), np.stack([X, Y], -1), rtol=0, atol=ATOL_CLOSED)


def test_index_coupling_gives_eqs_18_19(rng):
    # with q3 = 0.7 q2 the residuals f1, f2 of eqs. 18-19 vanish at the forward-kinematics point
    f = paper_index()
    L1, L2, L3 = f.lengths
    theta = rng.uniform(0, 1.5, (100, 2))
    X, Y = forward_kinematics(f, theta @ f.coupling_matrix.T).T
    t1, t2 = theta.T
    f1 = L1 * np.cos(t1) + L2 * np.cos(t1 + t2) + L3 * np.cos(t1 + 1.7 * t2) - X
    f2 = L1 * np.sin(t1) + L2 * np.sin(t1 + t2) + L3 * np.sin(t1 + 1.7 * t2) - Y
    np.testing.assert_allclose(f1, 0.0, atol=ATOL_CLOSED)
    np.testing.assert_allclose(f2, 0.0, atol=ATOL_CLOSED)


def test_straight_finger_points_along_x():
    f = paper_index()
    np.testing.assert_allclose(forward_kinematics(f, np.zeros(3)), [0.110, 0.0], atol=ATOL_CLOSED)
    np.testing.assert_allclose(forward_kinematics(f, [np.pi / 2, 0, 0]), [0.0, 0.110], atol=ATOL_CLOSED)


def test_link_points_of_the_paper_thumb():
    f = paper_thumb()
    pts = link_points(f, [np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(pts, [[0, 0], [0, 0.04], [0.04, 0.04]], atol=ATOL_CLOSED)


# --- identities and invariants over random fingers ------------------------------------------------


@settings(deadline=None, max_examples=80, derandomize=True)
@given(fingers(), st.lists(angles, min_size=4, max_size=4))
def test_link_points_geometry(f, qs):
    q = _q(qs, f.n_joints)
    pts = link_points(f, q)
    assert pts.shape == (f.n_joints + 1, 2)
    np.testing.assert_array_equal(pts[0], f.base)
    np.testing.assert_allclose(pts[-1], forward_kinematics(f, q), rtol=0, atol=1e-15 * _size(f))
    # each link keeps its length; its direction is the absolute angle phi_k = q_1 + ... + q_k
    seg = np.diff(pts, axis=0)
    np.testing.assert_allclose(np.linalg.norm(seg, axis=1), f.lengths, rtol=0, atol=1e-15 * _size(f))
    phi = np.cumsum(q)
    want = np.c_[np.cos(phi), np.sin(phi)] * np.array(f.lengths)[:, None]
    np.testing.assert_allclose(seg, want, rtol=0, atol=1e-15 * _size(f))


@settings(deadline=None, max_examples=80, derandomize=True)
@given(fingers(), st.lists(angles, min_size=4, max_size=4), st.floats(-np.pi, np.pi))
def test_rotating_joint_1_rotates_the_finger_about_the_base(f, qs, alpha):
    q = _q(qs, f.n_joints)
    c, s = np.cos(alpha), np.sin(alpha)
    R = np.array([[c, -s], [s, c]])
    b = np.asarray(f.base)
    turned = q.copy()
    turned[0] += alpha
    want = b + R @ (forward_kinematics(f, q) - b)
    np.testing.assert_allclose(forward_kinematics(f, turned), want, rtol=0, atol=1e-14 * _size(f))
    np.testing.assert_allclose(jacobian(f, turned), R @ jacobian(f, q), rtol=0, atol=1e-14 * f.reach)


@settings(deadline=None, max_examples=80, derandomize=True)
@given(fingers(), st.lists(angles, min_size=4, max_size=4))
def test_jacobian_matches_central_differences(f, qs):
    q = _q(qs, f.n_joints)
    n = f.n_joints
    fd = np.empty((2, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = H
        fd[:, j] = (forward_kinematics(f, q + e) - forward_kinematics(f, q - e)) / (2 * H)
    np.testing.assert_allclose(jacobian(f, q), fd, rtol=0, atol=FD_RTOL * _size(f))


@settings(deadline=None, max_examples=80, derandomize=True)
@given(fingers(), st.lists(angles, min_size=4, max_size=4), st.lists(st.floats(-5, 5), min_size=4, max_size=4))
def test_jacobian_dot_matches_differences_along_a_line(f, qs, dqs):
    # along q(t) = q0 + dq t: dJ/dt = (J(q0 + dq H) - J(q0 - dq H)) / 2H and d^2p/dt^2 = Jdot dq
    q0, dq = _q(qs, f.n_joints), _q(dqs, f.n_joints)
    speed = 1.0 + np.abs(dq).sum()
    fd = (jacobian(f, q0 + dq * H) - jacobian(f, q0 - dq * H)) / (2 * H)
    dJ = jacobian_dot(f, q0, dq)
    np.testing.assert_allclose(dJ, fd, rtol=0, atol=FD_RTOL * _size(f) * speed**2)
    h2 = 1e-4  # second difference: truncation h2^2 |p''''| / 12, rounding 4 eps reach / h2^2 ~ 1e-8 reach
    acc = (
        forward_kinematics(f, q0 + dq * h2) - 2 * forward_kinematics(f, q0) + forward_kinematics(f, q0 - dq * h2)
    ) / h2**2
    np.testing.assert_allclose(dJ @ dq, acc, rtol=0, atol=1e-6 * _size(f) * speed**4)


def test_coupled_jacobian_is_J_S_and_the_derivative_in_theta(rng):
    f = paper_index()
    S = f.coupling_matrix
    for theta in rng.uniform(0, 1.5, (20, 2)):
        q = S @ theta
        Jt = coupled_jacobian(f, q)
        np.testing.assert_allclose(Jt, jacobian(f, q) @ S, rtol=0, atol=ATOL_CLOSED)
        fd = np.column_stack(
            [
                (forward_kinematics(f, S @ (theta + e)) - forward_kinematics(f, S @ (theta - e))) / (2 * H)
                for e in H * np.eye(2)
            ]
        )
        np.testing.assert_allclose(Jt, fd, rtol=0, atol=FD_RTOL * f.reach)


def test_batches_match_single_evaluations(rng):
    f = paper_index()
    q = rng.uniform(-1, 1, (4, 5, 3))
    dq = rng.uniform(-1, 1, (4, 5, 3))
    p, J, dJ, pts = forward_kinematics(f, q), jacobian(f, q), jacobian_dot(f, q, dq), link_points(f, q)
    assert p.shape == (4, 5, 2) and J.shape == (4, 5, 2, 3) and dJ.shape == (4, 5, 2, 3) and pts.shape == (4, 5, 4, 2)
    assert coupled_jacobian(f, q).shape == (4, 5, 2, 2)
    for idx in np.ndindex(4, 5):
        np.testing.assert_array_equal(p[idx], forward_kinematics(f, q[idx]))
        np.testing.assert_array_equal(J[idx], jacobian(f, q[idx]))
        np.testing.assert_array_equal(dJ[idx], jacobian_dot(f, q[idx], dq[idx]))
        np.testing.assert_array_equal(pts[idx], link_points(f, q[idx]))


# --- bad input -----------------------------------------------------------------------------------


@pytest.mark.parametrize("func", [forward_kinematics, jacobian, link_points, coupled_jacobian])
@pytest.mark.parametrize(
    ("q", "shape"), [([0.1, 0.2, 0.3], r"\(3,\)"), (0.5, r"\(\)"), (np.zeros((4, 1)), r"\(4, 1\)")]
)
def test_wrong_shape_of_q(func, q, shape):
    with pytest.raises(SmarthandError, match=rf"`q` must have shape \(\.\.\., 2\) for finger 'thumb', got {shape}"):
        func(paper_thumb(), q)


def test_wrong_shape_of_dq():
    with pytest.raises(SmarthandError, match=r"`dq` must have shape \(\.\.\., 3\) for finger 'index', got \(2,\)"):
        jacobian_dot(paper_index(), np.zeros(3), np.zeros(2))
    with pytest.raises(SmarthandError, match=r"`q` must have shape \(\.\.\., 3\) for finger 'index', got \(2,\)"):
        jacobian_dot(paper_index(), np.zeros(2), np.zeros(3))
