"""Tests of URDF in and out: the exact round trip, a URDF written by hand, and every refusal naming its joint or link.

The hand-written document below is not produced by smarthand: it uses URDF's defaults (no axis, no origin), a
continuous joint with limits, an inertial frame turned from its link's, a mimic joint and a finger without a fixed
tip. Pinocchio's agreement with the exported URDF is tested in tests/dynamics/test_spatial_dynamics.py and
tests/kinematics/test_spatial_kinematics.py.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.models import paper_index, paper_thumb
from smarthand.models.spatial import Hand, Mount, Palm, SpatialFinger, rpy_matrix, spatial_from_planar
from smarthand.models.urdf import finger_from_urdf, finger_to_urdf, hand_from_urdf, hand_to_urdf
from spatial_chains import random_finger

pytest.importorskip("urdf_parser_py")

HANDWRITTEN = """<?xml version="1.0"?>
<!-- a two-finger gripper, written by hand -->
<robot name="gripper">
  <link name="base">
    <inertial>
      <origin xyz="0.01 0 0.02" rpy="0 0 1.5707963267948966"/>
      <mass value="0.5"/>
      <inertia ixx="1e-3" ixy="0" ixz="0" iyy="2e-3" iyz="0" izz="2.5e-3"/>
    </inertial>
  </link>
  <joint name="left_mount" type="fixed">
    <parent link="base"/>
    <child link="left_root"/>
    <origin xyz="0.05 0.02 0" rpy="0 0 0.25"/>
  </joint>
  <link name="left_root"/>
  <joint name="left_knuckle" type="revolute">
    <parent link="left_root"/>
    <child link="left_proximal"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.5" upper="1.2" effort="2" velocity="3"/>
  </joint>
  <link name="left_proximal">
    <inertial>
      <origin xyz="0.02 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="4e-6" iyz="0" izz="4e-6"/>
    </inertial>
  </link>
  <joint name="left_middle" type="continuous">
    <parent link="left_proximal"/>
    <child link="left_distal"/>
    <origin xyz="0.04 0 0"/>
    <axis xyz="0 0 2"/>
    <limit lower="0" upper="1.5" effort="2" velocity="3"/>
    <mimic joint="left_knuckle" multiplier="0.5"/>
  </joint>
  <link name="left_distal">
    <inertial>
      <origin xyz="0.015 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="5e-7" ixy="0" ixz="0" iyy="2e-6" iyz="0" izz="2e-6"/>
    </inertial>
  </link>
  <joint name="left_fingertip" type="fixed">
    <parent link="left_distal"/>
    <child link="left_tip"/>
    <origin xyz="0.03 0 0"/>
  </joint>
  <link name="left_tip"/>
  <joint name="right_knuckle" type="revolute">
    <parent link="base"/>
    <child link="right_proximal"/>
    <origin xyz="0.05 -0.02 0"/>
    <limit lower="-1" upper="1" effort="2" velocity="3"/>
  </joint>
  <link name="right_proximal">
    <inertial>
      <mass value="0.03"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="4e-6" iyz="0" izz="4e-6"/>
    </inertial>
  </link>
