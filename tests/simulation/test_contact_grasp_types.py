r"""The five-finger preset's multi-finger grasps in MuJoCo: each holds its object, and a too-weak grip drops it.

Oracles and tolerances:

* The plan: every pad target at the asked depth in the object (signed distance = pad radius - press, to 1e-9 m),
  its contact normal the surface's, and the normal-force shares those of the balance (`internal_forces`, 1e-12),
  whose forces put no net force (1e-9) or moment (1e-10 N m per N) on the object, each within the friction
  allowed (half of mu = 1);
  a lateral pinch's index is a support at its closed posture whose side's contact lies on the plate (1e-9 m),
  its normal opposite the thumb's.
* Holding (issue 14's "each grasp type of the five-finger preset holds a suitable object"): with a 1 N grip the
  tripod's 30 mm ball (10 g), the spherical grasp's 50 mm ball (30 g), the cylindrical grasp's 30 mm bar (30 g)
  and the lateral pinch's 20 x 4 x 20 mm plate (5 g) move at most 1 mm in the 2 s after their support is removed
  (measured 0.46, 0.29, 0.14 and 0.48 mm); every regulating finger switches to contact once and stays, and
  presses with its set-point to 10 % at the end (measured within 6 %); the lateral pinch's index, a support,
  never switches; the net contact force balances the weight to 1 %; the couplings hold to 1e-3 rad. In the
  tripod, spherical and cylindrical grasps only the pads touch the object (`simulate_grasp`'s
  `link_collisions`; see docs/grasping.md); in the lateral pinch the links too.
* Dropping: with a 0.01 N grip, :math:`\mu \sum_i F_i` (0.02-0.04 N) is below the weight (0.049-0.29 N) and the
  object falls (more than 10 mm in 1 s): the hold test can fail.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("mujoco")
os.environ.setdefault("MUJOCO_GL", "egl")

from smarthand.control.grasp import GripParameters  # noqa: E402
from smarthand.kinematics.grasp import grasp_fingers, plan_grasp  # noqa: E402
from smarthand.kinematics.grasp_forces import internal_forces  # noqa: E402
from smarthand.models import load_scenario  # noqa: E402
from smarthand.models.grasp_objects import grasp_object  # noqa: E402
from smarthand.simulation import scenario_reference  # noqa: E402
from smarthand.simulation.contact import simulate_grasp  # noqa: E402

GRASPS = ("tripod", "spherical", "cylindrical", "lateral_pinch")


@pytest.fixture(scope="module")
def five():
    return load_scenario(None, preset="five-finger")


@pytest.mark.parametrize("grasp", GRASPS)
def test_the_plan_touches_the_surface_and_balances(five, grasp):
    hand, obj = five.hand, grasp_object("five-finger", grasp)
    closed = {n: scenario_reference(five, n)(five.tf)[0] for n in grasp_fingers(hand, grasp)}
    lateral = grasp == "lateral_pinch"
    plan = plan_grasp(hand, obj, grasp=grasp, initial=closed, link_radius=1e-3 if lateral else None)
    assert tuple(f.finger for f in plan.fingers) == grasp_fingers(hand, grasp)
    pads = plan.fingers[:1] if lateral else plan.fingers
    for part in pads:
        assert abs(float(obj.signed_distance(part.target)) - (1.5e-3 - 1e-3)) < 1e-9
        np.testing.assert_allclose(part.normal, -obj.surface_normal(part.target), atol=1e-6)
        assert 0 < part.share <= 1 and 0.25 <= part.reach <= 1 + 1e-12
    if lateral:  # the index a support at its closed posture, its side on the plate, pushing against the thumb
        index = plan.finger("index")
        assert not index.regulated and np.array_equal(index.q_target, closed["index"])
        assert abs(float(obj.signed_distance(index.contact))) < 1e-9
        np.testing.assert_allclose(plan.finger("thumb").normal @ index.normal, -1.0, atol=1e-9)
        return
    points, normals = np.array([f.contact for f in plan.fingers]), np.array([f.normal for f in plan.fingers])
    forces = internal_forces(points, normals, obj.position, 0.5)
    np.testing.assert_allclose(forces.shares, [f.share for f in plan.fingers], atol=1e-12)
    assert max(f.share for f in plan.fingers) == 1.0
    # the identity the shares must satisfy: with their friction, no net force or moment, within half of mu = 1
    f = forces.shares[:, None] * normals + forces.tangential
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-9)
    np.testing.assert_allclose(np.cross(points - obj.position, f).sum(axis=0), 0.0, atol=1e-10)
    assert np.all(np.linalg.norm(forces.tangential, axis=1) <= 0.5 * forces.shares + 1e-9)


@pytest.mark.parametrize("grasp", GRASPS)
def test_each_grasp_holds_its_object(five, grasp):
    r = simulate_grasp(five, grasp=grasp)
    assert r.held and r.max_displacement <= 1e-3, r.max_displacement
    assert r.weight_balance() <= 0.01
    assert r.coupling_error.max() <= 1e-3
    regulated = [f != "index" or grasp != "lateral_pinch" for f in r.fingers]  # a lateral pinch's index: support
    assert all([p for _, p in s] == (["approach", "contact"] if reg else ["approach"])
               for s, reg in zip(r.switches, regulated))  # fmt: skip
    assert len(r.fingers) == len(grasp_fingers(five.hand, grasp))
    # the force loop where a normal leaves the finger's plane: each regulated finger presses with its set-point
    for i, reg in enumerate(regulated):
        if reg:
            assert abs(r.normal_force[i, -1] - r.grip_forces[i]) <= 0.1 * r.grip_forces[i]


@pytest.mark.parametrize("grasp", GRASPS)
def test_a_grip_too_weak_drops_the_object(five, grasp):
    r = simulate_grasp(five, grasp=grasp, grip=GripParameters(grip_force=0.01), hold_time=1.0)
    assert r.friction_limit < r.weight
    assert not r.held and r.max_displacement > 0.01
