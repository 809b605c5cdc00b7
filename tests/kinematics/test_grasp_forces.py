r"""The internal-force balance of a grasp and the posture at which a pad meets a surface, against closed forms.

* Two opposite pads (the pinch): equal shares and no friction, to 1e-12.
* Three pads in a plane at 120 deg round a ball: equal shares, no friction (the normals sum to zero), 1e-9.
* Three pads at 90 deg (two opposite, one across): the lone third cannot be balanced by normals alone; with
  friction 0 the programme is infeasible (refused), with friction 1 it balances: the third's share is the
  smallest and the friction used balances its push, to 1e-9 N.
* Every pad pushing one way: refused at any friction below 1 (a one-line error).
* `surface_posture`: the fingertip at the asked signed distance from a sphere, a box and a cylinder to 1e-10 m,
  within the joint limits; an object out of reach gives None.
* `GraspObject.signed_distance`: closed forms for points on the axes, inside and outside, a cylinder turned about x
  and a box turned 30 deg about z (asymmetric: a transposed rotation fails it); bad contacts are one-line errors.
"""

from __future__ import annotations

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.kinematics.grasp_contacts import surface_posture
from smarthand.kinematics.grasp_forces import internal_forces
from smarthand.kinematics.spatial import fingertip_position
from smarthand.models import load_scenario
from smarthand.models.mjcf import GraspObject


def test_two_opposite_pads_share_equally_without_friction():
    f = internal_forces([[-0.01, 0, 0], [0.01, 0, 0]], [[1, 0, 0], [-1, 0, 0]], [0, 0, 0], 0.5)
    np.testing.assert_allclose(f.shares, [1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(f.friction_needed, 0.0, atol=1e-12)


def test_three_pads_at_120_degrees_share_equally():
    angles = np.radians([90.0, 210.0, 330.0])
    points = 0.02 * np.stack([np.cos(angles), np.sin(angles), 0 * angles], 1)
    f = internal_forces(points, -points / 0.02, [0, 0, 0], 0.5)
    np.testing.assert_allclose(f.shares, 1.0, atol=1e-9)
    np.testing.assert_allclose(f.friction_needed, 0.0, atol=1e-9)


def test_a_lone_push_needs_friction_and_is_refused_without():
    points = np.array([[-0.01, 0, 0], [0.01, 0, 0], [0, -0.01, 0]])
    normals = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0]])
    with pytest.raises(SmarthandError, match=r"^the 3 contacts cannot balance within friction 0: "):
        internal_forces(points, normals, [0, 0, 0], 0.0)
    f = internal_forces(points, normals, [0, 0, 0], 1.0)
    net = sum(f.shares[i] * normals[i] + f.tangential[i] for i in range(3))
    moment = sum(np.cross(points[i], f.shares[i] * normals[i] + f.tangential[i]) for i in range(3))
    np.testing.assert_allclose(net, 0.0, atol=1e-9)
    np.testing.assert_allclose(moment, 0.0, atol=1e-11)
    assert f.shares[2] == min(f.shares) and np.all(f.friction_needed <= 1.0 + 1e-9)


@pytest.mark.parametrize(
    "points, normals",
    [([], []), ([[0, 0, 0], [1, 0, 0]], [[1, 0, 0]]), ([[0, 0, 0], [np.nan, 0, 0]], [[1, 0, 0], [-1, 0, 0]]),
     ([[0, 0, 0], [1, 0, 0]], [[1, 0, 0], [0, 0, 0]])],
    ids=["empty", "mismatched", "nan", "zero-normal"],
)  # fmt: skip
def test_bad_contacts_are_one_line_errors(points, normals):
    with pytest.raises(SmarthandError, match=r"^`points` and `normals` must") as info:
        internal_forces(points, normals, [0, 0, 0], 0.5)
    assert "\n" not in str(info.value)


def test_pads_pushing_one_way_are_refused():
    points = [[0, 0, 0], [0, 0.01, 0]]
    with pytest.raises(SmarthandError, match="cannot balance") as info:
        internal_forces(points, [[1, 0, 0], [1, 0, 0]], [0.01, 0, 0], 0.9)
    assert "\n" not in str(info.value)


def test_signed_distance_closed_forms():
    ball = GraspObject("sphere", (0.04,), 0.01, 1.0, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(ball.signed_distance([[0.05, 0, 0], [0, 0, 0]]), [0.03, -0.02], atol=1e-15)
    box = GraspObject("box", (0.02, 0.04, 0.06), 0.01, 1.0, (0.01, 0.0, 0.0))
    np.testing.assert_allclose(box.signed_distance([[0.04, 0, 0], [0.01, 0, 0], [0.03, 0.03, 0]]),
                               [0.02, -0.01, np.hypot(0.01, 0.01)], atol=1e-15)  # fmt: skip
    bar = GraspObject("cylinder", (0.02, 0.1), 0.01, 1.0, (0.0, 0.0, 0.0), rpy=(np.pi / 2, 0.0, 0.0))
    # turned about x: its axis along the hand's y, so a point 0.04 m along y is inside, one along z outside
    np.testing.assert_allclose(bar.signed_distance([[0, 0.04, 0], [0, 0, 0.03]]), [-0.01, 0.02], atol=1e-15)
    np.testing.assert_allclose(bar.surface_normal([0, 0, 0.03]), [0, 0, 1], atol=1e-7)
    # an asymmetric turn (yaw 30 deg) of a box: the point 10 mm along the box's own x is on its x face
    yaw = np.radians(30.0)
    tilted = GraspObject("box", (0.02, 0.04, 0.06), 0.01, 1.0, (0.0, 0.0, 0.0), rpy=(0.0, 0.0, yaw))
    own_x = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    np.testing.assert_allclose(tilted.signed_distance([0.03 * own_x, 0.01 * own_x]), [0.02, 0.0], atol=1e-15)
    np.testing.assert_allclose(tilted.surface_normal(0.03 * own_x), own_x, atol=1e-7)
    with pytest.raises(SmarthandError, match="no nearest surface direction"):
        ball.surface_normal([0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def hand():
    return load_scenario(None, preset="five-finger").hand


@pytest.mark.parametrize(
    "obj",
    [
        GraspObject("sphere", (0.05,), 0.01, 1.0, (0.01, 0.0, 0.065)),
        GraspObject("box", (0.02, 0.02, 0.02), 0.01, 1.0, (0.02, 0.0, 0.07)),
        GraspObject("cylinder", (0.03, 0.09), 0.01, 1.0, (0.01, 0.008, 0.06), rpy=(np.pi / 2, 0, 0)),
    ],
    ids=["sphere", "box", "cylinder"],
)
def test_surface_posture_places_the_pad_at_the_level(hand, obj):
    finger, mount = hand.finger("middle"), hand.mount("middle")
    q = surface_posture(finger, mount, obj, 5e-4, np.radians([9.0, 85.0, 59.5]))
    assert q is not None
    tip = mount.rotation @ fingertip_position(finger, q) + np.asarray(mount.xyz)
    assert abs(float(obj.signed_distance(tip)) - 5e-4) < 1e-10
    assert all(j.lower - 1e-12 <= v <= j.upper + 1e-12 for j, v in zip(finger.joints, q))
    np.testing.assert_allclose(q[2], 0.7 * q[1], atol=1e-12)  # the coupling kept


def test_surface_posture_out_of_reach_is_none(hand):
    far = GraspObject("sphere", (0.01,), 0.01, 1.0, (0.5, 0.0, 0.0))
    assert surface_posture(hand.finger("middle"), hand.mount("middle"), far, 5e-4, np.zeros(3)) is None
