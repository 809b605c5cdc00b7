"""The fast Riccati solver against a tight adaptive integration, the closed form, the ARE limit and the exact map."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm, solve_continuous_are

from smarthand import SmarthandError
from smarthand.control import error_dynamics, lqr_riccati
from smarthand.control.riccati_fast import solve_riccati_fast

P0_RTOL = 1e-9  # the accuracy target for P(t0), relative to max |P|
DENSE_RTOL = 1e-10  # dense output between nodes (requested tol 1e-11)


def tight_reference(A, B, Q, R, F, t0, tf):
    s = A.shape[0]
    S = B @ np.linalg.solve(R, B.T)

    def rhs(_t, y):
        P = y.reshape(s, s)
        PA = P @ A
        return (-(PA + PA.T) - Q + P @ S @ P).ravel()

    return solve_ivp(rhs, (tf, t0), F.ravel(), method="DOP853", rtol=1e-13, atol=1e-14, dense_output=True)


def rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_p_t0_matches_tight_solve_ivp(paper, finger):
    n = paper.fingers[finger].finger.n_joints
    w = paper.lqr[finger]
    A, B = error_dynamics(n)
    sol = solve_riccati_fast(A, B, w.Q, w.R, w.F, paper.t0, paper.tf)
    ref = tight_reference(A, B, w.Q, w.R, w.F, paper.t0, paper.tf)
    s = 2 * n
    assert sol.success, sol.message
    assert sol.t[0] == paper.t0 and sol.t[-1] == paper.tf
    assert rel(sol.P[0], ref.y[:, -1].reshape(s, s)) <= P0_RTOL
    np.testing.assert_allclose(sol.P[-1], w.F, rtol=0, atol=0)
    assert sol.max_asymmetry < 1e-12 * np.max(np.abs(sol.P))


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_dense_output_is_the_exact_one_step_map(paper, finger):
    # Oracle: from the next node, one exact step of the Hamiltonian flow to t (scipy expm).
    n = paper.fingers[finger].finger.n_joints
    w = paper.lqr[finger]
    A, B = error_dynamics(n)
    sol = solve_riccati_fast(A, B, w.Q, w.R, w.F, paper.t0, paper.tf)
    S = B @ np.linalg.solve(w.R, B.T)
    H = np.block([[A, -S], [-w.Q, -A.T]])
    s = 2 * n
    rng = np.random.default_rng(0)
    times = np.concatenate([rng.uniform(paper.tf - 0.2, paper.tf, 20), rng.uniform(paper.t0, paper.tf, 20)])
    P = sol.P_at(times)
    for t, Pt in zip(times, P):
        k = np.searchsorted(sol.t, t)
        Phi = expm(-H * (sol.t[k] - t))
        Pn = sol.P[k]
        exact = (Phi[s:, :s] + Phi[s:, s:] @ Pn) @ np.linalg.inv(Phi[:s, :s] + Phi[:s, s:] @ Pn)
        assert rel(Pt, exact) <= DENSE_RTOL
    np.testing.assert_allclose(sol.gain_schedule(np.sort(times)), sol.K_at(np.sort(times)), rtol=0, atol=1e-15)


def test_agrees_with_the_adaptive_route_over_the_horizon(paper):
    ric = lqr_riccati(paper, "index")  # DOP853, rtol 1e-12
    w = paper.lqr["index"]
    A, B = error_dynamics(3)
    fast = solve_riccati_fast(A, B, w.Q, w.R, w.F, paper.t0, paper.tf)
    # at the adaptive route's own steps (its dense output in between is good to ~1e-9 only)
    assert rel(fast.P_at(ric.t), ric.P) <= 1e-9
    assert rel(fast.K_at(ric.t), ric.K) <= 1e-9


def test_scalar_closed_form():
    # dP/dtau = q - P^2 / r from P(0) = f: P = a (f + a tanh(w tau)) / (a + f tanh(w tau)), a = sqrt(q r), w = sqrt(q/r)
    q, r, f, T = 4.0, 0.25, 3.0, 2.0
    sol = solve_riccati_fast([[0.0]], [[1.0]], [[q]], [[r]], [[f]], 0.0, T)
    a, w = np.sqrt(q * r), np.sqrt(q / r)
    t = np.linspace(0.0, T, 57)
    th = np.tanh(w * (T - t))
    exact = a * (f + a * th) / (a + f * th)
    np.testing.assert_allclose(sol.P_at(t)[:, 0, 0], exact, rtol=1e-11)


def test_long_horizon_reaches_the_algebraic_riccati_solution():
    A, B = error_dynamics(2)
    Q = np.diag([3.0, 2.0, 1.0, 0.5])
    R = np.diag([0.5, 2.0])
    sol = solve_riccati_fast(A, B, Q, R, np.zeros((4, 4)), 0.0, 60.0)
    assert rel(sol.P[0], solve_continuous_are(A, B, Q, R)) <= 1e-12
    assert sol.positive_semidefinite
    assert len(sol.t) < 2000  # the steps grow once the fast transient is over


def test_result_interface_matches_riccati_solution(paper):
    w = paper.lqr["thumb"]
    A, B = error_dynamics(2)
    sol = solve_riccati_fast(A, B, w.Q, w.R, w.F, paper.t0, paper.tf)
    assert sol.K.shape == (len(sol.t), 2, 4)
    assert sol.K_at(1.0).shape == (2, 4) and sol.P_at([[0.0, 1.0]]).shape == (1, 2, 4, 4)
    np.testing.assert_allclose(sol.K_at(sol.t[3]), sol.K[3], rtol=1e-14)
    assert isinstance(sol.positive_semidefinite, bool)


def test_input_errors_name_the_argument():
    A, B = error_dynamics(1)
    I2 = np.eye(2)
    with pytest.raises(SmarthandError, match="`R` must be positive definite"):
        solve_riccati_fast(A, B, I2, [[0.0]], I2, 0.0, 1.0)
    with pytest.raises(SmarthandError, match="`tf` must be greater than `t0`"):
        solve_riccati_fast(A, B, I2, [[1.0]], I2, 1.0, 1.0)
    with pytest.raises(SmarthandError, match="`Q` must be symmetric"):
        solve_riccati_fast(A, B, [[1.0, 1.0], [0.0, 1.0]], [[1.0]], I2, 0.0, 1.0)
    with pytest.raises(SmarthandError, match=r"`tol` must be a number in \[1e-14, 1e-3\]"):
        solve_riccati_fast(A, B, I2, [[1.0]], I2, 0.0, 1.0, tol=0.1)
    sol = solve_riccati_fast(A, B, I2, [[1.0]], I2, 0.0, 1.0)
    with pytest.raises(SmarthandError, match=r"`t` must lie in \[t0, tf\]"):
        sol.P_at(2.0)
    with pytest.raises(SmarthandError, match="`times` must be non-decreasing"):
        sol.gain_schedule([0.5, 0.1])


def test_compiled_solver_keeps_its_machine_code_in_the_one_cache_directory(tmp_path):
    # Every compiled artefact honours SMARTHAND_CACHE_DIR: the Riccati kernels and the shared Hermite
    # interpolant leave their Numba machine code there, and nothing beside the installed sources.
    import os
    import subprocess
    import sys
    from pathlib import Path

    import smarthand

    package = Path(smarthand.__file__).parent
    before = {p for p in package.rglob("*") if p.suffix in (".nbi", ".nbc")}
    code = (
        "import numpy as np\n"
        "from smarthand.control import error_dynamics, solve_riccati_fast\n"
        "A, B = error_dynamics(2)\n"
        "sol = solve_riccati_fast(A, B, np.eye(4), np.eye(2), np.eye(4), 0.0, 1.0)\n"
        "print(sol.success, sol.gain_schedule(np.linspace(0, 1, 5)).shape)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["SMARTHAND_CACHE_DIR"] = str(tmp_path)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "(5,", "2,", "4)"]
    cached = {p.name for p in (tmp_path / "__pycache__").iterdir()}
    assert any(n.startswith("smarthand_riccati_") and n.endswith(".nbi") for n in cached), cached
    assert any(n.startswith("smarthand_hermite_") and n.endswith(".nbi") for n in cached), cached
    after = {p for p in package.rglob("*") if p.suffix in (".nbi", ".nbc")}
    assert after == before, sorted(str(p) for p in after - before)
