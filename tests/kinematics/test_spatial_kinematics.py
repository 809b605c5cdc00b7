"""Tests of spatial forward kinematics and fingertip Jacobians, against independent oracles.

Oracles: the planar kinematics (`smarthand.kinematics.forward`) on ``spatial_from_planar`` of the paper's fingers,
to 1e-12 relative; Pinocchio built from the exported URDF (frame placements, ``getFrameJacobian`` in
LOCAL_WORLD_ALIGNED and the classical acceleration at zero joint acceleration), to 1e-10 relative, on seeded random
chains of 1-5 joints; central finite differences of the position and of ``J(q + dq t) dq``.

(Named ``test_spatial_kinematics.py``: test directories are not packages, so basenames must be unique.)
"""

from __future__ import annotations

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.kinematics import forward_kinematics, jacobian, jacobian_dot, link_points
from smarthand.kinematics.spatial import (
    axis_rotation,
    coupled_fingertip_jacobian,
    coupled_jacobian_dot_times_rate,
    fingertip_jacobian,
    fingertip_position,
    hand_fingertip_position,
    jacobian_dot_times_rate,
    link_frames,
)
from smarthand.models import paper_index, paper_thumb
from smarthand.models.spatial import Hand, Mount, rpy_matrix, spatial_from_planar
from smarthand.models.urdf import finger_to_urdf
from spatial_chains import random_finger

CHAINS = [(n, seed) for n in range(1, 6) for seed in range(4)]


def _close(got, want, rtol, floor=1e-300):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    scale = max(float(np.abs(want).max()), floor)
    err = float(np.abs(got - want).max())
    assert err <= rtol * scale, (err / scale, got, want)


# --- the planar special case ----------------------------------------------------------------------------


@pytest.mark.parametrize("planar", [paper_thumb(), paper_index()], ids=["thumb", "index"])
def test_planar_fingers_agree_with_the_planar_kinematics(planar):
    f = spatial_from_planar(planar)
    rng = np.random.default_rng(11)
    n = planar.n_joints
    for _ in range(20):
        q, dq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-5, 5, n)
        p = fingertip_position(f, q)
        _close(p[:2], forward_kinematics(planar, q), 1e-12)
        assert p[2] == 0.0
        _close(link_frames(f, q).positions[:, :2], link_points(planar, q)[:-1], 1e-12, floor=planar.reach)
        J = fingertip_jacobian(f, q)
        _close(J[:2], jacobian(planar, q), 1e-12)
        assert np.all(J[2] == 0.0)
        _close(jacobian_dot_times_rate(f, q, dq)[:2], jacobian_dot(planar, q, dq) @ dq, 1e-12)


# --- Pinocchio on the exported URDF ---------------------------------------------------------------------


