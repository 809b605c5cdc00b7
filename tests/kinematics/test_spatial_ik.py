"""Tests of inverse kinematics of spatial fingers for 3D targets (`smarthand.kinematics.spatial_ik`).

Oracles, never a method's own output: forward kinematics (`fingertip_position`) of the answer against the target;
today's planar IK (`make_ik_solver`) on ``SpatialFinger.from_planar`` of the paper's fingers, planar targets
(z = 0), to 1e-10 rad; the analytic decomposition against Newton on a finger with an abduction joint; seeded
random chains (`spatial_chains.random_finger`) for Newton. Held-out targets are workspace samples drawn with seed
HELD_OUT (2024), used by no solver (Newton's starts and ANFIS's training use seed 0).

Tolerances: analytic and Newton 1e-10 m (max), GA 1e-7 m (max), ANFIS 1e-4 m RMS; joint angles 1e-10 rad.

The abduction finger (`abduction_index`): a joint about the palm normal at the knuckle, axis +y of the base frame
(the paper's fingers flex about z from x towards +y, the palm side, so y is the palm normal), limits +-20 deg,
followed by the paper's index chain (``from_planar(paper_index())``), coupling q4 = 0.7 q3.
"""

from __future__ import annotations

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.kinematics import make_ik_solver
from smarthand.kinematics.spatial import fingertip_position
from smarthand.kinematics.spatial_ik import (
    SPATIAL_IK_METHODS,
    SpatialNewtonIK,
    make_spatial_ik_solver,
    spatial_inverse_kinematics,
)
from smarthand.kinematics.spatial_workspace import spatial_workspace_samples
from smarthand.models import paper_index, paper_thumb
from smarthand.models.spatial import SpatialFinger, SpatialJoint, SpatialLink
from spatial_chains import random_finger

HELD_OUT = 2024
EXACT = 1e-10  # [m] analytic and Newton, max over the targets
GA_TOL = 1e-7  # [m] GA, max
ANFIS_RMS = 1e-4  # [m] ANFIS, RMS
ANGLE_TOL = 1e-10  # [rad]


def abduction_index() -> SpatialFinger:
    """An abduction joint about the palm normal (+y) at the knuckle, then the paper's index (see the docstring)."""
    index = SpatialFinger.from_planar(paper_index())
    abduction = SpatialJoint("index_abduction", (0.0, 1.0, 0.0), -np.radians(20), np.radians(20))
    link = SpatialLink("index_abduction_link", 1e-3, (0.0, 0.0, 0.0), ((1e-8, 0, 0), (0, 1e-8, 0), (0, 0, 1e-8)))
    S = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 0.7))
    return SpatialFinger("abd_index", (abduction,) + index.joints, (link,) + index.links, index.tip, S)


FINGERS = {
    "thumb": SpatialFinger.from_planar(paper_thumb()),
    "index": SpatialFinger.from_planar(paper_index()),
    "abd_index": abduction_index(),
}


def held_out(f: SpatialFinger, n: int) -> np.ndarray:
    return spatial_workspace_samples(f, n, rng=HELD_OUT).points


def _fk_error(f, result, targets):
    return np.linalg.norm(fingertip_position(f, result.q) - targets, axis=-1)


@pytest.mark.parametrize("method", ["analytic", "newton"])
@pytest.mark.parametrize("name", sorted(FINGERS))
def test_exact_methods_reach_held_out_targets(name, method):
    f = FINGERS[name]
    targets = held_out(f, 300)
    result = make_spatial_ik_solver(method, f).solve(targets)
    assert result.success, result.message
    assert result.q.shape == (300, f.n_joints) and result.theta.shape == (300, f.n_independent)
    np.testing.assert_array_equal(result.q, result.theta @ f.coupling_matrix.T)
    assert _fk_error(f, result, targets).max() <= EXACT
    assert f.within_limits(result.q).all()