</robot>
"""


def _hand(rng=None):
    rng = np.random.default_rng(4) if rng is None else rng
    index = spatial_from_planar(paper_index())
    coupled = random_finger(rng, 4, name="r", coupling=((1, 0), (0.25, 0), (0, 1), (0, -1.5)))
    fingers = (spatial_from_planar(paper_thumb()), index, random_finger(rng, 5, name="five"), coupled)
    mounts = tuple(Mount(tuple(rng.uniform(-0.05, 0.05, 3)), tuple(rng.uniform(-np.pi, np.pi, 3))) for _ in fingers)
    palm = Palm("palm", 0.25, (0.04, 0.001, -0.002), ((3e-4, 1e-5, 0), (1e-5, 4e-4, 0), (0, 0, 5e-4)))
    return Hand("hand", fingers, mounts, palm, orientation="palm_down")


# --- the round trip -------------------------------------------------------------------------------------


def test_hand_round_trip_is_exact():
    hand = _hand()
    text = hand_to_urdf(hand)
    assert hand_from_urdf(text, "palm", orientation="palm_down") == hand
    assert hand_to_urdf(hand_from_urdf(text, "palm", orientation="palm_down")) == text
    massless = dataclasses.replace(hand, palm=Palm("palm"))
    assert hand_from_urdf(hand_to_urdf(massless), "palm", orientation="palm_down") == massless


@pytest.mark.parametrize("seed", range(10))
def test_random_finger_round_trip_is_exact(seed):
    rng = np.random.default_rng(seed)
    f = random_finger(rng, int(rng.integers(1, 6)))
    assert finger_from_urdf(finger_to_urdf(f), "rand_base") == f


def test_a_driver_may_sit_below_its_mimics():
    f = random_finger(np.random.default_rng(6), 3, name="c", coupling=((2.0,), (1.0,), (0.5,)))
    text = finger_to_urdf(f)
    assert '<mimic joint="c_j2" multiplier="2.0" offset="0" />' in text
    assert finger_from_urdf(text, "c_base") == f


def test_coupling_becomes_mimic_joints():
    text = finger_to_urdf(spatial_from_planar(paper_index()))
    assert text.count("<mimic") == 1
    assert '<mimic joint="index_joint2" multiplier="0.7" offset="0" />' in text
    assert 'effort="10.0" velocity="10.0"' in text


# --- a URDF written by hand -------------------------------------------------------------------------------


def test_a_handwritten_urdf_loads():
    hand = hand_from_urdf(HANDWRITTEN, "base", orientation="palm_up", g=9.8)
    assert hand.name == "gripper" and hand.finger_names == ("left", "right_proximal")
    left, right = hand.fingers
    assert hand.mount("left") == Mount((0.05, 0.02, 0.0), (0.0, 0.0, 0.25))
    assert hand.mount("right_proximal") == Mount()
    assert [j.name for j in left.joints] == ["left_knuckle", "left_middle"]
    assert left.joints[1].axis == (0.0, 0.0, 1.0) and left.joints[1].xyz == (0.04, 0.0, 0.0)
    assert (left.joints[1].lower, left.joints[1].upper) == (0.0, 1.5)
    assert left.coupling == ((1.0,), (0.5,)) and left.tip == (0.03, 0.0, 0.0)
    assert right.joints[0].axis == (1.0, 0.0, 0.0)  # URDF's default axis
    assert right.links[0].com == (0.0, 0.0, 0.0) and right.tip == (0.0, 0.0, 0.0)
    # the palm's inertial frame is turned by 90 deg about z: Ixx and Iyy swap
    np.testing.assert_allclose(np.array(hand.palm.inertia), np.diag([2e-3, 1e-3, 2.5e-3]), atol=1e-18)
    assert hand.palm.mass == 0.5 and hand.palm.com == (0.01, 0.0, 0.02)
    np.testing.assert_allclose(hand.gravity, [0, 0, -9.8])
    np.testing.assert_allclose(hand.finger_gravity("left"), rpy_matrix((0, 0, 0.25)).T @ [0, 0, -9.8])


def test_finger_from_urdf_wants_a_single_unmounted_finger():
    with pytest.raises(SmarthandError, match=r"`base_link` 'base' must carry exactly one finger, on no mount joint"):
        finger_from_urdf(HANDWRITTEN, "base")
    f = finger_from_urdf(HANDWRITTEN, "left_root")
    assert isinstance(f, SpatialFinger) and f.name == "left"


# --- refusals -------------------------------------------------------------------------------------------


def _edit(old: str, new: str) -> str:
    assert old in HANDWRITTEN
    return HANDWRITTEN.replace(old, new, 1)


KNUCKLE = '<joint name="right_knuckle" type="revolute">'
RIGHT_INERTIAL = """<link name="right_proximal">
    <inertial>
      <mass value="0.03"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="4e-6" iyz="0" izz="4e-6"/>
    </inertial>
  </link>"""
EXTRA_LINK = '<link name="extra"/>\n</robot>'


@pytest.mark.parametrize(
    "text, match",
    [
        (
            _edit(KNUCKLE, KNUCKLE.replace("revolute", "prismatic")),
            r"joint 'right_knuckle' is prismatic: only revolute",
        ),
        (_edit(KNUCKLE, KNUCKLE.replace("revolute", "floating")), r"joint 'right_knuckle' is floating: only revolute"),
        (
            _edit('<limit lower="-1" upper="1" effort="2" velocity="3"/>', ""),
            r"joint 'right_knuckle' has no <limit lower upper>: joint limits are required",
        ),
        (
            _edit('<limit lower="-1" upper="1" effort="2" velocity="3"/>', '<limit effort="2" velocity="3"/>').replace(
                KNUCKLE, KNUCKLE.replace("revolute", "continuous")
            ),
            r"joint 'right_knuckle' is continuous without limits: give it <limit lower upper>",
        ),
        (
            _edit(RIGHT_INERTIAL, '<link name="right_proximal"/>'),
            r"link 'right_proximal', moved by joint 'right_knuckle', has no <inertial>",
        ),
        (
            _edit(
                '<link name="left_tip"/>',
                '<link name="left_tip"><inertial><mass value="0.01"/>'
                '<inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/></inertial></link>',
            ),
            r"link 'left_tip': an <inertial> on the fixed fingertip link is not supported",
        ),
        (
            _edit('<mimic joint="left_knuckle" multiplier="0.5"/>', '<mimic joint="left_knuckle" offset="0.1"/>'),
            r"joint 'left_middle' mimics with offset 0.1: only linear couplings",
        ),
        (
            _edit('<mimic joint="left_knuckle" multiplier="0.5"/>', '<mimic joint="right_knuckle"/>'),
            r"joint 'left_middle' mimics 'right_knuckle', which is not a joint of the same finger",
        ),
        (
            _edit('<mimic joint="left_knuckle" multiplier="0.5"/>', '<mimic joint="left_middle"/>'),
            r"joint 'left_middle' mimics 'left_middle', which is a mimic joint",
        ),
        (
            _edit(
                EXTRA_LINK.split("\n")[1],
                '<joint name="loop" type="fixed"><parent link="left_tip"/>'
                '<child link="left_proximal"/></joint>\n</robot>',
            ),
            r"link 'left_proximal' is the child of joints 'left_knuckle' and 'loop': closed loops are not supported",
        ),
        (
            _edit(
                EXTRA_LINK.split("\n")[1],
                '<joint name="up" type="fixed"><parent link="left_tip"/><child link="base"/></joint>\n</robot>',
            ),
            r"joint 'up' closes a loop back to link 'base'",
        ),
        (
            _edit(
                EXTRA_LINK.split("\n")[1],
                '<link name="side"/><joint name="branch" type="fixed">'
                '<parent link="left_proximal"/><child link="side"/></joint>\n</robot>',
            ),
            r"link 'left_proximal' branches into joints \['left_middle', 'branch'\]",
        ),
        (
            _edit('type="continuous"', 'type="fixed"'),
            r"joint 'left_middle' is fixed between other joints of a finger",
        ),
        (
            _edit(
                EXTRA_LINK.split("\n")[1],
                '<link name="stub"/><joint name="stub_mount" type="fixed">'
                '<parent link="base"/><child link="stub"/></joint>\n</robot>',
            ),
            r"the chain through joint 'stub_mount' has no revolute joint: it is not a finger",
        ),
        (
            _edit('<mass value="0.02"/>', '<mass value="-0.02"/>'),
            r"link 'left_distal': invalid <inertial>: `mass` of link 'left_distal' must be > 0",
        ),
        (
            _edit('<limit lower="-1" upper="1"', '<limit lower="1" upper="-1"'),
            r"joint 'right_knuckle': limits of joint 'right_knuckle' must have lower < upper",
        ),
        ("<robot name='x'><link", r"`text` is not a valid URDF: "),
        (_edit(KNUCKLE, KNUCKLE.replace("revolute", "sliding")), r"`text` is not a valid URDF: .*Invalid joint type"),
    ],
    ids=lambda v: v[:40] if isinstance(v, str) and v.startswith("joint") else None,
)
def test_unsupported_content_is_refused_naming_the_joint_or_link(text, match):
    with pytest.raises(SmarthandError, match=match) as info:
        hand_from_urdf(text, "base")
    assert "\n" not in str(info.value)


def test_palm_link_must_exist_and_carry_a_finger():
    with pytest.raises(SmarthandError, match=r"`palm_link` 'wrist' is not a link of the URDF; its links are \["):
        hand_from_urdf(HANDWRITTEN, "wrist")
    with pytest.raises(SmarthandError, match=r"`palm_link` 'left_tip' has no child joint"):
        hand_from_urdf(HANDWRITTEN, "left_tip")
    with pytest.raises(SmarthandError, match=r"`text` must be the URDF document as a str, got bytes"):
        hand_from_urdf(HANDWRITTEN.encode(), "base")
    bad = _edit('<mass value="0.5"/>', '<mass value="abc"/>')
    with pytest.raises(SmarthandError, match=r"`text` is not a valid URDF"):
        hand_from_urdf(bad, "base")


def test_palm_inertial_must_be_complete():
    bad = _edit('<mass value="0.5"/>', '<mass value="-0.5"/>')
    with pytest.raises(SmarthandError, match=r"link 'base': invalid <inertial>: `mass` of link 'base' must be > 0"):
        hand_from_urdf(bad, "base")


def test_a_missing_parser_is_named_with_its_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "urdf_parser_py.urdf", None)
    with pytest.raises(SmarthandError, match=r"pip install 'smarthand\[urdf\]'"):
        hand_from_urdf(HANDWRITTEN, "base")


# --- what cannot be written -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "coupling, match",
    [
        (((1, 0), (0.5, 0.5), (0, 1)), r"joint 'c_j2' depends on 2 coordinates"),
        (((1, 0), (0, 0), (0, 1)), r"joint 'c_j2' depends on 0 coordinates"),
        (((2.0,), (3.0,), (0.5,)), r"column 0 has no row whose only nonzero entry is 1"),
        (((0, 1), (1, 0), (0, 1)), r"the driving joints \['c_j2', 'c_j1'\] must come in the order of the columns"),
    ],
)
def test_couplings_that_are_not_mimic_joints_are_refused(coupling, match):
    f = random_finger(np.random.default_rng(1), 3, name="c", coupling=coupling)
    with pytest.raises(
        SmarthandError, match=rf"coupling of finger 'c' cannot be written as URDF mimic joints: {match}"
    ):
        finger_to_urdf(f)


def test_names_the_writer_needs_are_refused_if_taken():
    f = random_finger(np.random.default_rng(2), 2, name="c")
    clash = dataclasses.replace(f, links=(f.links[0], dataclasses.replace(f.links[1], name="c_tip")))
    with pytest.raises(SmarthandError, match=r"finger 'c' has a link or joint named 'c_tip'"):
        finger_to_urdf(clash)
    other = random_finger(np.random.default_rng(3), 2, name="d")
    other = dataclasses.replace(other, links=(other.links[0], dataclasses.replace(other.links[1], name="c_base")))
    hand = Hand("h", (f, other), (Mount(), Mount()))
    with pytest.raises(SmarthandError, match=r"hand 'h' already uses the name 'c_base'"):
        hand_to_urdf(hand)
