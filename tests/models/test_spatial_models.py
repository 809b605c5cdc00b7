"""Tests of the spatial models: rotations in closed form, the planar special case, the hand's frames and gravity,
value semantics, and every validation message.

(Named ``test_spatial_models.py``, not ``test_spatial.py``: the test directories are not packages, so two test
files of one basename cannot be collected in one run.)
"""

from __future__ import annotations

import dataclasses
import math
from functools import lru_cache

import numpy as np
import pytest

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.models import paper_index, paper_thumb
from smarthand.models.spatial import (
    ORIENTATIONS,
    PLANAR_AXIAL_FRACTION,
    Hand,
    Mount,
    Palm,
    SpatialFinger,
    SpatialJoint,
    SpatialLink,
    rpy_matrix,
    spatial_from_planar,
)

EYE = ((1e-6, 0.0, 0.0), (0.0, 1e-6, 0.0), (0.0, 0.0, 1e-6))


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _finger(name="f", n=2, **override):
    joints = tuple(SpatialJoint(f"{name}_j{k}", (0, 0, 1), -1.0, 1.0, xyz=(0.04 * k, 0, 0)) for k in range(n))
    links = tuple(SpatialLink(f"{name}_l{k}", 0.02, (0.02, 0, 0), EYE) for k in range(n))
    kw = dict(name=name, joints=joints, links=links, tip=(0.04, 0, 0))
    kw.update(override)
    return SpatialFinger(**kw)


# --- rotations ------------------------------------------------------------------------------------------


def test_rpy_is_fixed_axis_roll_then_pitch_then_yaw():
    r, p, y = 0.3, -0.7, 1.9
    np.testing.assert_allclose(rpy_matrix((r, 0, 0)), _rx(r), atol=1e-16)
    np.testing.assert_allclose(rpy_matrix((0, p, 0)), _ry(p), atol=1e-16)
    np.testing.assert_allclose(rpy_matrix((0, 0, y)), _rz(y), atol=1e-16)
    R = rpy_matrix((r, p, y))
    np.testing.assert_allclose(R, _rz(y) @ _ry(p) @ _rx(r), atol=1e-15)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)


# --- joints, links, fingers ------------------------------------------------------------------------------


def test_joint_axis_is_normalised_once():
    j = SpatialJoint("j", (0, 3.0, 4.0), -1, 1)
    assert j.axis == (0.0, 0.6, 0.8)
    again = SpatialJoint("j", j.axis, -1, 1)
    assert again == j  # idempotent: a unit axis is kept bit for bit
    np.testing.assert_allclose(SpatialJoint("j", (1, 0, 0), -1, 1, rpy=(0, 0, 0.5)).rotation, _rz(0.5), atol=1e-16)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(axis=(0, 0, 0)), r"`axis` of joint 'j' must be a nonzero vector"),
        (dict(axis=(0, 1)), r"`joints\[j\]\.axis` must have 3 entries"),
        (dict(axis=(0, np.nan, 1)), r"`joints\[j\]\.axis\[1\]` must be finite"),
        (dict(lower=1.0, upper=1.0), r"limits of joint 'j' must have lower < upper, got \(1.0, 1.0\)"),
        (dict(xyz=(0, 0)), r"`joints\[j\]\.xyz` must have 3 entries"),
        (dict(rpy="abc"), r"`joints\[j\]\.rpy` must be a sequence of numbers"),
        (dict(name=""), r"`name` must be a non-empty string"),
    ],
)
def test_joint_refusals(kwargs, match):
    kw = dict(name="j", axis=(0, 0, 1), lower=-1.0, upper=1.0) | kwargs
    with pytest.raises(SmarthandError, match=match):
        SpatialJoint(**kw)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mass=0.0), r"`mass` of link 'l' must be > 0 \[kg\], got 0.0"),
        (dict(com=(0, 0)), r"`links\[l\]\.com` must have 3 entries"),
        (dict(inertia=((1, 0), (0, 1))), r"`links\[l\]\.inertia` must have shape \(3, 3\), got \(2, 2\)"),
        (dict(inertia="x"), r"`links\[l\]\.inertia` must be a 3x3 matrix of numbers"),
        (dict(inertia=np.diag([1, np.inf, 1])), r"`links\[l\]\.inertia` must be finite"),
        (dict(inertia=((1, 0.1, 0), (0, 1, 0), (0, 0, 1))), r"`inertia` of link 'l' must be symmetric"),
        (dict(inertia=np.diag([1, 1, -1e-3])), r"`inertia` of link 'l' must be positive definite"),
        (dict(inertia=np.diag([1, 1, 3])), r"`inertia` of link 'l' must satisfy the triangle inequality"),
    ],
)
def test_link_refusals(kwargs, match):
    kw = dict(name="l", mass=0.1, com=(0, 0, 0), inertia=EYE) | kwargs
    with pytest.raises(SmarthandError, match=match):
        SpatialLink(**kw)