@pytest.mark.parametrize("planar", [paper_thumb(), paper_index()], ids=["thumb", "index"])
@pytest.mark.parametrize("method", ["analytic", "newton"])
def test_planar_fingers_give_the_planar_joint_angles(planar, method):
    f = SpatialFinger.from_planar(planar)
    targets = held_out(f, 300)
    assert np.all(targets[:, 2] == 0.0)
    reference = make_ik_solver("analytic" if planar.n_joints == 2 else "newton", planar).solve(targets[:, :2])
    assert reference.success
    result = make_spatial_ik_solver(method, f).solve(targets)
    np.testing.assert_allclose(result.q, reference.q, rtol=0, atol=ANGLE_TOL)


def test_analytic_equals_newton_on_the_abduction_finger():
    f = FINGERS["abd_index"]
    targets = held_out(f, 300)
    analytic = make_spatial_ik_solver("analytic", f).solve(targets)
    newton = make_spatial_ik_solver("newton", f).solve(targets)
    assert analytic.success and newton.success
    np.testing.assert_allclose(analytic.q, newton.q, rtol=0, atol=ANGLE_TOL)
    # the abduction is the target's azimuth about the palm normal y, modulo pi (a curled finger's tip has x < 0)
    x, _, z = targets.T
    azimuth = (np.arctan2(-z, x) + np.pi / 2) % np.pi - np.pi / 2
    np.testing.assert_allclose(analytic.q[:, 0], azimuth, rtol=0, atol=ANGLE_TOL)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("seed", range(4))
def test_newton_reaches_random_chains(n, seed):
    f = random_finger(np.random.default_rng(100 + seed), n)
    targets = held_out(f, 30)
    result = make_spatial_ik_solver("newton", f).solve(targets)
    assert result.success, result.message
    assert _fk_error(f, result, targets).max() <= EXACT


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_newton_reaches_a_coupled_random_chain(seed):
    # theta3 drives q3 and q4 = 0.7 theta3, so it is not periodic and must land in its box [-pi, pi]: with the
    # default 32 starts about one target in 300 is missed on such chains (measured), hence 128 starts here
    S = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 0.7))
    f = random_finger(np.random.default_rng(seed), 4, coupling=S)
    targets = held_out(f, 30)
    result = make_spatial_ik_solver("newton", f, starts=128).solve(targets)
    assert result.success, result.message
    assert _fk_error(f, result, targets).max() <= EXACT


@pytest.mark.parametrize("name", sorted(FINGERS))
def test_newton_path_continuation(name):
    f = FINGERS[name]
    # a path through the workspace: the image of a straight segment of the joint-limited box
    ends = spatial_workspace_samples(f, 2, rng=HELD_OUT).theta
    s = np.linspace(0.0, 1.0, 41)[:, None]
    theta = (1 - s) * ends[0] + s * ends[1]
    targets = fingertip_position(f, theta @ f.coupling_matrix.T)
    path = make_spatial_ik_solver("newton", f).solve_path(targets)
    assert path.success, path.message
    assert _fk_error(f, path, targets).max() <= EXACT
    analytic = make_spatial_ik_solver("analytic", f).solve_path(targets)
    np.testing.assert_allclose(path.q, analytic.q, rtol=0, atol=ANGLE_TOL)


@pytest.mark.parametrize("name", sorted(FINGERS))
def test_ga_reaches_held_out_targets(name):
    f = FINGERS[name]
    targets = held_out(f, 6)
    result = make_spatial_ik_solver("ga", f, rng=0).solve(targets)
    assert result.success, result.message
    assert _fk_error(f, result, targets).max() <= GA_TOL
    assert f.within_limits(result.q).all()


def test_ga_is_seeded_and_independent_of_the_batch():
    f = FINGERS["abd_index"]
    targets = held_out(f, 3)
    a = make_spatial_ik_solver("ga", f, rng=5).solve(targets)
    b = make_spatial_ik_solver("ga", f, rng=5).solve(targets)
    np.testing.assert_array_equal(a.q, b.q)
    alone = make_spatial_ik_solver("ga", f, rng=5).solve(targets[1:2])
    np.testing.assert_array_equal(alone.q[0], a.q[1])


@pytest.mark.parametrize("name", sorted(FINGERS))
def test_anfis_is_accurate_on_held_out_targets(name):
    f = FINGERS[name]
    targets = held_out(f, 2000)
    result = make_spatial_ik_solver("anfis", f).solve(targets)
    err = _fk_error(f, result, targets)
    assert np.sqrt(np.mean(err**2)) <= ANFIS_RMS
    assert result.success, result.message


