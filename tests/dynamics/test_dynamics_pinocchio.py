"""Cross-implementation tests: smarthand's dynamics and kinematics against Pinocchio's planar chain.

The finger becomes a chain of revolute z joints: joint 1 at the base, joint k+1 translated by L_k
along the x axis of link k; link k carries its mass at ``(com[k], 0, 0)`` with inertia
``diag(0, 0, I_k)`` about the centre of mass; gravity is ``(0, -g, 0)``. Agreement is to 1e-12
relative (to the largest entry) for M, C + G, G, tau and the fingertip kinematics, and to
1e-14 cond(M) for accelerations from ABA.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarthand import Finger, paper_index, paper_thumb
from smarthand.dynamics import (
    STANDARD_GRAVITY,
    forward_dynamics,
    gravity_vector,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    nonlinear_terms,
    potential_energy,
)
from smarthand.kinematics import forward_kinematics, jacobian, jacobian_dot, link_points
from strategies import GRAVITY, fingers

pin = pytest.importorskip("pinocchio")

RTOL = 1e-12


def build_model(f: Finger, g: float):
    """Pinocchio model of `f` with a frame ``tip`` at the fingertip."""
    model = pin.Model()
    parent = 0
    for k in range(f.n_joints):
        offset = (f.base[0], f.base[1], 0.0) if k == 0 else (f.lengths[k - 1], 0.0, 0.0)
        jid = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array(offset)), f"joint{k + 1}")
        inertia = pin.Inertia(f.masses[k], np.array([f.com[k], 0.0, 0.0]), np.diag([0.0, 0.0, f.inertias[k]]))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    tip = pin.SE3(np.eye(3), np.array([f.lengths[-1], 0.0, 0.0]))
    model.addFrame(pin.Frame("tip", parent, tip, pin.FrameType.OP_FRAME))
    model.gravity.linear = np.array([0.0, -g, 0.0])
    return model


def _close(got, want, rtol=RTOL, floor=1e-300):
    """Agreement to `rtol` of the largest entry of `want`, or of `floor` when all entries (nearly) vanish."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    scale = max(np.abs(want).max(), floor)
    err = np.abs(got - want).max()
    assert err <= rtol * scale, (err / scale, got, want)


def check_dynamics(f, q, v, tau, g):
    model = build_model(f, g)
    data = model.createData()
    n = f.n_joints
    M_pin = pin.crba(model, data, q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T  # crba fills the upper triangle
    M = mass_matrix(f, q)
    _close(M, M_pin)
    # torque scale of the model: when every torque vanishes (levers of zero length) rounding is relative to it
    unit = 1e-3 * sum(f.masses) * f.reach * (f.reach * (1 + np.abs(v).max()) ** 2 + g)
    _close(nonlinear_terms(f, q, v, g=g), pin.rnea(model, data, q, v, np.zeros(n)), floor=unit)  # C + G
    _close(gravity_vector(f, q, g=g), pin.computeGeneralizedGravity(model, data, q), floor=unit)
    a = 0.01 * v
    _close(inverse_dynamics(f, q, v, a, g=g), pin.rnea(model, data, q, v, a), floor=unit)
    ddq_pin = pin.aba(model, data, q, v, tau)
    # accelerations scale: as given, or the torque unit over the smallest eigenvalue of M when they vanish
    scale = max(np.abs(ddq_pin).max() + np.abs(np.linalg.solve(M, tau)).max(), unit / np.linalg.eigvalsh(M)[0])
    assert np.abs(forward_dynamics(f, q, v, tau, g=g) - ddq_pin).max() <= 1e-14 * np.linalg.cond(M) * scale
    # energies: Pinocchio's potential is -sum m g'c with the absolute height; ours is zero at joint 1
    assert kinetic_energy(f, q, v) == pytest.approx(pin.computeKineticEnergy(model, data, q, v), rel=RTOL, abs=1e-300)
    V_pin = pin.computePotentialEnergy(model, data, q) - g * sum(f.masses) * f.base[1]
    assert abs(potential_energy(f, q, g=g) - V_pin) <= RTOL * g * sum(f.masses) * (f.reach + abs(f.base[1]))


def check_kinematics(f, q, v):
    model = build_model(f, 0.0)
    data = model.createData()
    fid = model.getFrameId("tip")
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    size = f.reach + np.abs(f.base).max()
    np.testing.assert_allclose(forward_kinematics(f, q), data.oMf[fid].translation[:2], rtol=0, atol=1e-15 * size)
    joints = np.array([data.oMi[k].translation[:2] for k in range(1, f.n_joints + 1)])
    np.testing.assert_allclose(link_points(f, q)[:-1], joints, rtol=0, atol=1e-15 * size)
    J_pin = np.reshape(pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED), (6, -1))
    np.testing.assert_allclose(jacobian(f, q), J_pin[:2], rtol=0, atol=1e-15 * size)
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    pin.updateFramePlacements(model, data)
    dJ_pin = np.reshape(
        pin.getFrameJacobianTimeVariation(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED), (6, -1)
    )
    np.testing.assert_allclose(jacobian_dot(f, q, v), dJ_pin[:2], rtol=0, atol=1e-14 * size * (1 + np.abs(v).sum()))


# --- the paper's fingers -----------------------------------------------------------------------------


@pytest.mark.parametrize("f", [paper_thumb(), paper_index()], ids=["thumb", "index"])
@pytest.mark.parametrize("g", [0.0, STANDARD_GRAVITY], ids=["no-gravity", "gravity"])
def test_paper_fingers_agree_with_pinocchio(f, g):
    rng = np.random.default_rng(7)
    n = f.n_joints
    for _ in range(25):
        q = rng.uniform(-np.pi, np.pi, n)
        v = rng.uniform(-5, 5, n)
        tau = rng.uniform(-0.02, 0.02, n)
        check_dynamics(f, q, v, tau, g)
        check_kinematics(f, q, v)


def test_crba_lower_triangle_and_paper_straight_finger():
    # a documented configuration: the straight thumb, where M11 = I1 + I2 + m1 r1^2 + m2 (L1 + r2)^2
    f = paper_thumb()
    model = build_model(f, STANDARD_GRAVITY)
    data = model.createData()
    M = pin.crba(model, data, np.zeros(2))
    (L1, _), (m1, m2), (I1, I2), (r1, r2) = f.lengths, f.masses, f.inertias, f.com
    assert M[0, 0] == pytest.approx(I1 + I2 + m1 * r1**2 + m2 * (L1 + r2) ** 2, rel=1e-14)
    assert mass_matrix(f, np.zeros(2))[0, 0] == pytest.approx(M[0, 0], rel=1e-14)


# --- random fingers and configurations ---------------------------------------------------------------


vectors = st.lists(st.floats(-np.pi, np.pi, allow_subnormal=False), min_size=4, max_size=4).map(np.array)


@settings(deadline=None, max_examples=100, derandomize=True)
@given(fingers(), vectors, vectors, vectors, GRAVITY)
def test_random_fingers_agree_with_pinocchio(f, q, v, tau, g):
    n = f.n_joints
    check_dynamics(f, q[:n], 2 * v[:n], 0.01 * tau[:n], g)
    check_kinematics(f, q[:n], 2 * v[:n])
