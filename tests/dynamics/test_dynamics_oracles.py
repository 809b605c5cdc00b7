"""Tests of the Lagrangian dynamics (eqs. 20-25) against closed forms, identities and invariants.

Conventions checked: gravity g along -y of the finger plane, link k's centre of mass at distance
``com[k]`` from joint k along the link, inertias about the centre of mass (z axis).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from smarthand import Finger, SmarthandError, paper_index, paper_thumb
from smarthand.dynamics import (
    STANDARD_GRAVITY,
    coriolis,
    derive_dynamics,
    format_equations,
    forward_dynamics,
    gravity_vector,
    inverse_dynamics,
    kinetic_energy,
    mass_matrix,
    mass_matrix_and_bias,
    nonlinear_terms,
    potential_energy,
)
from smarthand.kinematics import link_points
from strategies import FRACTIONS, GRAVITY, fingers

G0 = STANDARD_GRAVITY
#: Closed forms and independent formulas agree to rounding: 1e-13 relative to the largest entry.
RTOL = 1e-13


def _close(got, want, rtol=RTOL):
    """Entrywise agreement relative to the largest magnitude of `want` (entries can vanish)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    scale = max(np.abs(want).max(), 1e-300)
    assert np.abs(got - want).max() <= rtol * scale, (np.abs(got - want).max() / scale, got, want)


def states(n_max=4):
    vec = st.lists(st.floats(-np.pi, np.pi, allow_subnormal=False), min_size=n_max, max_size=n_max).map(np.array)
    return st.tuples(vec, vec.map(lambda x: 3 * x), vec.map(lambda x: 0.01 * x))


# --- an independent implementation from the centre-of-mass Jacobians ----------------------------


def com_jacobians(f, q):
    """Positions c_k, shape (n, 2), and Jacobians dc_k/dq, shape (n, 2, n), of the centres of mass."""
    n = f.n_joints
    phi = np.cumsum(q)
    e = np.c_[np.cos(phi), np.sin(phi)]
    e_perp = np.c_[-np.sin(phi), np.cos(phi)]
    c = np.zeros((n, 2))
    Jc = np.zeros((n, 2, n))
    for k in range(n):
        arms = [*f.lengths[:k], f.com[k]]
        c[k] = np.asarray(f.base) + sum(a * e[j] for j, a in enumerate(arms))
        for i in range(k + 1):  # q_i moves every segment j >= i of link k's chain
            Jc[k, :, i] = sum(arms[j] * e_perp[j] for j in range(i, k + 1))
    return c, Jc


def mass_matrix_from_jacobians(f, q):
    """M = sum_k m_k Jc_k' Jc_k + I_k w_k w_k', with w_k = (1, ..., 1, 0, ..., 0) (k+1 ones)."""
    _, Jc = com_jacobians(f, q)
    n = f.n_joints
    M = np.zeros((n, n))
    for k in range(n):
        w = (np.arange(n) <= k).astype(float)
        M += f.masses[k] * Jc[k].T @ Jc[k] + f.inertias[k] * np.outer(w, w)
    return M


def gravity_from_jacobians(f, q, g):
    """G = dV/dq = sum_k m_k g (dy_ck/dq)."""
    _, Jc = com_jacobians(f, q)
    return sum(m * g * Jc[k, 1] for k, m in enumerate(f.masses))


# --- closed forms ---------------------------------------------------------------------------------


@settings(deadline=None, max_examples=60, derandomize=True)
@given(
    st.floats(0.005, 0.2),
    st.floats(0.001, 0.5),
    st.floats(1e-9, 1e-3),
    FRACTIONS,
    st.floats(-4, 4),
    st.floats(-10, 10),
    GRAVITY,
)
def test_one_link_pendulum(L, m, inertia, frac, q, dq, g):
    r = frac * L
    f = Finger(name="pendulum", lengths=(L,), masses=(m,), inertias=(inertia,), com=(r,), joint_limits=((-4, 4),))
    _close(mass_matrix(f, [q]), [[inertia + m * r * r]])
    np.testing.assert_array_equal(coriolis(f, [q], [dq]), [0.0])
    _close(gravity_vector(f, [q], g=g), [m * g * r * np.cos(q)], rtol=1e-14)
    assert potential_energy(f, [q], g=g) == pytest.approx(m * g * r * np.sin(q), rel=1e-14, abs=1e-300)
    assert kinetic_energy(f, [q], [dq]) == pytest.approx(0.5 * (inertia + m * r * r) * dq * dq, rel=1e-14, abs=1e-300)