def test_anfis_is_seeded():
    f = FINGERS["abd_index"]
    targets = held_out(f, 50)
    a = make_spatial_ik_solver("anfis", f, rng=3, epochs=5).solve(targets)
    b = make_spatial_ik_solver("anfis", f, rng=3, epochs=5).solve(targets)
    c = make_spatial_ik_solver("anfis", f, rng=4, epochs=5).solve(targets)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, c.q)


def test_anfis_cartesian_inputs_run_on_any_chain():
    f = FINGERS["abd_index"]
    targets = held_out(f, 200)
    result = make_spatial_ik_solver("anfis", f, inputs="cartesian", epochs=10).solve(targets)
    # three Cartesian inputs: a coarser fit than the default features (measured 2.5e-3 m RMS with 50 epochs)
    assert np.sqrt(np.mean(_fk_error(f, result, targets) ** 2)) <= 2e-2


def test_newton_starts_are_seeded():
    f = random_finger(np.random.default_rng(3), 3)
    np.testing.assert_array_equal(SpatialNewtonIK(f, rng=9).starts, SpatialNewtonIK(f, rng=9).starts)


def _unreachable(f: SpatialFinger) -> np.ndarray:
    """One target beyond the reach, one inside it reached only with the first flexion joint below its limit 0."""
    beyond = np.array([1.01 * f.reach, 0.0, 0.0])
    q = np.zeros(f.n_joints)
    flex = 1 if f.name == "abd_index" else 0
    q[flex] = -0.6
    q[flex + 1 :] = [0.5 * (j.lower + j.upper) for j in f.joints[flex + 1 :]]
    if f.n_independent < f.n_joints:
        q[-1] = 0.7 * q[-2]
    outside = fingertip_position(f, q)
    assert np.linalg.norm(outside) < f.reach
    return np.stack([beyond, outside])


@pytest.mark.parametrize("method", sorted(SPATIAL_IK_METHODS))
@pytest.mark.parametrize("name", sorted(FINGERS))
def test_unreachable_targets_are_flagged_not_clipped(name, method):
    f = FINGERS[name]
    targets = _unreachable(f)
    options = {"epochs": 10} if method == "anfis" else {}
    result = make_spatial_ik_solver(method, f, **options).solve(targets)
    assert not result.reachable.any() and not result.success
    assert "2 of 2 targets not reached within the joint limits" in result.message
    err = _fk_error(f, result, targets)
    np.testing.assert_array_equal(result.position_error, err)
    # never clipped onto the workspace: either the miss is reported, or the joint limits are broken
    assert np.all((err > result.tolerance) | ~result.within_limits)
    assert err[0] >= 0.01 * f.reach - 1e-12  # beyond the reach: the miss is at least the excess


def test_off_plane_targets_of_a_planar_finger_are_flagged():
    f = FINGERS["index"]
    targets = held_out(f, 5) + [0.0, 0.0, 0.005]
    for method in ("analytic", "newton"):
        result = make_spatial_ik_solver(method, f).solve(targets)
        assert not result.reachable.any()
        np.testing.assert_allclose(result.position_error, 0.005, rtol=1e-9)  # the in-plane part is solved


def test_function_form_and_its_validation():
    f = FINGERS["thumb"]
    target = held_out(f, 1)[0]
    result = spatial_inverse_kinematics(f, target, method="analytic")
    assert result.success and result.q.shape == (1, 2)
    with pytest.raises(SmarthandError, match=r"^`method` must be one of \['analytic', 'anfis', 'ga', 'newton'\]"):
        spatial_inverse_kinematics(f, target, method="nope")
    with pytest.raises(SmarthandError, match=r"^`targets` must have shape \(n, 3\), got \(1, 2\)$"):
        spatial_inverse_kinematics(f, [[0.01, 0.02]])
    with pytest.raises(SmarthandError, match=r"^`initial` must have shape \(1, 2\), got \(1, 3\)$"):
        spatial_inverse_kinematics(f, target, initial=[0.1, 0.2, 0.3])
    with pytest.raises(SmarthandError, match=r"^`finger` must be a SpatialFinger, got Finger$"):
        spatial_inverse_kinematics(paper_thumb(), target)