def test_link_keeps_a_valid_inertia_and_symmetrises_rounding():
    inertia = np.array([[2.0, 0.1, 0.0], [0.1 + 1e-17, 2.0, 0.0], [0.0, 0.0, 3.0]])
    link = SpatialLink("l", 1.0, (0, 0, 0), inertia)
    assert link.inertia_matrix[0, 1] == link.inertia_matrix[1, 0]
    # the flat disc is the triangle inequality's boundary: accepted
    SpatialLink("disc", 1.0, (0, 0, 0), np.diag([1.0, 1.0, 2.0]))


def test_finger_properties_mirror_finger():
    f = _finger(n=3, coupling=((1, 0), (0, 1), (0, 0.7)))
    assert (f.n_joints, f.n_independent) == (3, 2)
    np.testing.assert_array_equal(f.coupling_matrix, [[1, 0], [0, 1], [0, 0.7]])
    np.testing.assert_array_equal(f.limits_array, [[-1, 1]] * 3)
    assert f.within_limits([0.5, -0.5, 1.0]) and not f.within_limits([0.5, -0.5, 1.1])
    np.testing.assert_array_equal(f.within_limits(np.zeros((4, 3))), [True] * 4)
    assert _finger(n=2).coupling == ((1.0, 0.0), (0.0, 1.0))


@pytest.mark.parametrize(
    "override, match",
    [
        (dict(joints=()), r"`joints` must have at least one joint, got 0"),
        (dict(joints="abc"), r"`joints` must be a sequence of SpatialJoint"),
        (dict(joints=(1,)), r"`joints\[0\]` must be a SpatialJoint, got int"),
        (dict(links=(SpatialLink("x", 1, (0, 0, 0), EYE),)), r"`links` must have 2 entries \(one per joint\), got 1"),
        (dict(tip=(0, 0)), r"`tip` must have 3 entries"),
        (dict(coupling=((1, 0, 0), (0, 1, 0))), r"`coupling` must have shape \(2, k\) with 1 <= k <= 2, got \(2, 3\)"),
        (dict(coupling=((1, 1), (1, 1))), r"`coupling` must be finite with full column rank"),
        (dict(coupling="ab"), r"`coupling` must be an \(n, k\) matrix of numbers"),
        (dict(name=3), r"`name` must be a non-empty string, got 3"),
    ],
)
def test_finger_refusals(override, match):
    with pytest.raises(SmarthandError, match=match):
        _finger(**override)


def test_finger_refuses_repeated_names_and_too_many_joints():
    f = _finger(n=2)
    with pytest.raises(SmarthandError, match=r"`joints` names must be unique in finger 'f'; repeated: \['f_j0'\]"):
        dataclasses.replace(f, joints=(f.joints[0], f.joints[0]))
    with pytest.raises(SmarthandError, match=r"`links` names must be unique in finger 'f'; repeated: \['f_l1'\]"):
        dataclasses.replace(f, links=(f.links[1], f.links[1]))
    n = _limits.MAX_LINKS + 1
    with pytest.raises(SmarthandError, match=rf"`joints` must have at most {n - 1} entries \(the limit MAX_LINKS\)"):
        _finger(n=n)


def test_models_compare_and_hash_by_value():
    a, b = _finger(n=3), _finger(n=3)
    assert a == b and hash(a) == hash(b) and a is not b
    calls = []

    @lru_cache
    def memo(f):
        calls.append(f)
        return f.n_joints

    memo(a), memo(b)
    assert len(calls) == 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.name = "g"  # type: ignore[misc]
    hand = Hand("h", (a,), (Mount(),))
    assert hand == Hand("h", (b,), (Mount(),)) and hash(hand) == hash(Hand("h", (b,), (Mount(),)))


# --- the planar special case ----------------------------------------------------------------------------


@pytest.mark.parametrize("planar", [paper_thumb(), paper_index()], ids=["thumb", "index"])
def test_from_planar_places_joints_links_and_tip(planar):
    f = SpatialFinger.from_planar(planar)
    assert f == spatial_from_planar(planar)
    n = planar.n_joints
    assert f.name == planar.name and f.n_joints == n and f.coupling == planar.coupling
    assert f.joints[0].xyz == (planar.base[0], planar.base[1], 0.0)
    for k in range(n):
        j, link = f.joints[k], f.links[k]
        assert j.axis == (0.0, 0.0, 1.0) and j.rpy == (0.0, 0.0, 0.0)
        assert (j.lower, j.upper) == planar.joint_limits[k]
        if k:
            assert j.xyz == (planar.lengths[k - 1], 0.0, 0.0)
        assert link.mass == planar.masses[k] and link.com == (planar.com[k], 0.0, 0.0)
        izz = planar.inertias[k]
        np.testing.assert_array_equal(link.inertia_matrix, np.diag([PLANAR_AXIAL_FRACTION * izz, izz, izz]))
    assert f.tip == (planar.lengths[-1], 0.0, 0.0)