@settings(deadline=None, max_examples=80, derandomize=True)
@given(fingers(n=st.just(2)), states(2), GRAVITY)
def test_two_link_textbook_formulas(f, state, g):
    (q1, q2), (dq1, dq2), _ = state
    L1, _ = f.lengths
    m1, m2 = f.masses
    I1, I2 = f.inertias
    r1, r2 = f.com
    c2 = np.cos(q2)
    h = m2 * L1 * r2 * np.sin(q2)
    M = [
        [I1 + I2 + m1 * r1**2 + m2 * (L1**2 + r2**2 + 2 * L1 * r2 * c2), I2 + m2 * (r2**2 + L1 * r2 * c2)],
        [I2 + m2 * (r2**2 + L1 * r2 * c2), I2 + m2 * r2**2],
    ]
    C = [-h * (2 * dq1 * dq2 + dq2**2), h * dq1**2]
    G = [(m1 * r1 + m2 * L1) * g * np.cos(q1) + m2 * r2 * g * np.cos(q1 + q2), m2 * r2 * g * np.cos(q1 + q2)]
    q, dq = [q1, q2], [dq1, dq2]
    _close(mass_matrix(f, q), M)
    _close(coriolis(f, q, dq), C, rtol=1e-12)  # cancellation in the expanded form costs a digit
    _close(gravity_vector(f, q, g=g), G)


@pytest.mark.parametrize("f", [paper_thumb(), paper_index()], ids=["thumb", "index"])
def test_paper_fingers_hanging_or_standing_straight_feel_no_gravity_torque(f):
    # straight down or up (q1 = -+pi/2, other joints 0) every centre of mass is on the vertical through
    # the joints: no weight has a lever arm, so G = 0 to rounding of m g L ~ 1e-2 N m
    n = f.n_joints
    for angle in (-np.pi / 2, np.pi / 2):
        q = np.zeros(n)
        q[0] = angle
        assert np.abs(gravity_vector(f, q)).max() <= 1e-15 * G0 * sum(f.masses) * f.reach
    # horizontal and straight: G_1 = g sum_k m_k x_ck
    c, _ = com_jacobians(f, np.zeros(n))
    assert gravity_vector(f, np.zeros(n))[0] == pytest.approx(G0 * np.dot(f.masses, c[:, 0]), rel=1e-14)


# --- identities with the independent implementation ----------------------------------------------


@settings(deadline=None, max_examples=80, derandomize=True)
@given(fingers(), states(), GRAVITY)
def test_mass_matrix_gravity_and_energies_from_com_jacobians(f, state, g):
    n = f.n_joints
    q, dq = state[0][:n], state[1][:n]
    _close(mass_matrix(f, q), mass_matrix_from_jacobians(f, q))
    _close(gravity_vector(f, q, g=g), gravity_from_jacobians(f, q, g), rtol=1e-12)
    c, Jc = com_jacobians(f, q)
    omega = np.cumsum(dq)
    T = sum(0.5 * m * np.sum((Jc[k] @ dq) ** 2) + 0.5 * f.inertias[k] * omega[k] ** 2 for k, m in enumerate(f.masses))
    assert kinetic_energy(f, q, dq) == pytest.approx(T, rel=1e-13, abs=1e-300)
    V = sum(m * g * (c[k, 1] - f.base[1]) for k, m in enumerate(f.masses))
    scale = g * sum(m * (k + 1) * max(f.lengths) for k, m in enumerate(f.masses))
    assert abs(potential_energy(f, q, g=g) - V) <= 1e-14 * scale
    # the centres of mass lie on the links drawn by link_points
    pts = link_points(f, q)
    for k in range(n):
        along = pts[k] + f.com[k] / f.lengths[k] * (pts[k + 1] - pts[k])
        np.testing.assert_allclose(c[k], along, rtol=0, atol=1e-15 * (f.reach + 0.2))


@settings(deadline=None, max_examples=60, derandomize=True)
@given(fingers(), states())
def test_coriolis_from_the_mass_matrix(f, state):
    # C = Mdot dq - 1/2 d(dq' M dq)/dq, derivatives of M by central differences with step 1e-5 rad:
    # truncation 1e-10 relative, rounding eps / 1e-5 ~ 2e-11 relative; tolerance 1e-8 of |Mdot| |dq|
    n = f.n_joints
    q, dq = state[0][:n], state[1][:n]
    h = 1e-5
    dM = [(mass_matrix(f, q + h * e) - mass_matrix(f, q - h * e)) / (2 * h) for e in np.eye(n)]
    Mdot = sum(dM[i] * dq[i] for i in range(n))
    C_ref = Mdot @ dq - 0.5 * np.array([dq @ dM[i] @ dq for i in range(n)])
    # |M| enters the scale too: the differences of M carry its rounding, eps |M| / h
    scale = (np.abs(dM).max() + 1e-3 * np.abs(mass_matrix(f, q)).max()) * np.abs(dq).max() ** 2 * n
    assert np.abs(coriolis(f, q, dq) - C_ref).max() <= 1e-8 * scale
    # the skew-symmetry of Mdot - 2 C_mat, as a power identity: dq' C = 1/2 dq' Mdot dq
    assert abs(dq @ coriolis(f, q, dq) - 0.5 * dq @ Mdot @ dq) <= 1e-8 * scale * np.abs(dq).max()


