"""The posture-free torque bound against the inverse dynamics itself (planar Lagrangian, spatial RNEA)."""

from __future__ import annotations

import numpy as np
import pytest

from smarthand.dynamics.finger_dynamics import finger_mass_matrix_and_bias
from smarthand.dynamics.torque_bound import MARGIN, torque_bound
from smarthand.models import paper_index, paper_thumb
from smarthand.models.finger import Finger
from smarthand.models.hand_presets import load_hand_preset
from smarthand.models.spatial import spatial_from_planar

FINGERS = [paper_thumb(), paper_index()] + [
    f for preset in ("five-finger", "anatomical") for f in load_hand_preset(preset).hand.fingers
]


def _torque(finger, q, dq, ddq, gravity):
    M, N = finger_mass_matrix_and_bias(finger, q, dq, gravity=gravity)
    return M @ ddq + N


@pytest.mark.parametrize("finger", FINGERS, ids=lambda f: f"{type(f).__name__}-{f.name}")
def test_the_bound_holds_at_random_states(finger):
    # 400 states per finger: postures over twice the joint range, rates and accelerations over six decades,
    # gravity of 9.81 m/s^2 in random directions (a planar finger's along -y); tolerance: none (tau <= bound)
    rng = np.random.default_rng(7)
    n = finger.n_joints
    lo, hi = finger.limits_array.T
    planar = isinstance(finger, Finger)
    bound = torque_bound(finger, 9.81)
    worst = 0.0
    for _ in range(400):
        q = rng.uniform(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo))
        dq = rng.standard_normal(n) * 10.0 ** rng.uniform(-2, 2)
        ddq = rng.standard_normal(n) * 10.0 ** rng.uniform(-2, 4)
        g = 9.81 if planar else 9.81 * (lambda v: v / np.linalg.norm(v))(rng.standard_normal(3))
        tau = np.abs(_torque(finger, q, dq, ddq, g)).max()
        b = bound(dq, ddq)
        assert tau <= b, (q, dq, ddq)
        worst = max(worst, tau / b)
    assert worst > 0.5  # and close: the largest |tau| / bound seen was 0.87-0.98 per finger


@pytest.mark.parametrize("finger", FINGERS, ids=lambda f: f"{type(f).__name__}-{f.name}")
def test_the_bound_holds_where_the_rates_alone_make_the_torque(finger):
    # no acceleration, no gravity: the Coriolis and centrifugal torques against the 2 V^2 term, which the states
    # above rarely probe; it is loose here (the largest |tau| / bound seen: 0.075-0.115 per finger)
    rng = np.random.default_rng(8)
    n = finger.n_joints
    lo, hi = finger.limits_array.T
    bound = torque_bound(finger, 0.0)
    worst = 0.0
    for _ in range(400):
        q = rng.uniform(lo - 0.5 * (hi - lo), hi + 0.5 * (hi - lo))
        dq = rng.standard_normal(n) * 10.0 ** rng.uniform(-1, 2)
        tau = np.abs(_torque(finger, q, dq, np.zeros(n), 0.0 if isinstance(finger, Finger) else np.zeros(3))).max()
        assert tau <= bound(dq, np.zeros(n)), (q, dq)
        worst = max(worst, tau / bound(dq, np.zeros(n)))
    assert worst > 0.05


def test_the_bound_is_attained_by_one_link_at_rest_level():
    # one link, horizontal (q = 0), at rest: tau = (m c^2 + I) ddq + m g c, which is the bound itself
    link = Finger("one", lengths=(0.05,), masses=(0.02,), inertias=(4e-6,), joint_limits=((-1.0, 1.0),), com=(0.03,))
    bound = torque_bound(link, 9.81)
    ddq = np.array([3.0])
    tau = _torque(link, np.zeros(1), np.zeros(1), ddq, 9.81)[0]
    exact = (0.02 * 0.03**2 + 4e-6) * 3.0 + 0.02 * 9.81 * 0.03
    assert tau == pytest.approx(exact, rel=1e-14)
    assert bound(np.zeros(1), ddq) == pytest.approx(exact, rel=2 * MARGIN)
    assert bound(np.zeros(1), ddq) >= tau


def test_the_planar_finger_and_its_spatial_form_have_one_bound():
    for finger in (paper_thumb(), paper_index()):
        a, b = torque_bound(finger, 9.81), torque_bound(spatial_from_planar(finger), [0.0, -9.81, 0.0])
        assert a.inertial == pytest.approx(b.inertial, rel=1e-15) and a.gravity == pytest.approx(b.gravity, rel=1e-15)
        np.testing.assert_array_equal(a.vector, [a.inertial, a.gravity])


def test_only_the_gravity_magnitude_enters():
    index = load_hand_preset("five-finger").hand.fingers[1]
    assert torque_bound(index, [0.0, 0.0, -9.81]) == torque_bound(index, [9.81, 0.0, 0.0])
    assert torque_bound(index, [0.0, 0.0, 0.0]).gravity == 0.0
