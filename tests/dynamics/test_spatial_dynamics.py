"""Tests of the compiled recursive dynamics of spatial fingers, against independent oracles and invariants.

Oracles: the planar Lagrangian dynamics (`smarthand.dynamics.numeric`) on ``spatial_from_planar`` of the paper's
fingers, to 1e-12 relative; Pinocchio built from the exported URDF (``crba`` symmetrised, ``nonLinearEffects``,
``rnea``, ``computeGeneralizedGravity``, energies), to 1e-10 relative, on the paper's fingers and seeded random
chains of 1-5 joints with a random 3D gravity; Pinocchio's own mimic joints for the coupled equations; and a whole
hand, each finger with its gravity through its mount. Invariants: M symmetric positive definite, inverse and
forward dynamics inverse to each other, energy conserved with tau = 0 (DOP853, rtol = atol = 1e-12 over 1 s:
drift at most 1e-8 of the largest kinetic energy reached).

(Named ``test_spatial_dynamics.py``: test directories are not packages, so basenames must be unique.)
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from smarthand._validation import SmarthandError
from smarthand.dynamics import numeric
from smarthand.dynamics.spatial import (
    PAPER_GRAVITY,
    coupled_mass_matrix_and_bias,
    crba_kernel,
    rnea_kernel,
    spatial_bias,
    spatial_forward_dynamics,
    spatial_gravity_vector,
    spatial_inverse_dynamics,
    spatial_kinetic_energy,
    spatial_mass_matrix,
    spatial_mass_matrix_and_bias,
    spatial_model,
    spatial_potential_energy,
)
from smarthand.models import paper_index, paper_thumb
from smarthand.models.spatial import Hand, Mount, Palm, spatial_from_planar
from smarthand.models.urdf import finger_to_urdf, hand_to_urdf
from spatial_chains import random_finger

CHAINS = [(n, seed) for n in range(1, 6) for seed in range(4)]
PAPER = [spatial_from_planar(paper_thumb()), spatial_from_planar(paper_index())]


def _close(got, want, rtol, floor=1e-300):
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    scale = max(float(np.abs(want).max()), floor)
    err = float(np.abs(got - want).max())
    assert err <= rtol * scale, (err / scale, got, want)


def _torque_unit(f, dq, g) -> float:
    # the torques' scale, for comparisons when every entry happens to be small
    reach = 0.1 * f.n_joints
    return 1e-3 * sum(lk.mass for lk in f.links) * reach * (reach * (1 + np.abs(dq).max()) ** 2 + np.linalg.norm(g))


# --- the planar special case ----------------------------------------------------------------------------


@pytest.mark.parametrize("planar", [paper_thumb(), paper_index()], ids=["thumb", "index"])
def test_planar_fingers_agree_with_the_lagrangian_dynamics(planar):
    f = spatial_from_planar(planar)
    rng = np.random.default_rng(21)
    n = planar.n_joints
    for _ in range(20):
        q, dq, ddq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-5, 5, n), rng.uniform(-5, 5, n)
        M0, N0 = numeric.mass_matrix_and_bias(planar, q, dq)  # gravity 9.81 along -y of the plane
        M, b = spatial_mass_matrix_and_bias(f, q, dq)  # default gravity: the paper's (0, -9.81, 0)
        _close(M, M0, 1e-12)
        _close(b, N0, 1e-12)
        _close(spatial_mass_matrix(f, q), M0, 1e-12)
        _close(spatial_gravity_vector(f, q), numeric.gravity_vector(planar, q), 1e-12)
        _close(spatial_bias(f, q, dq, gravity=(0, 0, 0)), numeric.coriolis(planar, q, dq), 1e-12)
        _close(spatial_inverse_dynamics(f, q, dq, ddq), numeric.inverse_dynamics(planar, q, dq, ddq), 1e-12)
        assert spatial_kinetic_energy(f, q, dq) == pytest.approx(numeric.kinetic_energy(planar, q, dq), rel=1e-12)
        # planar potential is zero at joint 1's height, the spatial one at the base origin
        V0 = numeric.potential_energy(planar, q) + 9.81 * sum(planar.masses) * planar.base[1]
        assert spatial_potential_energy(f, q) == pytest.approx(V0, rel=1e-12, abs=1e-15)


# --- Pinocchio on the exported URDF ---------------------------------------------------------------------


def _check_against_pinocchio(pin, f, rng, states=5):
    model = pin.buildModelFromXML(finger_to_urdf(f))
    data = model.createData()
    n = f.n_joints
    assert model.nq == n
    g = rng.normal(size=3)
    g *= rng.uniform(0.5, 15.0) / np.linalg.norm(g)
    model.gravity.linear = g
    for _ in range(states):
        q, dq, ddq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
        unit = _torque_unit(f, dq, g)
        M_pin = pin.crba(model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        M, b = spatial_mass_matrix_and_bias(f, q, dq, gravity=g)
        _close(M, M_pin, 1e-10)
        _close(b, pin.nonLinearEffects(model, data, q, dq), 1e-10, floor=unit)
        _close(spatial_inverse_dynamics(f, q, dq, ddq, gravity=g), pin.rnea(model, data, q, dq, ddq), 1e-10, unit)
        _close(spatial_gravity_vector(f, q, gravity=g), pin.computeGeneralizedGravity(model, data, q), 1e-10, unit)
        T = pin.computeKineticEnergy(model, data, q, dq)
        assert spatial_kinetic_energy(f, q, dq) == pytest.approx(T, rel=1e-10)
        V = pin.computePotentialEnergy(model, data, q)  # -sum m g.c, zero at the base origin like ours
        scale = np.linalg.norm(g) * sum(lk.mass for lk in f.links) * 0.1 * n
        assert abs(spatial_potential_energy(f, q, gravity=g) - V) <= 1e-10 * scale


@pytest.mark.parametrize("f", PAPER, ids=["thumb", "index"])
def test_paper_fingers_agree_with_pinocchio(f):
    _check_against_pinocchio(pytest.importorskip("pinocchio"), f, np.random.default_rng(5), states=10)


@pytest.mark.parametrize("n, seed", CHAINS)
def test_random_chains_agree_with_pinocchio(n, seed):
    rng = np.random.default_rng(1000 * n + seed)
    _check_against_pinocchio(pytest.importorskip("pinocchio"), random_finger(rng, n), rng)


def test_coupled_equations_agree_with_pinocchio_mimic_joints():
    pin = pytest.importorskip("pinocchio")
    f = spatial_from_planar(paper_index())  # q3 = 0.7 q2: joint 3 a URDF mimic of joint 2
    model = pin.buildModelFromXML(finger_to_urdf(f), True)
    assert (model.nq, model.nv) == (2, 2)
    data = model.createData()
    g = np.array([0.4, -9.0, 1.5])
    model.gravity.linear = g
    rng = np.random.default_rng(8)
    for _ in range(10):
        theta, dtheta = rng.uniform(-1.5, 1.5, 2), rng.uniform(-3, 3, 2)
        M, b = coupled_mass_matrix_and_bias(f, theta, dtheta, gravity=g)
        M_pin = pin.crba(model, data, theta)
        _close(M, np.triu(M_pin) + np.triu(M_pin, 1).T, 1e-10)
        _close(b, pin.nonLinearEffects(model, data, theta, dtheta), 1e-10)


def test_a_hand_agrees_with_pinocchio_finger_by_finger():
    pin = pytest.importorskip("pinocchio")
    rng = np.random.default_rng(13)
    fingers = (random_finger(rng, 2, name="a"), random_finger(rng, 3, name="b"), PAPER[0])
    mounts = (Mount((0.02, 0.01, 0.0), (0.3, -0.2, 0.9)), Mount((0.05, -0.01, 0.01), (-1.0, 0.4, 2.0)), Mount())
    palm = Palm("palm", 0.3, (0.03, 0.0, 0.0), ((2e-4, 0, 0), (0, 3e-4, 0), (0, 0, 4e-4)))
    hand = Hand("hand", fingers, mounts, palm, orientation=(0.5, -1.0, 0.3))
    model = pin.buildModelFromXML(hand_to_urdf(hand))
    assert model.nq == 2 + 3 + 2
    model.gravity.linear = hand.gravity  # the palm is the root: Pinocchio's world is the hand frame
    data = model.createData()
    q, dq = rng.uniform(-2, 2, model.nq), rng.uniform(-2, 2, model.nq)
    M_pin = pin.crba(model, data, q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    b_pin = pin.nonLinearEffects(model, data, q, dq)
    for f in fingers:
        idx = [model.joints[model.getJointId(j.name)].idx_q for j in f.joints]
        M, b = spatial_mass_matrix_and_bias(f, q[idx], dq[idx], gravity=hand.finger_gravity(f.name))
        _close(M, M_pin[np.ix_(idx, idx)], 1e-10)
        _close(b, b_pin[idx], 1e-10)


# --- invariants -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("n, seed", CHAINS[::2])
def test_mass_matrix_is_symmetric_positive_definite_and_the_rnea_columns(n, seed):
    rng = np.random.default_rng(50 + 10 * n + seed)
    f = random_finger(rng, n)
    q = rng.uniform(-np.pi, np.pi, n)
    M = spatial_mass_matrix(f, q)
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M)[0] > 0
    zeros = np.zeros(n)
    columns = np.stack([spatial_inverse_dynamics(f, q, zeros, e, gravity=(0, 0, 0)) for e in np.eye(n)], axis=-1)
    _close(M, columns, 1e-13)
    dq, tau = rng.uniform(-2, 2, n), rng.uniform(-0.05, 0.05, n)
    g = (0.0, 3.0, -9.0)
    ddq = spatial_forward_dynamics(f, q, dq, tau, gravity=g)
    _close(spatial_inverse_dynamics(f, q, dq, ddq, gravity=g), tau, 1e-10, floor=_torque_unit(f, dq, g))


@pytest.mark.parametrize("f", [PAPER[1], random_finger(np.random.default_rng(99), 4)], ids=["index", "random4"])
def test_energy_is_conserved_without_torque(f):
    n = f.n_joints
    g = np.array([1.0, -9.0, 3.0])

    def rhs(t, x):
        return np.concatenate([x[n:], spatial_forward_dynamics(f, x[:n], x[n:], np.zeros(n), gravity=g)])

    def energy(x):
        return spatial_kinetic_energy(f, x[:n], x[n:]) + spatial_potential_energy(f, x[:n], gravity=g)

    x0 = np.concatenate([np.full(n, 0.3), np.full(n, 1.0)])
    sol = solve_ivp(rhs, (0.0, 1.0), x0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=False)
    assert sol.success
    E = np.array([energy(x) for x in sol.y.T])
    T_max = max(spatial_kinetic_energy(f, x[:n], x[n:]) for x in sol.y.T)
    assert np.abs(E - E[0]).max() <= 1e-8 * T_max


# --- the model data and the kernels ----------------------------------------------------------------------


def test_model_is_packed_once_read_only_and_the_kernels_write_in_place():
    f = PAPER[1]
    model = spatial_model(f)
    assert spatial_model(spatial_from_planar(paper_index())) is model  # cached on the equal finger
    assert model.n == 3 and model.inertias.shape == (3, 3, 3) and not model.axes.flags.writeable
    np.testing.assert_array_equal(model.coupling, f.coupling_matrix)
    q, dq = np.array([0.2, 0.4, 0.28]), np.array([1.0, -1.0, -0.7])
    M, tau = np.empty((3, 3)), np.empty(3)
    crba_kernel(*model.arrays, q, M)
    rnea_kernel(*model.arrays, q, dq, np.zeros(3), np.array(PAPER_GRAVITY), tau)
    M2, b2 = spatial_mass_matrix_and_bias(f, q, dq)
    np.testing.assert_array_equal(M, M2)
    np.testing.assert_array_equal(tau, b2)


def test_wrong_shapes_are_refused_naming_the_argument():
    f = PAPER[0]
    with pytest.raises(SmarthandError, match=r"`q` must have shape \(2,\), got \(3,\)"):
        spatial_mass_matrix(f, [0, 0, 0])
    with pytest.raises(SmarthandError, match=r"`gravity` must have shape \(3,\), got \(2,\)"):
        spatial_bias(f, [0, 0], [0, 0], gravity=(0, -9.81))
    with pytest.raises(SmarthandError, match=r"`tau` must have shape \(2,\)"):
        spatial_forward_dynamics(f, [0, 0], [0, 0], [0])
    with pytest.raises(SmarthandError, match=r"`dtheta` must have shape \(2,\)"):
        coupled_mass_matrix_and_bias(f, [0, 0], [0])