@pytest.mark.parametrize("n", [1, 2, 3])
def test_symbolic_christoffel_form_and_skew_symmetry(n):
    # exactly: C_i = sum_jk Gamma_ijk dq_j dq_k with Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2,
    # and dq' (Mdot - 2 C_mat) dq = 0, i.e. dq' Mdot dq = 2 dq' C
    d = derive_dynamics(n)
    q, dq, M = d.q, d.dq, d.M
    for i in range(n):
        c = sum(
            sp.Rational(1, 2)
            * (sp.diff(M[i, j], q[k]) + sp.diff(M[i, k], q[j]) - sp.diff(M[j, k], q[i]))
            * dq[j]
            * dq[k]
            for j in range(n)
            for k in range(n)
        )
        assert sp.expand(sp.expand_trig(c - d.C[i])) == 0
    Mdot = M.applyfunc(lambda e: sum(sp.diff(e, q[j]) * dq[j] for j in range(n)))
    v = sp.Matrix(dq)
    assert sp.expand((v.T * Mdot * v)[0] - 2 * (v.T * d.C)[0]) == 0
    assert sp.simplify(M - M.T) == sp.zeros(n, n)
    # G is the gradient of V and T = 1/2 dq' M dq
    assert all(sp.expand(sp.diff(d.V, q[i]) - d.G[i]) == 0 for i in range(n))
    assert sp.expand(sp.expand_trig(d.T - (v.T * M * v)[0] / 2)) == 0


# --- invariants -----------------------------------------------------------------------------------


@settings(deadline=None, max_examples=100, derandomize=True)
@given(fingers(), states())
def test_mass_matrix_symmetric_positive_definite(f, state):
    n = f.n_joints
    q = state[0][:n]
    M = mass_matrix(f, q)
    assert M.shape == (n, n)
    np.testing.assert_array_equal(M, M.T)
    np.linalg.cholesky(M)  # raises if not positive definite
    # M = (point-mass part, PSD) + sum_k I_k w_k w_k' (PD): its smallest eigenvalue is at least that
    # of the rotational part, up to rounding (1e-9 relative)
    W = sum(inertia * np.outer(np.arange(n) <= k, np.arange(n) <= k) for k, inertia in enumerate(f.inertias))
    assert np.linalg.eigvalsh(M)[0] >= np.linalg.eigvalsh(W)[0] * (1 - 1e-9)


@settings(deadline=None, max_examples=60, derandomize=True)
@given(fingers(), states(), st.floats(-np.pi, np.pi), st.floats(-3, 3))
def test_symmetries(f, state, alpha, s):
    n = f.n_joints
    q, dq = state[0][:n], state[1][:n]
    turned = q.copy()
    turned[0] += alpha
    # M and C do not depend on the absolute angle q1
    _close(mass_matrix(f, turned), mass_matrix(f, q))
    _close(coriolis(f, turned, dq), coriolis(f, q, dq), rtol=1e-12)
    # C is quadratic in dq and vanishes at rest; G is linear in g and independent of dq
    _close(coriolis(f, q, s * dq), s * s * coriolis(f, q, dq), rtol=1e-12)
    np.testing.assert_array_equal(coriolis(f, q, np.zeros(n)), 0.0)
    _close(gravity_vector(f, q, g=2.5 * G0), 2.5 * gravity_vector(f, q), rtol=1e-14)
    np.testing.assert_array_equal(gravity_vector(f, q, g=0.0), 0.0)
    _close(nonlinear_terms(f, q, dq), coriolis(f, q, dq) + gravity_vector(f, q), rtol=0)