# --- refusals -----------------------------------------------------------------------------------------------

_LINK = SpatialLink("l", 0.01, (0.0, 0.0, 0.0), ((1e-6, 0, 0), (0, 1e-6, 0), (0, 0, 1e-6)))


def _chain(axes, coupling=None, name="c"):
    joints = tuple(
        SpatialJoint(f"{name}_j{k + 1}", axis, -1.0, 1.0, xyz=(0.0, 0.0, 0.0) if k == 0 else (0.03, 0.0, 0.0))
        for k, axis in enumerate(axes)
    )
    links = tuple(SpatialLink(f"{name}_l{k + 1}", _LINK.mass, _LINK.com, _LINK.inertia) for k in range(len(axes)))
    return SpatialFinger(name, joints, links, (0.02, 0.0, 0.0), coupling)


@pytest.mark.parametrize(
    ("finger", "why"),
    [
        (_chain([(0, 0, 1), (0, 1, 0), (1, 0, 0)]), r"has joint 'c_j3' not parallel to 'c_j2'"),
        (
            _chain([(0, 1, 1), (0, 0, 1), (0, 0, 1)]),
            r"has its first joint 'c_j1' neither parallel nor perpendicular to the next \(0\.707 = cosine",
        ),
        (_chain([(0, 1, 0), (0, 0, 1)]), r"has 1 planar joint\(s\) after the abduction, not at least 2"),
        (_chain([(0, 0, 1)]), r"has 1 planar joint\(s\) after the abduction, not at least 2"),
        (_chain([(0, 0, 1), (0, 0, 1)], ((1, 1), (0, 1))), r"drives joint 'c_j1' by 2 independent coordinates, not 1"),
        (
            _chain([(0, 0, 1), (0, 0, 1), (0, 0, 1)], ((1, 0), (1, 0), (0, 1))),
            r"does not couple one coordinate to the abduction, one to the base joint and one to all the other",
        ),
    ],
    ids=["not-planar", "oblique-abduction", "one-planar-after-abduction", "one-joint", "mixed-row", "shared-column"],
)
def test_analytic_refuses_other_chains(finger, why):
    pattern = (
        r"^analytic inverse kinematics needs an abduction joint \(optional\) followed by a planar chain; finger 'c' "
        + why
        + r".*: use 'newton'$"
    )
    with pytest.raises(SmarthandError, match=pattern):
        make_spatial_ik_solver("analytic", finger)


def test_anfis_refusals():
    f = random_finger(np.random.default_rng(1), 3)
    with pytest.raises(SmarthandError, match=r"^`inputs` 'stretch' needs the analytic structure: analytic inverse .*"
                       r": use 'newton'; or use 'cartesian'$"):  # fmt: skip
        make_spatial_ik_solver("anfis", f)
    with pytest.raises(SmarthandError, match=r"^`inputs` must be one of \['cartesian', 'polar', 'stretch'\], got 'x'$"):
        make_spatial_ik_solver("anfis", FINGERS["thumb"], inputs="x")
    with pytest.raises(SmarthandError, match=r"^`tolerance` must be a number > 0 \[m\], got 0$"):
        make_spatial_ik_solver("anfis", FINGERS["thumb"], tolerance=0)
    free = _chain([(0, 0, 1), (0, 0, 1)], ((1, 0), (0, 1), (0, 0))[:2])
    free = SpatialFinger(
        "free",
        tuple(SpatialJoint(j.name, j.axis, j.lower, j.upper, xyz=j.xyz) for j in free.joints),
        free.links,
        free.tip,
        ((1.0, 1.0), (0.0, 1.0)),
    )
    with pytest.raises(SmarthandError, match=r"^finger 'free' has an unbounded independent coordinate: ANFIS needs"):
        make_spatial_ik_solver("anfis", free)


def test_newton_option_validation():
    f = FINGERS["thumb"]
    with pytest.raises(SmarthandError, match=r"^`starts` must be a positive int, got 0$"):
        make_spatial_ik_solver("newton", f, starts=0)
    with pytest.raises(SmarthandError, match=r"^`max_iterations` must be a positive int, got 1\.5$"):
        make_spatial_ik_solver("newton", f, max_iterations=1.5)
