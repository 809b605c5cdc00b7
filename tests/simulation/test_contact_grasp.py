r"""The paper's pinch in MuJoCo: planning, the grasp controller's switching, holding and falling.

Oracles and tolerances:

* Planning: the pad targets and pre-contact points lie on the faces' normals at the pad radius (minus the press
  depth, plus the clearance) to 1e-15 m, the IK postures place the fingertip there to 1e-9 m, and an object out of
  reach is refused in one line.
* Switching (a synthetic force signal, no MuJoCo): a force crossing the detection threshold for less than the dwell
  never switches (no chattering), one held for the dwell switches once, and the release needs the force below the
  lower threshold (hysteresis).
* Contact law at rest (closed form): with the finger at rest at its latched point, the torque is
  :math:`G(q) + J^T F_d n` to 1e-15 N m; in motion, off the latched point and with the force loop's integral, it is
  the module docstring's formula with :math:`b`, :math:`x`, :math:`J` from the dynamics and kinematics stages'
  checked functions to 1e-15 N m (the controller evaluates them by its own faster paths).
* The pinch (issue 14's first "must show"): a 10 g cube of friction 1 with a 1 N grip moves at most 1 mm in the 2 s
  after its support is removed (measured 0.054 mm), the net contact force balances its weight to 1 % over the last
  0.5 s (measured 2e-10), the index's coupling :math:`q_3 = 0.7 q_2` holds to 1e-3 rad (measured 8e-6 rad), both
  fingers switch to contact once and stay there, and the normal forces are 1 N to 1 % at the end.
* The fall, from the closed form :math:`\mu \cdot 2 F_{grip} < m g`: with 0.04 N and :math:`\mu = 1`
  (0.08 N < 0.0981 N) the same pinch drops the object (more than 10 mm in the window): the hold test can fail.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.control.controllers import make_controller
from smarthand.control.grasp import GraspController, GripParameters, SampledLaw
from smarthand.dynamics.spatial import spatial_mass_matrix_and_bias
from smarthand.kinematics.grasp import plan_grasp
from smarthand.kinematics.spatial import fingertip_jacobian, fingertip_position
from smarthand.models import load_scenario
from smarthand.models.hand_presets import scenario_hand
from smarthand.models.mjcf import GraspObject, square_object
from smarthand.simulation import scenario_reference


@pytest.fixture(scope="module")
def paper():
    return load_scenario(None, preset="paper")


@pytest.fixture(scope="module")
def plan(paper):
    closed = {name: scenario_reference(paper, name)(paper.tf)[0] for name in ("thumb", "index")}
    return plan_grasp(scenario_hand(paper), square_object(paper), initial=closed)


def test_pinch_plan_geometry(paper, plan):
    hand = scenario_hand(paper)
    thumb, index = plan.finger("thumb"), plan.finger("index")
    assert np.array_equal(index.normal, [1.0, 0.0, 0.0]) and np.array_equal(thumb.normal, [-1.0, 0.0, 0.0])
    for part in (thumb, index):
        assert np.abs(part.target - (part.contact - (1.5e-3 - 1e-3) * part.normal)).max() <= 1e-15
        assert np.abs(part.pre_contact - (part.contact - (1.5e-3 + 3e-3) * part.normal)).max() <= 1e-15
        finger = hand.finger(part.finger)
        assert np.abs(fingertip_position(finger, part.q_pre) - part.pre_contact_base).max() <= 1e-9
        assert np.abs(fingertip_position(finger, part.q_target) - part.target_base).max() <= 1e-9
        assert finger.within_limits(part.q_target[None])[0]
    assert thumb.contact[1] == index.contact[1]  # one height: collinear grip forces
    assert abs(plan.offset) <= 0.005 - 1.5e-3


def test_unreachable_grasp_is_refused_in_one_line(paper):
    far = GraspObject("box", (0.01, 0.01, 0.01), 0.01, 1.0, (0.2, 0.2, 0.0))
    with pytest.raises(
        SmarthandError, match=r"^the tip_pinch of the box at \(0.2, 0.2, 0.0\) m is unreachable: finger"
    ) as info:
        plan_grasp(scenario_hand(paper), far)
    assert "\n" not in str(info.value)


def test_grasp_type_errors(paper):
    hand, square = scenario_hand(paper), square_object(paper)
    with pytest.raises(SmarthandError, match=r"`grasp` must be one of \['tip_pinch', 'tripod'"):
        plan_grasp(hand, square, grasp="fist")
    with pytest.raises(SmarthandError, match=r"^the lateral_pinch of the box at .* is unreachable: the side of"):
        plan_grasp(hand, square, grasp="lateral_pinch")  # the index's side is nowhere near the square
    with pytest.raises(SmarthandError, match=r"^a tripod needs finger\(s\) \['middle'\], which hand 'paper' lacks"):
        plan_grasp(hand, square, grasp="tripod")
    with pytest.raises(SmarthandError, match=r"^`fingers` of a lateral_pinch must be two distinct names"):
        plan_grasp(hand, square, grasp="lateral_pinch", fingers=("thumb", "index", "thumb"))
    with pytest.raises(SmarthandError, match=r"^`fingers` must be among \['thumb', 'index'\], got 'middle'"):
        plan_grasp(hand, square, grasp="tripod", fingers=("thumb", "index", "middle"))


def _controller(paper, plan, **kwargs):
    hand = scenario_hand(paper)
    part = plan.finger("index")
    q_t = np.array(part.q_target)
    law = SampledLaw(make_controller("pd", paper, "index"), lambda t: (q_t, np.zeros(3), np.zeros(3)))
    return GraspController(hand.finger("index"), paper.gravity_vector("index"), law, part.normal_base,
                           GripParameters(**kwargs)), q_t  # fmt: skip


def test_switching_has_a_dwell_and_hysteresis(paper, plan):
    ctrl, q = _controller(paper, plan)
    h, dq = 1e-3, np.zeros(3)
    t = 0.0
    for k in range(200):  # 2 mN for 4 ms, then 0 for 4 ms: shorter than the 5 ms dwell, never a switch
        force = 2e-3 if (k // 4) % 2 == 0 else 0.0
        ctrl.command(t, q, dq, force, h)
        ctrl.advance(h)
        t += h
    assert ctrl.switches == [(0.0, "approach")]
    for _ in range(5):  # held for the dwell: one switch
        ctrl.command(t, q, dq, 2e-3, h)
        t += h
    assert [p for _, p in ctrl.switches] == ["approach", "contact"]
    for _ in range(50):  # between the thresholds (0.2 mN < 0.5 mN < 1 mN): stays in contact
        ctrl.command(t, q, dq, 5e-4, h)
        t += h
    assert ctrl.phase == "contact"
    for _ in range(5):
        ctrl.command(t, q, dq, 1e-4, h)
        t += h
    assert [p for _, p in ctrl.switches] == ["approach", "contact", "approach"]


def test_contact_law_at_rest_is_gravity_plus_the_grip(paper, plan):
    ctrl, q = _controller(paper, plan, ramp=0.0)
    for k in range(5):
        ctrl.command(k * 1e-3, q, np.zeros(3), 2e-3, 1e-3)
    assert ctrl.phase == "contact"
    tau = ctrl.command(0.01, q, np.zeros(3), 1.0, 1e-3)
    finger = scenario_hand(paper).finger("index")
    _, G = spatial_mass_matrix_and_bias(finger, q, np.zeros(3), gravity=paper.gravity_vector("index"))
    want = G + fingertip_jacobian(finger, q).T @ (1.0 * np.asarray(plan.finger("index").normal_base))
    assert np.abs(tau - want).max() <= 1e-15


def test_contact_law_in_motion_is_its_formula(paper, plan):
    # moving, away from the latched point, the force loop's integral on: tau = b + J^T f with b, x and J from the
    # checked dynamics and kinematics stages (the controller's own paths: the compiled RNEA, FingertipKinematics)
    ctrl, q = _controller(paper, plan, ramp=0.0, force_gain=20.0)
    h = 1e-3
    for k in range(5):
        ctrl.command(k * h, q, np.zeros(3), 2e-3, h)
    assert ctrl.phase == "contact"
    ctrl.advance(h)  # the integral of F_d - F_n = 1 N - 2 mN over one period
    finger = scenario_hand(paper).finger("index")
    latched = fingertip_position(finger, q)
    q1, dq = q + np.array([0.01, -0.02, -0.014]), np.array([0.3, -0.2, -0.14])
    tau = ctrl.command(0.01, q1, dq, 0.5, h)
    _, b = spatial_mass_matrix_and_bias(finger, q1, dq, gravity=paper.gravity_vector("index"))
    x, J = fingertip_position(finger, q1), fingertip_jacobian(finger, q1)
    n, p = ctrl.normal, ctrl.parameters
    along = n @ (x - latched)
    F = 1.0 + 20.0 * h * (1.0 - 2e-3)
    f = (F - p.normal_stiffness * along) * n - p.stiffness * (x - latched - along * n) - p.damping * (J @ dq)
    assert np.abs(tau - (b + J.T @ f)).max() <= 1e-15
    with pytest.raises(SmarthandError, match=r"`q` and `dq` must have shape \(3,\), got \(2,\) and \(3,\)"):
        ctrl.command(0.011, q1[:2], dq, 0.5, h)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"grip_force": -1.0}, r"`grip_force` must be finite and >= 0, got -1.0"),
        ({"force_on": 0.0}, r"`force_on` must be finite and > 0, got 0.0"),
        ({"force_off": 2e-3}, r"`force_off` must be < `force_on` \(hysteresis\), got 0.002 >= 0.001 N"),
    ],
)
def test_grip_parameter_errors(kwargs, match):
    with pytest.raises(SmarthandError, match=match):
        GripParameters(**kwargs)


os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering: read when MuJoCo is first imported
mujoco = pytest.importorskip("mujoco", reason="the contact plant needs MuJoCo: pip install 'smarthand[mujoco]'")


def _pinch(paper, grip_force):
    from smarthand.simulation.contact import simulate_grasp

    return simulate_grasp(paper, grip=GripParameters(grip_force=grip_force))


def test_the_paper_pinch_holds_the_square(paper):
    run = _pinch(paper, 1.0)
    assert run.max_displacement <= 1e-3 and run.held
    assert run.weight_balance(0.5) <= 0.01
    assert run.coupling_error.max() <= 1e-3
    assert [[p for _, p in s] for s in run.switches] == [["approach", "contact"]] * 2
    assert np.all(np.abs(run.normal_force[:, -1] - 1.0) <= 0.01)
    assert run.friction_limit >= run.weight  # the closed form says it can hold
    assert run.info["cone"] == "elliptic" and run.info["margin"] == 0.0 and run.info["dt"] == 1e-3


def test_too_small_a_grip_drops_the_square(paper):
    run = _pinch(paper, 0.04)
    assert run.friction_limit < run.weight  # mu * 2 * F_grip = 0.08 N < m g = 0.0981 N
    assert not run.held and run.slip > 0.01


def test_bad_times_are_refused(paper):
    from smarthand.simulation.contact import simulate_grasp

    with pytest.raises(SmarthandError, match=r"`release_time` must be >= `approach_time` 0.5 s, got 0.3 s"):
        simulate_grasp(paper, release_time=0.3)
    with pytest.raises(SmarthandError, match=r"`hold_time` must be finite and > 0 \[s\], got 0"):
        simulate_grasp(paper, hold_time=0)


def test_hand_pinches_are_refused_with_their_reason():
    # the five-finger thumb and index flex in planes meeting 39 mm volar, out of the index's forward reach; on the
    # anatomical hand the index's curled distal link would pass through a cube between the closed fingertips
    from smarthand.simulation.contact.grasp import default_object_position

    for preset, reason in (
        ("five-finger", r"finger 'index' cannot place its pad on the object's face"),
        ("anatomical", r"the links of finger 'index' would pass through the object at every height"),
    ):
        sc = load_scenario(None, preset=preset)
        at = default_object_position(sc)
        closed = {n: scenario_reference(sc, n)(sc.tf)[0] for n in ("thumb", "index")}
        cube = GraspObject("box", (0.01,) * 3, 0.01, 1.0, at)
        with pytest.raises(SmarthandError, match=reason):
            plan_grasp(sc.hand, cube, initial=closed, link_radius=1e-3)