@settings(deadline=None, max_examples=80, derandomize=True)
@given(fingers(), states(), GRAVITY)
def test_inverse_and_forward_dynamics_are_inverses(f, state, g):
    n = f.n_joints
    q, dq, tau = state[0][:n], state[1][:n], state[2][:n]
    M, N = mass_matrix_and_bias(f, q, dq, g=g)
    _close(M, mass_matrix(f, q), rtol=1e-15)  # the same expressions, compiled together
    _close(N, nonlinear_terms(f, q, dq, g=g), rtol=1e-14)
    ddq = forward_dynamics(f, q, dq, tau, g=g)
    # tau -> ddq -> tau loses cond(M) digits only in ddq; the round trip in tau is backward stable:
    # 1e-13 relative to the terms summed, |tau| + |N| + |M| |ddq|
    tau_back = inverse_dynamics(f, q, dq, ddq, g=g)
    terms = np.abs(tau).max() + np.abs(N).max() + np.abs(M).max() * np.abs(ddq).max() + 1e-300
    assert np.abs(tau_back - tau).max() <= 1e-13 * terms
    # ddq -> tau -> ddq, relative to cond(M) (|ddq| + |M^-1 N|), or to the model's torque unit over the
    # smallest eigenvalue of M when those vanish
    ddq0 = state[1][:n]
    ddq_back = forward_dynamics(f, q, dq, inverse_dynamics(f, q, dq, ddq0, g=g), g=g)
    cond = np.linalg.cond(M)
    unit = 1e-3 * sum(f.masses) * f.reach * (f.reach * (1 + np.abs(dq).max()) ** 2 + g)
    scale = max(np.abs(ddq0).max() + np.abs(np.linalg.solve(M, N)).max(), unit / np.linalg.eigvalsh(M)[0])
    assert np.abs(ddq_back - ddq0).max() <= 1e-14 * cond * scale


# --- energy along trajectories (scipy DOP853, rtol = atol = 1e-12) ---------------------------------

#: Relative drift of T + V (or of T + V - work) over 2 s, relative to the energy scale max(T) + max|V|.
ENERGY_DRIFT = 1e-9


def _integrate(f, x0, g, tau=None, t_end=2.0):
    n = f.n_joints

    def rhs(t, x):
        q, dq = x[:n], x[n : 2 * n]
        u = np.zeros(n) if tau is None else tau(t)
        return np.concatenate([dq, forward_dynamics(f, q, dq, u, g=g), [dq @ u]])

    sol = solve_ivp(
        rhs,
        (0.0, t_end),
        np.concatenate([x0, [0.0]]),
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        dense_output=False,
        t_eval=np.linspace(0.0, t_end, 41),
    )
    assert sol.success
    return sol


def _energy(f, sol, g):
    n = f.n_joints
    T = np.array([kinetic_energy(f, x[:n], x[n : 2 * n]) for x in sol.y.T])
    V = np.array([potential_energy(f, x[:n], g=g) for x in sol.y.T])
    return T, V, sol.y[-1]


CASES = [
    pytest.param(paper_thumb(), [0.8, -0.6, 2.0, -3.0], id="thumb"),
    pytest.param(paper_index(), [0.5, 0.9, 0.6, 1.5, -2.0, 2.5], id="index"),
]


@pytest.mark.parametrize(("f", "x0"), CASES)
@pytest.mark.parametrize("g", [0.0, G0], ids=["no-gravity", "gravity"])
def test_energy_is_conserved_without_torque(f, x0, g):
    T, V, _ = _energy(f, _integrate(f, np.array(x0, dtype=float), g), g)
    E = T + V
    scale = T.max() + np.abs(V).max()
    assert np.abs(E - E[0]).max() <= ENERGY_DRIFT * scale
    if g == 0.0:
        np.testing.assert_array_equal(V, 0.0)
    else:  # the motion does exchange kinetic and potential energy
        assert np.ptp(V) > 1e-3 * scale


@pytest.mark.parametrize(("f", "x0"), CASES)
def test_power_balance_with_torque(f, x0):
    # d/dt (T + V) = dq' tau: the energy gained equals the work done by the joint torques
    n = f.n_joints
    amp = 3e-4 * np.arange(1, n + 1)  # N m: a few % of the gravity torques m g L ~ 1e-2 N m, moderate motion

    def tau(t):
        return amp * np.sin(3.0 * t + np.arange(n))

    T, V, W = _energy(f, _integrate(f, np.array(x0, dtype=float), G0, tau), G0)
    E = T + V
    scale = T.max() + np.abs(V).max() + np.abs(W).max()
    assert np.abs(W).max() > 1e-2 * scale  # the torques do significant work
    assert np.abs((E - E[0]) - W).max() <= ENERGY_DRIFT * scale


# --- the symbolic derivation's public face ----------------------------------------------------------