@pytest.mark.parametrize("n, seed", CHAINS)
def test_random_chains_agree_with_pinocchio(n, seed):
    pin = pytest.importorskip("pinocchio")
    rng = np.random.default_rng(100 * n + seed)
    f = random_finger(rng, n)
    model = pin.buildModelFromXML(finger_to_urdf(f))
    data = model.createData()
    tip = model.getFrameId(f"{f.name}_tip")
    for _ in range(5):
        q, dq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)
        pin.forwardKinematics(model, data, q, dq, np.zeros(n))
        pin.updateFramePlacements(model, data)
        frames = link_frames(f, q)
        for k, joint in enumerate(f.joints):
            oMi = data.oMi[model.getJointId(joint.name)]
            _close(frames.positions[k], oMi.translation, 1e-10, floor=0.05)
            _close(frames.rotations[k], oMi.rotation, 1e-10)
        _close(frames.tip, data.oMf[tip].translation, 1e-10, floor=0.05)
        J = pin.computeFrameJacobian(model, data, q, tip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        J = np.reshape(J, (6, n))[:3]
        _close(fingertip_jacobian(f, q), J, 1e-10)
        pin.forwardKinematics(model, data, q, dq, np.zeros(n))
        acc = pin.getFrameClassicalAcceleration(model, data, tip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
        _close(jacobian_dot_times_rate(f, q, dq), acc, 1e-10)


# --- finite differences ---------------------------------------------------------------------------------


@pytest.mark.parametrize("n, seed", CHAINS[::3])
def test_jacobian_and_its_rate_match_central_differences(n, seed):
    rng = np.random.default_rng(7 * n + seed)
    f = random_finger(rng, n)
    q, dq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n)
    h = 1e-6
    fd = np.stack(
        [(fingertip_position(f, q + h * e) - fingertip_position(f, q - h * e)) / (2 * h) for e in np.eye(n)], axis=-1
    )
    _close(fingertip_jacobian(f, q), fd, 1e-7)
    t = 1e-5
    fd_rate = (fingertip_jacobian(f, q + t * dq) @ dq - fingertip_jacobian(f, q - t * dq) @ dq) / (2 * t)
    _close(jacobian_dot_times_rate(f, q, dq), fd_rate, 1e-7)


def test_coupled_versions_are_the_joint_ones_times_the_coupling():
    S = ((1.0, 0.0), (0.0, 1.0), (0.0, 0.7), (0.4, 0.0))
    rng = np.random.default_rng(3)
    f = random_finger(rng, 4, coupling=S)
    S = np.array(S)
    theta, dtheta = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
    q, dq = S @ theta, S @ dtheta
    np.testing.assert_allclose(coupled_fingertip_jacobian(f, theta), fingertip_jacobian(f, q) @ S, rtol=0, atol=1e-17)
    np.testing.assert_array_equal(coupled_jacobian_dot_times_rate(f, theta, dtheta), jacobian_dot_times_rate(f, q, dq))
    t = 1e-5
    Jt = coupled_fingertip_jacobian
    fd = (Jt(f, theta + t * dtheta) - Jt(f, theta - t * dtheta)) / (2 * t)
    _close(coupled_jacobian_dot_times_rate(f, theta, dtheta), fd @ dtheta, 1e-7)


# --- batches, frames, the hand, refusals ----------------------------------------------------------------


def test_batches_are_the_samples_stacked():
    rng = np.random.default_rng(5)
    f = random_finger(rng, 3)
    q, dq = rng.uniform(-2, 2, (2, 4, 3)), rng.uniform(-2, 2, (2, 4, 3))
    frames = link_frames(f, q)
    assert frames.positions.shape == (2, 4, 3, 3) and frames.rotations.shape == (2, 4, 3, 3, 3)
    J, a = fingertip_jacobian(f, q), jacobian_dot_times_rate(f, q, dq)
    assert J.shape == (2, 4, 3, 3) and a.shape == (2, 4, 3)
    for i, j in np.ndindex(2, 4):
        np.testing.assert_allclose(J[i, j], fingertip_jacobian(f, q[i, j]), rtol=0, atol=1e-17)
        np.testing.assert_allclose(a[i, j], jacobian_dot_times_rate(f, q[i, j], dq[i, j]), rtol=0, atol=1e-15)


def test_axis_rotation_is_rodrigues():
    np.testing.assert_allclose(axis_rotation((0, 0, 1), 0.3), rpy_matrix((0, 0, 0.3)), atol=1e-16)
    a = np.array([1.0, 2.0, 2.0]) / 3.0
    R = axis_rotation(a, 1.2)
    np.testing.assert_allclose(R @ a, a, atol=1e-16)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert axis_rotation(a, np.zeros(5)).shape == (5, 3, 3)


def test_hand_fingertip_goes_through_the_mount():
    f = spatial_from_planar(paper_thumb())
    mount = Mount((0.01, -0.02, 0.03), (0.4, -0.2, 1.0))
    hand = Hand("h", (f,), (mount,))
    q = np.array([0.3, -0.5])
    want = mount.rotation @ fingertip_position(f, q) + np.array(mount.xyz)
    np.testing.assert_allclose(hand_fingertip_position(hand, "thumb", q), want, rtol=0, atol=1e-17)
    with pytest.raises(SmarthandError, match=r"hand 'h' has no finger 'index'; its fingers are \['thumb'\]"):
        hand_fingertip_position(hand, "index", q)


def test_wrong_shapes_are_refused_naming_the_argument():
    f = spatial_from_planar(paper_index())
    with pytest.raises(SmarthandError, match=r"`q` must have shape \(\.\.\., 3\) for finger 'index', got \(2,\)"):
        fingertip_position(f, [0.1, 0.2])
    with pytest.raises(SmarthandError, match=r"`dq` must have shape \(\.\.\., 3\) for finger 'index', got \(\)"):
        jacobian_dot_times_rate(f, [0.1, 0.2, 0.3], 1.0)
    with pytest.raises(SmarthandError, match=r"`theta` must have shape \(\.\.\., 2\) for finger 'index', got \(3,\)"):
        coupled_fingertip_jacobian(f, [0.1, 0.2, 0.3])


def test_hand_link_points_end_at_the_fingertip_and_keep_each_links_length():
    # oracles: hand_fingertip_position (the last point) and the chain's own offsets (rigid links)
    from smarthand.kinematics.spatial import hand_fingertip_position, hand_link_points, link_frames
    from smarthand.models.hand_presets import load_hand_preset

    hand = load_hand_preset("anatomical").hand
    rng = np.random.default_rng(3)
    for finger in hand.fingers:
        q = rng.uniform(-0.5, 0.5, (7, finger.n_joints))
        points = hand_link_points(hand, finger.name, q)
        assert points.shape == (7, finger.n_joints + 1, 3)
        np.testing.assert_allclose(points[:, -1], hand_fingertip_position(hand, finger.name, q), atol=1e-15)
        frames = link_frames(finger, q)
        local = np.concatenate([frames.positions, frames.tip[:, None]], axis=1)
        np.testing.assert_allclose(
            np.linalg.norm(np.diff(points, axis=1), axis=-1),
            np.linalg.norm(np.diff(local, axis=1), axis=-1),
            atol=1e-15,
        )
