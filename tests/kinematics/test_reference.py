"""Tests of the desired joint trajectory q_d(t) built from the fingertip path (eqs. 1-19)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from smarthand import SmarthandError, default_scenario, paper_thumb
from smarthand.kinematics import (
    IK_METHODS,
    PathOutsideWorkspaceError,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    jacobian_dot,
    joint_reference,
)
from smarthand.trajectory import cubic_trajectory

#: The reference interpolates converged IK solutions at its nodes (401 by default over 20 s). Its documented
#: accuracy against inverse kinematics solved at the same instant: 1e-14 rad, 1e-13 rad/s, 1e-11 rad/s^2.
Q_ATOL = 1e-14
DQ_ATOL = 1e-13
DDQ_ATOL = 1e-11
#: So FK(q_d(t)) = p_d(t) to rounding plus |J| Q_ATOL (|J| <= 0.11 m/rad): 1e-15 m, at the nodes and between them.
P_ATOL = 1e-15
#: Five-point differences of q_d in time with H = 1e-2 s over the 20 s paths: truncation H^4 |q^(5)| / 30
#: ~ 1e-14 rad/s, rounding eps |q| / H^2 ~ 1e-11 rad/s^2; allowed 1e-9 rad/s (dq) and 1e-7 rad/s^2 (ddq).
H = 1e-2


def _path(name):
    sc = default_scenario()
    s = sc.fingers[name]
    p = s.path
    return s.finger, s.ik, cubic_trajectory(sc.t0, p.start, p.start_velocity, sc.tf, p.end, p.end_velocity)


@pytest.fixture(scope="module", params=["thumb", "index"])
def reference(request):
    f, method, path = _path(request.param)
    return f, path, joint_reference(f, path, method=method)


@pytest.fixture(scope="module")
def times():
    # 201 times, most of them between the nodes (every 0.05 s by default)
    return np.linspace(0.0, 20.0, 201) + np.r_[0.0, np.full(199, 0.0037), 0.0]


def test_nodes_are_exact_inverse_kinematics(reference):
    f, path, ref = reference
    np.testing.assert_array_equal(ref.t_nodes, np.linspace(path.t0, path.tf, len(ref.t_nodes)))
    p = path.evaluate(ref.t_nodes)[0]
    np.testing.assert_allclose(forward_kinematics(f, ref.q_nodes), p, rtol=0, atol=P_ATOL)
    assert f.within_limits(ref.q_nodes).all()
    np.testing.assert_allclose(ref(ref.t_nodes)[0], ref.q_nodes, rtol=0, atol=1e-15)


def test_reference_tracks_the_fingertip_path(reference, times):
    f, path, ref = reference
    q, dq, ddq = ref(times)
    p, v, a = path.evaluate(times)
    assert q.shape == dq.shape == ddq.shape == (201, f.n_joints)
    np.testing.assert_allclose(forward_kinematics(f, q), p, rtol=0, atol=P_ATOL)
    assert f.within_limits(q).all()
    # rates reproduce the fingertip rates (eqs. 12, 15) to |J| times the rate tolerances (|J| <= 0.11 m/rad)
    J = jacobian(f, q)
    np.testing.assert_allclose((J @ dq[..., None])[..., 0], v, rtol=0, atol=0.11 * DQ_ATOL)
    acc = (J @ ddq[..., None] + jacobian_dot(f, q, dq) @ dq[..., None])[..., 0]
    np.testing.assert_allclose(acc, a, rtol=0, atol=0.11 * DDQ_ATOL)
    # rest at both ends (zero end velocities in Table 1)
    np.testing.assert_allclose(dq[[0, -1]], 0.0, atol=1e-18)


def test_reference_matches_exact_inverse_kinematics(reference, times):
    f, path, ref = reference
    q, dq, ddq = ref(times)
    qe, dqe, ddqe = ref.exact(times)
    np.testing.assert_allclose(forward_kinematics(f, qe), path.evaluate(times)[0], rtol=0, atol=P_ATOL)
    np.testing.assert_allclose(q, qe, rtol=0, atol=Q_ATOL)
    np.testing.assert_allclose(dq, dqe, rtol=0, atol=DQ_ATOL)
    np.testing.assert_allclose(ddq, ddqe, rtol=0, atol=DDQ_ATOL)


def test_reference_rates_are_time_derivatives_of_q_d(reference):
    f, path, ref = reference
    t = np.linspace(1.0, 19.0, 10) + 0.0037
    k = np.arange(-2, 3)
    q = ref(t[:, None] + H * k)[0]  # shape (10, 5, n)
    _, dq, ddq = ref(t)
    dq_fd = (q[:, 0] - 8 * q[:, 1] + 8 * q[:, 3] - q[:, 4]) / (12 * H)
    ddq_fd = (-q[:, 0] + 16 * q[:, 1] - 30 * q[:, 2] + 16 * q[:, 3] - q[:, 4]) / (12 * H**2)
    np.testing.assert_allclose(dq, dq_fd, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ddq, ddq_fd, rtol=0, atol=1e-7)


def test_reference_is_continuous(reference):
    # no branch jump: on a 1 ms grid consecutive angles differ by at most |dq|max dt (+ 1 % margin)
    f, path, ref = reference
    t = np.linspace(0.0, 20.0, 20001)
    q, dq, _ = ref(t)
    assert np.abs(np.diff(q, axis=0)).max() <= 1.01 * np.abs(dq).max() * (t[1] - t[0])


def test_reference_rests_outside_the_time_span(reference):
    f, path, ref = reference
    q, dq, ddq = ref(np.array([-1.0, 25.0]))
    np.testing.assert_allclose(q, ref.q_nodes[[0, -1]], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(dq, 0.0)
    np.testing.assert_array_equal(ddq, 0.0)


def test_reference_shapes(reference):
    f, _, ref = reference
    n = f.n_joints
    assert all(x.shape == (n,) for x in ref(3.0))
    assert all(x.shape == (2, 3, n) for x in ref(np.full((2, 3), 7.5)))
    np.testing.assert_array_equal(ref(np.array([7.5]))[0][0], ref(7.5)[0])


def test_thumb_reference_same_for_analytic_and_newton(times):
    f, _, path = _path("thumb")
    ra = joint_reference(f, path, method="analytic")
    rn = joint_reference(f, path, method="newton")
    # both solve the same well-conditioned problem to rounding at the nodes: 1e-13 rad
    np.testing.assert_allclose(rn.q_nodes, ra.q_nodes, rtol=0, atol=1e-13)
    for xa, xn, tol in zip(ra(times), rn(times), (Q_ATOL, DQ_ATOL, DDQ_ATOL), strict=True):
        np.testing.assert_allclose(xn, xa, rtol=0, atol=2 * tol)


# --- bad input ---------------------------------------------------------------------------------------


def _first_unreachable(f, path, grid, method):
    t = np.linspace(path.t0, path.tf, grid)
    p = path.evaluate(t)[0]
    bad = ~inverse_kinematics(f, p, method=method).reachable
    return t[np.argmax(bad)], p[np.argmax(bad)]


def test_target_just_out_of_reach_raises():
    f = paper_thumb()
    end = [0.0801, 0.0]  # 0.1 mm beyond the 0.08 m reach
    path = cubic_trajectory(0.0, [0.035, 0.060], [0.0, 0.0], 1.0, end, [0.0, 0.0])
    with pytest.raises(
        PathOutsideWorkspaceError,
        match=r"the fingertip path of finger 'thumb' leaves the joint-limited "
        r"workspace at t = [\d.]+ s, p = \[[\d.e-]+, [\d.e-]+\] m",
    ):
        joint_reference(f, path, method="analytic")
    assert issubclass(PathOutsideWorkspaceError, SmarthandError)


def test_out_of_workspace_error_reports_the_first_point_outside():
    f = paper_thumb()
    method = "analytic"
    path = cubic_trajectory(0.0, [0.035, 0.060], [0.0, 0.0], 1.0, [0.0801, 0.0], [0.0, 0.0])
    t_bad, p_bad = _first_unreachable(f, path, 2001, method)  # t = 0.973 s
    with pytest.raises(PathOutsideWorkspaceError) as info:
        joint_reference(f, path, method=method, grid=2001)
    assert f"at t = {t_bad:.4g} s, p = {np.round(p_bad, 6).tolist()} m" in str(info.value)


def test_path_starting_outside_reports_the_start():
    f = paper_thumb()
    start = [0.090, 0.0]  # beyond reach at t0
    path = cubic_trajectory(0.0, start, [0.0, 0.0], 1.0, [0.05, 0.03], [0.0, 0.0])
    with pytest.raises(PathOutsideWorkspaceError, match=r"at t = 0 s, p = \[0\.09, 0\.0\] m"):
        joint_reference(f, path, method="analytic")


def test_unknown_method_and_analytic_index():
    f, _, path = _path("index")
    with pytest.raises(SmarthandError, match=re.escape(f"`method` must be one of {sorted(IK_METHODS)}, got 'pso'")):
        joint_reference(f, path, method="pso")
    with pytest.raises(SmarthandError, match=r"analytic inverse kinematics needs a two-link finger without coupling"):
        joint_reference(f, path, method="analytic")


# --- messages the rest of this module does not match (from the message audit, tests/test_messages.py) ----


@pytest.mark.parametrize("grid", [1, True])
def test_a_grid_of_fewer_than_two_nodes_is_refused(grid):
    path = cubic_trajectory(0.0, (0.035, 0.06), (0, 0), 1.0, (0.0495, 0.06), (0, 0))
    with pytest.raises(SmarthandError, match=rf"`grid` must be an integer >= 2 \(nodes over \[t0, tf\]\), got {grid}"):
        joint_reference(paper_thumb(), path, method="analytic", grid=grid)


@pytest.mark.parametrize(
    ("finger", "ik"), [("thumb", "analytic"), ("thumb", "newton"), ("index", "newton"), ("index", "anfis")]
)
def test_path_solve_equals_node_by_node_ik_and_the_interpolant_equals_scipy_bpoly(paper, finger, ik):
    # Oracles: inverse kinematics solved node by node, each node seeded by the previous solution (what the
    # reference did before solving the path in one compiled call), and SciPy's BPoly.from_derivatives as an
    # independent quintic Hermite on those nodes. Tolerances: the nodes and q to 1e-13 rad; the derivatives
    # differ by BPoly's own round-off (Bernstein coefficients), 1e-12 rad/s and 1e-9 of max |ddq|.
    from scipy.interpolate import BPoly

    from smarthand.kinematics.differential import joint_accelerations, joint_velocities
    from smarthand.simulation import scenario_reference

    ref = scenario_reference(paper, finger, ik=ik)
    p, v, a = ref.path.evaluate(ref.t_nodes)
    q, prev = [], None
    for i in range(len(p)):
        r = ref.solver.solve(p[i : i + 1], initial=prev)
        q.append(r.q[0])
        prev = r.q
    q = np.array(q)
    np.testing.assert_allclose(ref.q_nodes, q, rtol=0, atol=1e-13)
    dq = joint_velocities(ref.finger, q, v)
    ddq = joint_accelerations(ref.finger, q, dq, a)
    poly = BPoly.from_derivatives(ref.t_nodes, np.stack([q, dq, ddq], axis=1), orders=5)
    t = np.random.default_rng(0).uniform(paper.t0 - 1, paper.tf + 1, 4001)  # unsorted, outside the span too
    tc = np.clip(t, paper.t0, paper.tf)
    inside = ((t >= paper.t0) & (t <= paper.tf))[:, None]
    got = ref(t)
    np.testing.assert_allclose(got[0], poly(tc), rtol=0, atol=1e-13)
    np.testing.assert_allclose(got[1], poly(tc, 1) * inside, rtol=0, atol=1e-12)
    expect = poly(tc, 2) * inside
    np.testing.assert_allclose(got[2], expect, rtol=0, atol=1e-9 * np.abs(expect).max())
    assert got[0].shape == (len(t), ref.finger.n_joints)
    assert ref(5.0)[0].shape == (ref.finger.n_joints,)  # a scalar time gives one row


def test_a_solver_without_solve_path_is_followed_node_by_node(paper):
    from smarthand.kinematics.ik.newton import NewtonIK
    from smarthand.kinematics.reference import solve_path

    class NodeByNode:  # a user's method: only `solve`
        def __init__(self, finger):
            self.inner = NewtonIK(finger)

        def solve(self, targets, *, initial=None):
            return self.inner.solve(targets, initial=initial)

    finger = paper.fingers["index"].finger
    ref = joint_reference(finger, cubic_trajectory(0.0, (0.065, 0.08), (0, 0), 20.0, (0.01, 0.06), (0, 0)))
    p = ref.path.evaluate(ref.t_nodes)[0]
    r = solve_path(NodeByNode(finger), p)
    assert r.success and len(r.q) == len(p)
    np.testing.assert_allclose(r.q, ref.q_nodes, rtol=0, atol=1e-13)