def test_format_equations_text_and_latex():
    text = format_equations(2, finger_name="thumb")
    assert text.startswith("thumb: M(q) q'' + C(q, q') + G(q) = tau")
    for key in ("M11 =", "M12 =", "M22 =", "C1 =", "C2 =", "G1 =", "G2 =", "(M is symmetric: Mji = Mij)"):
        assert key in text
    assert "M21 =" not in text
    latex = format_equations(3, fmt="latex")
    assert latex.startswith("% 3-link finger") and r"\begin{align}" in latex and r"\end{align}" in latex
    assert latex.count("&=") == 6 + 3 + 3  # upper triangle of M, then C and G


def test_derive_dynamics_structure():
    d = derive_dynamics(3)
    assert d.n == 3 and d.M.shape == (3, 3) and d.C.shape == (3, 1) and d.G.shape == (3, 1)
    assert d.parameters == (*d.L, *d.m, *d.I, *d.r, d.g)
    assert derive_dynamics(3) is d  # cached


# --- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda f: mass_matrix(f, [0.1, 0.2, 0.3]), r"`q` must have shape \(2,\), got \(3,\)"),
        (lambda f: mass_matrix(f, [[0.1, 0.2]]), r"`q` must have shape \(2,\), got \(1, 2\)"),
        (lambda f: mass_matrix(f, [0.1, np.nan]), r"`q` must be finite, got nan"),
        (lambda f: mass_matrix(f, ["a", 0.1]), r"`q` must be numeric, got \['a', 0\.1\]"),
        (lambda f: coriolis(f, [0.1, 0.2], [0.1]), r"`dq` must have shape \(2,\), got \(1,\)"),
        (lambda f: coriolis(f, [0.1, 0.2], [np.inf, 0.0]), r"`dq` must be finite, got inf"),
        (lambda f: gravity_vector(f, 0.1), r"`q` must have shape \(2,\), got \(\)"),
        (lambda f: nonlinear_terms(f, [0.1, 0.2], [0.1, 0.2, 0.3]), r"`dq` must have shape \(2,\), got \(3,\)"),
        (lambda f: inverse_dynamics(f, [0.1, 0.2], [0.0, 0.0], [1.0]), r"`ddq` must have shape \(2,\), got \(1,\)"),
        (
            lambda f: forward_dynamics(f, [0.1, 0.2], [0.0, 0.0], [1.0, 2.0, 3.0]),
            r"`tau` must have shape \(2,\), got \(3,\)",
        ),
        (lambda f: forward_dynamics(f, [0.1, 0.2], [0.0, 0.0], [np.nan, 0.0]), r"`tau` must be finite, got nan"),
        (lambda f: kinetic_energy(f, [0.1, 0.2], [0.0]), r"`dq` must have shape \(2,\), got \(1,\)"),
        (lambda f: potential_energy(f, [0.1]), r"`q` must have shape \(2,\), got \(1,\)"),
        (lambda f: mass_matrix_and_bias(f, [0.1, 0.2], [0.0]), r"`dq` must have shape \(2,\), got \(1,\)"),
    ],
)
def test_bad_states(call, match):
    with pytest.raises(SmarthandError, match=match):
        call(paper_thumb())


def test_derive_dynamics_needs_a_positive_integer():
    for n in (0, -1, 2.0, "2"):
        with pytest.raises(SmarthandError, match=rf"`n` must be a positive integer, got {n!r}"):
            derive_dynamics(n)


def test_format_equations_unknown_format():
    with pytest.raises(SmarthandError, match=r"`fmt` must be one of \['latex', 'text'\], got 'html'"):
        format_equations(2, fmt="html")


def test_at_most_five_links_are_derived(tmp_path):
    # 8 links took 32 s and 12 links grew to 23.6 GB: the derivation refuses more than MAX_LINKS before starting
    # (run under an address-space limit, so that a regression cannot take the machine down)
    from limited import refusals

    got = refusals(
        {"derive": "derive_dynamics(12)", "text": "format_equations(6)"},
        cwd=tmp_path,
        setup="from smarthand.dynamics.symbolic import derive_dynamics, format_equations",
        timeout=60,
    )
    assert got == {
        "derive": "`n` must be at most 5 links (the limit MAX_LINKS), got 12",
        "text": "`n` must be at most 5 links (the limit MAX_LINKS), got 6",
    }


def test_five_links_derive_in_seconds():
    # the largest finger allowed: measured 2.6 s for the derivation and its text on one core (8 links: 32 s)
    import time

    start = time.perf_counter()
    d = derive_dynamics(5)
    assert d.M.shape == (5, 5) and len(format_equations(5).splitlines()) > 20
    assert time.perf_counter() - start < 60
