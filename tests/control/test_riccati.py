"""The differential Riccati equation against closed forms, the Hamiltonian solution and the ARE limit."""

import numpy as np
import pytest
from scipy.linalg import expm, solve_continuous_are

from smarthand import SmarthandError
from smarthand.control import definiteness, error_dynamics, solve_differential_riccati


def _paper_weights(paper, finger):
    w = paper.lqr[finger]
    return w.Q, w.R, w.F


def test_scalar_closed_form():
    # x' = u, cost q x^2 + r u^2, P(tf) = f:  -p' = q - p^2/r  =>
    # p(t) = s (f + s th) / (s + f th), s = sqrt(q r), th = tanh((tf - t) sqrt(q / r)).
    q, r, f, tf = 3.0, 0.5, 0.2, 2.0
    sol = solve_differential_riccati([[0.0]], [[1.0]], [[q]], [[r]], [[f]], 0.0, tf)
    t = np.linspace(0.0, tf, 41)
    s = np.sqrt(q * r)
    th = np.tanh((tf - t) * np.sqrt(q / r))
    exact = s * (f + s * th) / (s + f * th)
    np.testing.assert_allclose(sol.P_at(t)[:, 0, 0], exact, rtol=1e-10)  # dense output of DOP853 at rtol 1e-12
    np.testing.assert_allclose(sol.K_at(t)[:, 0, 0], exact / r, rtol=1e-10)


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_hamiltonian_solution(paper, finger):
    # Radon's lemma: with Phi = expm(H (t - tf)), P(t) = (Phi21 + Phi22 F)(Phi11 + Phi12 F)^-1,
    # H = [[A, -B R^-1 B'], [-Q, -A']]. Exact, but expm(H t) grows like exp(30 t) (the fast
    # closed-loop mode): over 0.5 s it stays well conditioned.
    Q, R, F = _paper_weights(paper, finger)
    n = R.shape[0]
    A, B = error_dynamics(n)
    tf = 0.5
    sol = solve_differential_riccati(A, B, Q, R, F, 0.0, tf)
    H = np.block([[A, -B @ np.linalg.solve(R, B.T)], [-Q, -A.T]])
    s = 2 * n
    for t in np.linspace(0.0, tf, 7):
        Phi = expm(H * (t - tf))
        P = (Phi[s:, :s] + Phi[s:, s:] @ F) @ np.linalg.inv(Phi[:s, :s] + Phi[:s, s:] @ F)
        np.testing.assert_allclose(sol.P_at(t), P, rtol=1e-8, atol=1e-9 * np.abs(P).max())


def test_long_horizon_tends_to_are(paper):
    # For a long horizon the gain at t0 is the algebraic Riccati gain (the issue asks 1e-8 relative).
    Q, R, F = _paper_weights(paper, "thumb")
    A, B = error_dynamics(2)
    sol = solve_differential_riccati(A, B, Q, R, F, 0.0, 100.0)
    P_are = solve_continuous_are(A, B, Q, R)
    K_are = np.linalg.solve(R, B.T @ P_are)
    K0 = sol.K_at(0.0)
    assert np.linalg.norm(K0 - K_are) / np.linalg.norm(K_are) < 1e-8


def test_paper_index_q_is_indefinite_and_reported(paper):
    Q, R, F = _paper_weights(paper, "index")
    assert definiteness(Q) == "indefinite"
    assert np.linalg.eigvalsh(Q)[0] == pytest.approx(-1.22608476, abs=1e-7)
    assert definiteness(paper.lqr["thumb"].Q) == "positive definite"
    assert definiteness(R) == "positive definite"
    assert definiteness(np.diag([1.0, 0.0])) == "positive semidefinite"
    A, B = error_dynamics(3)
    sol = solve_differential_riccati(A, B, Q, R, F, 0.0, 20.0)
    assert sol.success
    assert sol.max_asymmetry < 1e-9  # the DRE keeps P symmetric up to integration round-off
    assert not sol.positive_semidefinite  # an indefinite Q drives P(t) indefinite


def test_thumb_riccati_stays_positive_definite(paper):
    Q, R, F = _paper_weights(paper, "thumb")
    A, B = error_dynamics(2)
    sol = solve_differential_riccati(A, B, Q, R, F, 0.0, 20.0)
    assert sol.success and sol.positive_semidefinite and sol.min_eigenvalue > 0


def test_terminal_condition(paper):
    Q, R, F = _paper_weights(paper, "thumb")
    A, B = error_dynamics(2)
    sol = solve_differential_riccati(A, B, Q, R, F, 0.0, 20.0)
    np.testing.assert_array_equal(sol.P_at(20.0), F)
    assert sol.t[0] == 0.0 and sol.t[-1] == 20.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"R": [[-1.0]]}, r"`R` must be positive definite; its smallest eigenvalue is -1"),
        ({"Q": [[1.0, 2.0], [0.0, 1.0]]}, r"`Q` must have shape \(1, 1\)"),
        ({"tf": 0.0}, r"`tf` must be greater than `t0` = 0.0, got 0.0"),
        ({"F": [[np.nan]]}, r"`F` must be finite, got nan"),
    ],
)
def test_bad_input(kwargs, match):
    args = {"A": [[0.0]], "B": [[1.0]], "Q": [[1.0]], "R": [[1.0]], "F": [[0.0]], "t0": 0.0, "tf": 1.0} | kwargs
    with pytest.raises(SmarthandError, match=match):
        solve_differential_riccati(**args)


def test_asymmetric_weight_refused():
    with pytest.raises(SmarthandError, match=r"`Q` must be symmetric"):
        solve_differential_riccati(np.zeros((2, 2)), np.eye(2), [[1.0, 1.0], [0.0, 1.0]], np.eye(2), np.eye(2), 0, 1)
