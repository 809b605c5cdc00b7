"""Tests of the sampled joint-limited workspace of spatial fingers and of 3D reachability checks.

Oracles: the planar finger's own box (`Finger.independent_limits`) and reachability (`unreachable_targets`) on
``SpatialFinger.from_planar`` of the paper's fingers; forward kinematics for the sampled points (to 1e-15 m,
round-off); joint limits checked directly on the samples; seeded determinism. Reachability: a target beyond the
chain's reach, and one inside the reach but reachable only outside the joint limits, must both be flagged.
"""

from __future__ import annotations

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.kinematics import unreachable_targets
from smarthand.kinematics.spatial import fingertip_position
from smarthand.kinematics.spatial_workspace import (
    TargetOutsideWorkspaceError,
    check_spatial_reachability,
    spatial_reachability_errors,
    spatial_workspace_samples,
    unreachable_spatial_targets,
)
from smarthand.models import paper_index, paper_thumb
from smarthand.models.spatial import SpatialFinger, SpatialJoint, SpatialLink

PLANAR = {"thumb": paper_thumb(), "index": paper_index()}


@pytest.fixture(params=sorted(PLANAR))
def pair(request):
    planar = PLANAR[request.param]
    return planar, SpatialFinger.from_planar(planar)


def test_box_and_reach_are_the_planar_fingers(pair):
    planar, f = pair
    np.testing.assert_array_equal(f.independent_limits, planar.independent_limits)
    assert f.reach == pytest.approx(planar.reach, rel=1e-15)


def test_samples_lie_in_the_limits_and_on_the_forward_map(pair):
    _, f = pair
    w = spatial_workspace_samples(f, 500, rng=3)
    assert w.theta.shape == (500, f.n_independent) and w.points.shape == (500, 3)
    np.testing.assert_array_equal(w.q, w.theta @ f.coupling_matrix.T)
    assert f.within_limits(w.q, tol=0.0).all()
    np.testing.assert_allclose(w.points, fingertip_position(f, w.q), rtol=0, atol=1e-15)
    box = f.independent_limits
    assert np.all((w.theta >= box[:, 0]) & (w.theta <= box[:, 1]))


def test_samples_are_seeded():
    f = SpatialFinger.from_planar(paper_index())
    a, b = spatial_workspace_samples(f, 50, rng=7), spatial_workspace_samples(f, 50, rng=7)
    np.testing.assert_array_equal(a.points, b.points)
    c = spatial_workspace_samples(f, 50, rng=np.random.default_rng(8))
    assert not np.array_equal(a.points, c.points)


def test_reachability_agrees_with_the_planar_check(pair):
    planar, f = pair
    rng = np.random.default_rng(5)
    p2 = rng.uniform(-1.1 * planar.reach, 1.1 * planar.reach, size=(60, 2))
    p3 = np.column_stack([p2, np.zeros(len(p2))])
    np.testing.assert_array_equal(unreachable_spatial_targets(f, p3), unreachable_targets(planar, p2))
    assert unreachable_spatial_targets(f, p3).any() and not unreachable_spatial_targets(f, p3).all()


def test_workspace_targets_are_reachable(pair):
    _, f = pair
    assert not unreachable_spatial_targets(f, spatial_workspace_samples(f, 40, rng=11).points).any()


def _outside(f: SpatialFinger):
    """A target beyond the reach and one inside it reached only with q1 outside its limits [0, pi/2]."""
    beyond = np.array([1.01 * f.reach, 0.0, 0.0])
    q = np.array([-0.6] + [0.5 * (j.lower + j.upper) for j in f.joints[1:]])
    q[2:] = f.coupling_matrix[2:, 1] * q[1]  # the coupling q3 = 0.7 q2 of the index
    return np.stack([beyond, fingertip_position(f, q)])


def test_targets_outside_reach_or_outside_the_limits_are_flagged(pair):
    _, f = pair
    targets = _outside(f)
    assert np.linalg.norm(targets[1]) < f.reach
    np.testing.assert_array_equal(unreachable_spatial_targets(f, targets), [True, True])
    off_plane = spatial_workspace_samples(f, 1, rng=1).points + [0.0, 0.0, 0.01]  # a planar chain stays at z = 0
    assert unreachable_spatial_targets(f, off_plane)[0]


def test_reachability_messages(pair):
    _, f = pair
    targets = np.vstack([spatial_workspace_samples(f, 1, rng=2).points, _outside(f)])
    errors = spatial_reachability_errors(f, targets, name="fingers.x.trajectory.start")
    assert len(errors) == 2
    assert errors[0].startswith("fingers.x.trajectory.start[1]: target [")
    assert f"is outside the joint-limited workspace of finger {f.name!r} (distance" in errors[0]
    assert errors[1].startswith("fingers.x.trajectory.start[2]: ")
    with pytest.raises(
        TargetOutsideWorkspaceError,
        match=rf"^targets\[1\]: target .* m is outside the joint-limited workspace of finger '{f.name}' \(distance "
        r"[0-9.e-]+ m from its knuckle, reach [0-9.e-]+ m\) \(and 1 more unreachable target\(s\)\)$",
    ):
        check_spatial_reachability(f, targets)
    check_spatial_reachability(f, targets[:1])  # reachable: no error


def test_sample_count_is_validated():
    f = SpatialFinger.from_planar(paper_thumb())
    with pytest.raises(SmarthandError, match=r"^`n` must be a positive int, got 0$"):
        spatial_workspace_samples(f, 0)


def test_a_coupling_that_leaves_almost_nothing_is_refused():
    # joint 1 = theta1 + theta2 limited to a micro-radian: hardly any draw of the box [-pi, pi]^2 satisfies it
    link = SpatialLink("l", 0.01, (0.0, 0.0, 0.0), ((1e-6, 0, 0), (0, 1e-6, 0), (0, 0, 1e-6)))
    joints = (
        SpatialJoint("j1", (0, 0, 1), 0.0, 1e-6),
        SpatialJoint("j2", (0, 0, 1), -np.pi, np.pi, xyz=(0.04, 0, 0)),
        SpatialJoint("j3", (0, 0, 1), -np.pi, np.pi, xyz=(0.04, 0, 0)),
    )
    links = tuple(SpatialLink(f"l{i}", link.mass, link.com, link.inertia) for i in range(3))
    f = SpatialFinger("narrow", joints, links, (0.03, 0, 0), ((1, 1), (1, 0), (0, 1)))
    with pytest.raises(SmarthandError, match=r"^finger 'narrow': only \d+ of 1000 draws .* almost nothing of the box"):
        spatial_workspace_samples(f, 10, rng=0)
