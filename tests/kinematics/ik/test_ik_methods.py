"""Tests of inverse kinematics (eqs. 10-11, 18-19): the method contract, FK/IK identities, closed forms, errors."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarthand import Finger, SmarthandError, paper_index, paper_thumb
from smarthand.kinematics import (
    IK_METHODS,
    IKResult,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    make_ik_solver,
    unreachable_targets,
    workspace_boundary,
    workspace_samples,
)
from smarthand.kinematics.ik.base import POSITION_TOLERANCE, make_result

#: Fingertip positions after FK(IK(p)) match p to 1e-14 m: positions are ~0.1 m (1 ulp ~ 1.4e-17 m), and a
#: Newton solution found one turn away and shifted back by 2 pi carries ~1e-15 rad of round-off.
P_ATOL = 1e-14


def _q_tol(f, q):
    """IK(FK(q)) recovers q to rounding amplified by the conditioning: 1e-12 + 1e-15 cond(J S) [rad]."""
    return 1e-12 + 1e-15 * np.linalg.cond(jacobian(f, q) @ f.coupling_matrix)[..., None]


def _inside(f, rng, m):
    """`m` random joint configurations inside the joint limits (uniform over the independent box) [rad]."""
    box = f.independent_limits
    return rng.uniform(box[:, 0], box[:, 1], (m, f.n_independent)) @ f.coupling_matrix.T


PAIRS = [
    pytest.param(paper_thumb(), "analytic", id="thumb-analytic"),
    pytest.param(paper_thumb(), "newton", id="thumb-newton"),
    pytest.param(paper_index(), "newton", id="index-newton"),
]


# --- the contract every registered method honours ---------------------------------------------------


def test_registry_holds_the_paper_methods():
    assert {"analytic", "newton"} <= set(IK_METHODS)


@pytest.mark.parametrize("method", sorted(IK_METHODS))
def test_every_method_honours_the_result_contract(method):
    f = paper_thumb()  # every method handles a two-link finger
    reachable = forward_kinematics(f, [[0.8, -0.6], [0.3, -1.2]])
    targets = np.vstack([reachable, [[0.2, 0.0]]])  # the last is beyond the 0.08 m reach
    res = inverse_kinematics(f, targets, method=method)
    assert isinstance(res, IKResult) and res.method == method
    assert res.q.shape == (3, 2) and np.all(np.isfinite(res.q))
    assert res.position_error.shape == res.within_limits.shape == res.reachable.shape == (3,)
    np.testing.assert_array_equal(res.reachable, [True, True, False])
    assert res.success is False and res.message == "1 of 3 targets not reached within the joint limits"
    # errors are measured independently of the method
    np.testing.assert_allclose(
        res.position_error, np.linalg.norm(forward_kinematics(f, res.q) - targets, axis=-1), rtol=1e-15
    )
    # a target counts as reached exactly when it is inside the limits and within the method's own tolerance
    np.testing.assert_array_equal(res.reachable, res.within_limits & (res.position_error <= res.tolerance))
    assert res.tolerance >= POSITION_TOLERANCE
    ok = inverse_kinematics(f, reachable[0], method=method)  # a single target, shape (2,)
    assert ok.success and ok.message == "all targets reached" and ok.q.shape == (1, 2)


def test_a_registered_method_plugs_in(monkeypatch):
    class Fixed:
        name = "fixed"

        def __init__(self, finger, *, value=0.5):
            self.finger, self.value = finger, value

        def solve(self, targets, *, initial=None):
            q = np.full((len(targets), self.finger.n_joints), self.value)
            return make_result(self.finger, targets, q, self.name, POSITION_TOLERANCE)

    monkeypatch.setitem(IK_METHODS, "fixed", Fixed)
    f = paper_thumb()
    p = forward_kinematics(f, [-0.25, -0.25])
    res = inverse_kinematics(f, p, method="fixed", value=-0.25)  # options reach the factory
    assert res.method == "fixed" and res.position_error[0] < P_ATOL and not res.within_limits[0]
    assert "fixed" in sorted(IK_METHODS)
    with pytest.raises(SmarthandError, match=re.escape(f"`method` must be one of {sorted(IK_METHODS)}, got 'nope'")):
        make_ik_solver("nope", f)


# --- identities: FK o IK = id on the workspace, IK o FK = id inside the limits ------------------------


@pytest.mark.parametrize(("f", "method"), PAIRS)
def test_fk_of_ik_is_identity_over_the_joint_limited_workspace(f, method):
    rng = np.random.default_rng(11)
    p = forward_kinematics(f, _inside(f, rng, 400))
    res = inverse_kinematics(f, p, method=method)
    assert res.success and res.within_limits.all()
    np.testing.assert_allclose(forward_kinematics(f, res.q), p, rtol=0, atol=P_ATOL)
    assert res.position_error.max() <= P_ATOL


@pytest.mark.parametrize(("f", "method"), PAIRS)
def test_ik_of_fk_recovers_q_inside_the_limits(f, method):
    # inside the paper's limits the fingertip map is one-to-one, so the solution is unique
    rng = np.random.default_rng(12)
    q = _inside(f, rng, 400)
    res = inverse_kinematics(f, forward_kinematics(f, q), method=method)
    assert np.all(np.abs(res.q - q) <= _q_tol(f, q))


def test_index_solutions_keep_the_coupling():
    f = paper_index()
    q = inverse_kinematics(f, forward_kinematics(f, _inside(f, np.random.default_rng(13), 50))).q
    np.testing.assert_allclose(q[:, 2], 0.7 * q[:, 1], rtol=1e-15, atol=0)  # q3 = 0.7 q2, eq. 18


def test_analytic_and_newton_agree_on_the_thumb():
    f = paper_thumb()
    q = _inside(f, np.random.default_rng(14), 300)
    p = forward_kinematics(f, q)
    qa = inverse_kinematics(f, p, method="analytic").q
    qn = inverse_kinematics(f, p, method="newton").q
    assert np.all(np.abs(qa - qn) <= 2 * _q_tol(f, q))


def test_analytic_is_eqs_10_11():
    # written out as printed, with tan^-1(Y/X), valid for X > 0
    f = paper_thumb()
    L1, L2 = f.lengths
    q = _inside(f, np.random.default_rng(15), 300)
    X, Y = forward_kinematics(f, q).T
    keep = X > 1e-3
    X, Y = X[keep], Y[keep]
    q2 = -np.arccos((X**2 + Y**2 - L1**2 - L2**2) / (2 * L1 * L2))
    q1 = np.arctan(Y / X) - np.arctan(L2 * np.sin(q2) / (L1 + L2 * np.cos(q2)))
    got = inverse_kinematics(f, np.c_[X, Y], method="analytic").q
    np.testing.assert_allclose(got, np.c_[q1, q2], rtol=0, atol=1e-12 + 1e-15 * np.abs(1 / np.sin(q2)).max())


def test_analytic_picks_elbow_up_even_when_elbow_down_is_inside_wider_limits():
    f = Finger(name="wide", lengths=(0.04, 0.04), masses=(1, 1), inertias=(1, 1), joint_limits=((-3, 3), (-3, 3)))
    q_down = np.array([0.2, 0.9])
    res = inverse_kinematics(f, forward_kinematics(f, q_down), method="analytic")
    assert res.success and res.q[0, 1] == pytest.approx(-0.9, abs=1e-12)


def test_newton_follows_the_branch_of_its_initial_guess():
    f = Finger(name="wide", lengths=(0.04, 0.04), masses=(1, 1), inertias=(1, 1), joint_limits=((-3, 3), (-3, 3)))
    q_down = np.array([[0.2, 0.9]])
    p = forward_kinematics(f, q_down)
    res = inverse_kinematics(f, p, method="newton", initial=q_down + 0.05)
    assert res.success
    np.testing.assert_allclose(res.q, q_down, rtol=0, atol=1e-12)


def test_newton_on_a_base_offset_finger():
    f0 = paper_index()
    f = Finger(f0.name, f0.lengths, f0.masses, f0.inertias, f0.joint_limits, base=(0.012, -0.004), coupling=f0.coupling)
    q = _inside(f, np.random.default_rng(16), 100)
    res = inverse_kinematics(f, forward_kinematics(f, q))
    assert res.success and np.all(np.abs(res.q - q) <= _q_tol(f, q))


# --- random fingers ---------------------------------------------------------------------------------


@st.composite
def elbow_up_thumbs(draw):
    """Random two-link fingers with q1 in a window inside (-pi, pi) and q2 in [-w, 0] (elbow up), w < pi."""
    L1, L2 = draw(st.floats(0.005, 0.2)), draw(st.floats(0.005, 0.2))
    lo1 = draw(st.floats(-3.0, 2.0))
    hi1 = draw(st.floats(lo1 + 0.1, 3.1))
    w = draw(st.floats(0.1, 3.0))
    base = (draw(st.floats(-0.05, 0.05)), draw(st.floats(-0.05, 0.05)))
    return Finger(
        name="thumb-like",
        lengths=(L1, L2),
        masses=(1, 1),
        inertias=(1, 1),
        joint_limits=((lo1, hi1), (-w, 0.0)),
        base=base,
    )


@settings(deadline=None, max_examples=60, derandomize=True)
@given(elbow_up_thumbs(), st.floats(0.02, 0.98), st.floats(0.02, 0.98))
def test_random_two_link_fingers_analytic_and_newton(f, s1, s2):
    # targets 2 % of each range inside the box: off the straight finger, and off the limits, where
    # multi-start Newton may miss a solution lying exactly on the boundary (see the corner test below)
    (lo1, hi1), (lo2, _) = f.joint_limits
    q = np.array([[lo1 + s1 * (hi1 - lo1), lo2 * s2]])
    p = forward_kinematics(f, q)
    # eq. 10's arccos argument (r^2 - L1^2 - L2^2) / (2 L1 L2) loses digits by cancellation when the links
    # differ much, and arccos amplifies them by 1 / |sin q2|: the closed form's condition number is ~cond.
    L1, L2 = f.lengths
    cond = max(1.0, (L1 + L2) ** 2 / (2 * L1 * L2 * abs(np.sin(q[0, 1]))))
    for method in ("analytic", "newton"):
        res = inverse_kinematics(f, p, method=method)
        assert res.success, method
        assert res.position_error[0] <= 1e-15 * (f.reach + np.abs(f.base).max()) * 8 * cond
    qa = inverse_kinematics(f, p, method="analytic").q
    assert np.all(np.abs(qa - q) <= 1e-11 * (f.reach + np.abs(f.base).max()) / min(f.lengths) + _q_tol(f, q))


def test_newton_keeps_solutions_equal_to_an_in_limits_configuration_modulo_two_pi():
    # revolute joints are 2 pi periodic. For this interior target Newton converges from the grid starts to
    # (0.09375, -0.5 + 2 pi), (0.09375, -0.5 - 2 pi), (0.09375, -0.5 - 6 pi), ..., all the configuration
    # q = (0.09375, -0.5) inside the limits, but it checks the limits without wrapping the angles and
    # reports the target unreachable, returning q = (0.09375, 5.783)
    f = Finger(
        name="long-short",
        lengths=(0.125, 0.005859375),
        masses=(1, 1),
        inertias=(1, 1),
        joint_limits=((0.0, 3.0), (-1.0, 0.0)),
    )
    q = np.array([[0.09375, -0.5]])
    p = forward_kinematics(f, q)
    assert inverse_kinematics(f, p, method="analytic").success
    res = inverse_kinematics(f, p, method="newton")
    assert res.success, res.q
    np.testing.assert_allclose(res.q, q, rtol=0, atol=1e-9)


# --- workspace --------------------------------------------------------------------------------------


@pytest.mark.parametrize("f", [paper_thumb(), paper_index()], ids=["thumb", "index"])
def test_workspace_samples_and_boundary_are_reachable(f):
    S = f.coupling_matrix
    pts = workspace_samples(f, n=15)
    assert pts.shape == (15 * 15, 2)
    # the grid includes the straight finger (at full reach, a fold of the fingertip map where Newton
    # cannot pin q to within the 1e-9 rad limit tolerance at a corner of the box): leave those out
    bent = np.linalg.norm(pts - f.base, axis=1) < f.reach * (1 - 1e-9)
    assert np.count_nonzero(~bent) == 15
    assert not unreachable_targets(f, pts[bent]).any()
    # the boundary is the image of the boundary of the independent box, walked counter-clockwise
    (a0, a1), (b0, b1) = f.independent_limits
    s = np.arange(20) / 20
    theta = np.concatenate(
        [
            np.c_[a0 + (a1 - a0) * s, np.full(20, b0)],
            np.c_[np.full(20, a1), b0 + (b1 - b0) * s],
            np.c_[a1 - (a1 - a0) * s, np.full(20, b1)],
            np.c_[np.full(20, a0), b1 - (b1 - b0) * s],
        ]
    )
    edge = workspace_boundary(f, n=20)
    np.testing.assert_allclose(edge, forward_kinematics(f, theta @ S.T), rtol=0, atol=P_ATOL)
    # off the straight-finger edge (a fold of the map, where q is ill-determined) every boundary point is reachable
    bent = np.abs(theta[:, 1]) > 1e-3
    assert not unreachable_targets(f, edge[bent]).any()


def test_points_just_beyond_reach_are_unreachable():
    f = paper_thumb()
    far = np.array([[0.0801 * np.cos(a), 0.0801 * np.sin(a)] for a in (0.1, 0.7, 1.4)])
    behind = np.array([[-0.02, -0.02]])  # q1 in [0, 90 deg] and elbow up cannot reach the third quadrant
    assert unreachable_targets(f, np.vstack([far, behind])).all()


# --- bad input ----------------------------------------------------------------------------------------


def test_unknown_method_lists_the_valid_ones():
    assert {"analytic", "newton"} <= set(IK_METHODS)
    listed = re.escape(f"`method` must be one of {sorted(IK_METHODS)}, got 'pso'")
    with pytest.raises(SmarthandError, match=listed):
        inverse_kinematics(paper_thumb(), [0.04, 0.04], method="pso")


def test_analytic_refuses_the_index_finger():
    msg = (
        r"analytic inverse kinematics needs a two-link finger without coupling; finger 'index' has 3 joints "
        r"and 2 independent coordinates: use 'newton'"
    )
    with pytest.raises(SmarthandError, match=msg):
        inverse_kinematics(paper_index(), [0.05, 0.05], method="analytic")


def test_analytic_refuses_a_coupled_two_link_finger():
    f = Finger(
        name="one-dof",
        lengths=(0.04, 0.04),
        masses=(1, 1),
        inertias=(1, 1),
        joint_limits=((0, 1), (-1, 0)),
        coupling=((1.0,), (-1.0,)),
    )
    with pytest.raises(SmarthandError, match=r"finger 'one-dof' has 2 joints and 1 independent coordinates"):
        make_ik_solver("analytic", f)


@pytest.mark.parametrize(
    ("targets", "match"),
    [
        ([0.1, 0.2, 0.3], r"`targets` must have shape \(n, 2\), got \(3,\)"),
        (np.zeros((2, 3)), r"`targets` must have shape \(n, 2\), got \(2, 3\)"),
        ([0.04, np.nan], r"`targets` must be finite, got nan"),
        ([[0.04, 0.04], [np.inf, 0.0]], r"`targets` must be finite, got inf"),
    ],
)
def test_bad_targets(targets, match):
    with pytest.raises(SmarthandError, match=match):
        inverse_kinematics(paper_thumb(), targets)


def test_bad_initial_guess():
    with pytest.raises(SmarthandError, match=r"`initial` must have shape \(1, 3\), got \(1, 2\)"):
        inverse_kinematics(paper_index(), [0.05, 0.05], initial=[0.1, 0.2])
    with pytest.raises(SmarthandError, match=r"`initial` must be finite, got nan"):
        inverse_kinematics(paper_thumb(), [0.05, 0.05], initial=[0.1, np.nan])