# --- the hand --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, gravity",
    [
        ("palm_down", (0, 0, 9.81)),
        ("palm_up", (0, 0, -9.81)),
        ("palm_sideways", (0, 9.81, 0)),
        ("paper", (0, -9.81, 0)),
    ],
)
def test_named_orientations_give_gravity_in_the_hand_frame(name, gravity):
    hand = Hand("h", (_finger(),), (Mount(),), orientation=name)
    np.testing.assert_array_equal(hand.gravity + 0.0, gravity)
    R = np.array(ORIENTATIONS[name])
    assert np.linalg.det(R) == 1.0 and np.array_equal(R.T @ R, np.eye(3))
    np.testing.assert_array_equal(hand.finger_gravity("f") + 0.0, gravity)  # identity mount: the same vector


def test_orientation_as_rpy_or_matrix_and_the_mount_maps_gravity():
    rpy = (0.2, -0.4, 1.1)
    a = Hand("h", (_finger(),), (Mount((0.01, 0, 0), (0.3, 0.2, -0.5)),), orientation=rpy, g=3.0)
    b = Hand("h", (_finger(),), (Mount((0.01, 0, 0), (0.3, 0.2, -0.5)),), orientation=rpy_matrix(rpy), g=3.0)
    assert a == b
    np.testing.assert_allclose(a.gravity, rpy_matrix(rpy).T @ [0, 0, -3.0], atol=1e-15)
    assert np.linalg.norm(a.gravity) == pytest.approx(3.0)
    R_mount = rpy_matrix((0.3, 0.2, -0.5))
    np.testing.assert_allclose(a.finger_gravity("f"), R_mount.T @ a.gravity, atol=1e-15)
    assert a.finger("f") is a.fingers[0] and a.mount("f") == a.mounts[0] and a.finger_names == ("f",)
    np.testing.assert_array_equal(a.rotation, np.array(a.orientation))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (
            dict(orientation="upside"),
            r"`orientation` must be one of \['palm_down', 'palm_sideways', 'palm_up', 'paper'\]",
        ),
        (dict(orientation=np.diag([1.0, 1.0, -1.0])), r"`orientation` must be a rotation \(orthonormal, det \+1\)"),
        (dict(orientation=2 * np.eye(3)), r"`orientation` must be a rotation"),
        (dict(orientation=(1.0, 2.0)), r"`orientation` must be a name, an rpy triple \(3,\) or a rotation \(3, 3\)"),
        (dict(orientation=(0.0, np.nan, 0.0)), r"`orientation` must be finite"),
        (dict(orientation=object()), r"`orientation` must be a name, an rpy triple or a 3x3 rotation"),
        (dict(g=-1.0), r"`g` must be >= 0 \[m/s\^2\], got -1.0"),
        (dict(mounts=()), r"`mounts` must have 1 entries \(one per finger\), got 0"),
        (dict(mounts=((0, 0, 0),)), r"`mounts\[0\]` must be a Mount, got tuple"),
        (dict(fingers=()), r"`fingers` must hold at least one SpatialFinger, got none"),
        (dict(fingers=("f",)), r"`fingers\[0\]` must be a SpatialFinger, got str"),
        (dict(palm="palm"), r"`palm` must be a Palm, got str"),
        (dict(palm=Palm("f_l0")), r"link names must be unique in hand 'h'; repeated: \['f_l0'\]"),
    ],
)
def test_hand_refusals(kwargs, match):
    kw = dict(name="h", fingers=(_finger(),), mounts=(Mount(),)) | kwargs
    with pytest.raises(SmarthandError, match=match):
        Hand(**kw)


def test_hand_refuses_repeated_fingers_and_joints_and_names_an_unknown_finger():
    f = _finger()
    with pytest.raises(SmarthandError, match=r"finger names must be unique in hand 'h'; repeated: \['f'\]"):
        Hand("h", (f, f), (Mount(), Mount()))
    g = dataclasses.replace(f, name="g", links=_finger("g").links)
    with pytest.raises(SmarthandError, match=r"joint names must be unique in hand 'h'; repeated: \['f_j0', 'f_j1'\]"):
        Hand("h", (f, g), (Mount(), Mount()))
    hand = Hand("h", (f,), (Mount(),))
    with pytest.raises(SmarthandError, match=r"hand 'h' has no finger 'ring'; its fingers are \['f'\]"):
        hand.finger("ring")


def test_palm_and_mount_validation():
    palm = Palm("p", 0.2, (0.01, 0, 0), EYE)
    assert palm.mass == 0.2 and palm.inertia == EYE
    with pytest.raises(SmarthandError, match=r"`palm.mass` and `palm.inertia` must be given together"):
        Palm("p", mass=0.2)
    with pytest.raises(SmarthandError, match=r"`mass` of link 'p' must be > 0"):
        Palm("p", -0.2, (0, 0, 0), EYE)
    with pytest.raises(SmarthandError, match=r"`palm.name` must be a non-empty string"):
        Palm("")
    with pytest.raises(SmarthandError, match=r"`palm.com` must have 3 entries"):
        Palm("p", com=(0, 0))
    with pytest.raises(SmarthandError, match=r"`mount.xyz` must have 3 entries"):
        Mount((0, 0))
    with pytest.raises(SmarthandError, match=r"`mount.rpy` must have 3 entries"):
        Mount(rpy=(0, 0))
    np.testing.assert_allclose(Mount(rpy=(0, 0, 0.4)).rotation, _rz(0.4), atol=1e-16)
