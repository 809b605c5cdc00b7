"""Closed-loop runs against the exact linear error dynamics, and integrator convergence."""

import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from smarthand import SmarthandError
from smarthand.control import CONTROLLERS, error_dynamics, lqr_riccati, pid_error_response
from smarthand.models import ScenarioError, scenario_from_dict
from smarthand.simulation import check_reachability, scenario_reference, simulate_scenario

# With perfect feedback linearization the error obeys a linear ODE exactly; the
# simulator integrates the *nonlinear* plant with rtol 1e-10, atol 1e-12.
LINEAR_ORACLE_ATOL = 1e-8  # rad


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_pid_error_is_the_closed_form(short_paper, finger):
    res = simulate_scenario(short_paper, finger, "pid")
    p = short_paper.pid
    e_exact = pid_error_response(p.kp, p.ki, p.kd, res.e[0], res.de[0], res.t)
    np.testing.assert_allclose(res.e, e_exact, atol=LINEAR_ORACLE_ATOL)


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_lqr_error_is_the_linear_closed_loop(short_paper, finger):
    res = simulate_scenario(short_paper, finger, "lqr")
    ric = lqr_riccati(short_paper, finger)
    n = res.q.shape[1]
    A, B = error_dynamics(n)
    x0 = np.concatenate([res.e[0], res.de[0]])
    sol = solve_ivp(
        lambda t, x: (A - B @ ric.K_at(t)) @ x,
        (res.t[0], res.t[-1]),
        x0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        t_eval=res.t,
    )
    np.testing.assert_allclose(res.e, sol.y[:n].T, atol=LINEAR_ORACLE_ATOL)
    np.testing.assert_allclose(res.de, sol.y[n:].T, atol=1e3 * LINEAR_ORACLE_ATOL)


def test_integrator_convergence(paper):
    # Reported errors are right to 1e-6 rad: halving the tolerance exponent changes q by far less.
    runs = {}
    for rtol in (1e-8, 1e-10, 1e-12):
        sc = scenario_from_dict({"simulation": {"rtol": rtol, "atol": rtol * 1e-2}})
        runs[rtol] = simulate_scenario(sc, "thumb", "pid", reference=scenario_reference(paper, "thumb"))
    d_coarse = np.abs(runs[1e-8].q - runs[1e-12].q).max()
    d_default = np.abs(runs[1e-10].q - runs[1e-12].q).max()
    assert d_default < 1e-8  # the default tolerance is 100x inside the 1e-6 rad promise
    assert d_default < d_coarse  # and the error shrinks as the tolerance tightens


def test_paper_claims(paper):
    # PID overshoots (30 % from the closed form) and oscillates; the LQR does not.
    from smarthand.simulation.metrics import tracking_metrics

    for finger in ("thumb", "index"):
        pid = tracking_metrics(*_te(simulate_scenario(paper, finger, "pid")))
        lqr = tracking_metrics(*_te(simulate_scenario(paper, finger, "lqr")))
        assert min(pid.overshoot_pct) > 30.0
        assert max(lqr.overshoot_pct) < 0.1
        assert max(abs(v) for v in lqr.final_error_rad) < 1e-3


def _te(res):
    return res.t, res.e, res.tau


def test_result_shapes_and_sampling(short_paper):
    res = simulate_scenario(short_paper, "index", "lqr", dt_out=0.05)
    assert res.success
    np.testing.assert_allclose(np.diff(res.t), 0.05, rtol=1e-9)
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx(4.0)
    for arr in (res.q_des, res.q, res.dq, res.tau, res.e):
        assert arr.shape == (len(res.t), 3)
    np.testing.assert_array_equal(res.q[0], 0.0)  # zero initial joint angles (section 4)


def test_unknown_controller(paper):
    with pytest.raises(
        SmarthandError, match=re.escape(f"`controller` must be one of {sorted(CONTROLLERS)}, got 'mpc'")
    ):
        simulate_scenario(paper, "thumb", "mpc")


def test_unreachable_target_is_named():
    sc = scenario_from_dict({"fingers": {"index": {"trajectory": {"end": [0.2, 0.0]}}}})
    with pytest.raises(ScenarioError, match=r"fingers\.index\.trajectory\.end: target \[0\.2, 0\.0\] m is outside"):
        check_reachability(sc)


def test_path_leaving_workspace_is_named():
    # both ends reachable by the thumb, but the straight path between them crosses the unreachable notch
    sc = scenario_from_dict(
        {"fingers": {"thumb": {"trajectory": {"start": [0.0663, -0.0096], "end": [0.0303, 0.0734]}}}}
    )
    with pytest.raises(
        ScenarioError,
        match=r"^fingers\.thumb\.trajectory: the desired path leaves the joint-limited "
        r"workspace of finger 'thumb' at t = 4\.8 s",
    ):
        check_reachability(sc)
    with pytest.raises(ScenarioError, match=r"fingers\.thumb\.trajectory: the fingertip path of finger 'thumb' leaves"):
        scenario_reference(sc, "thumb")


def test_divergence_is_an_error_naming_time_and_quantity(short_paper):
    from smarthand.control import make_controller
    from smarthand.simulation import SimulationDivergedError, simulate

    # a runaway bound below the 0.044 N m the paper's PID commands at t = 0 trips at once
    ctrl = make_controller("pid", short_paper, "thumb")
    ref = scenario_reference(short_paper, "thumb")
    with pytest.raises(
        SimulationDivergedError, match=r"diverged at t = 0 s: tau_1 = [0-9.e+]+ N m is above 0\.001 N m"
    ):
        simulate(
            short_paper.fingers["thumb"].finger,
            ctrl,
            ref,
            t0=0.0,
            tf=1.0,
            q0=[0, 0],
            dq0=[0, 0],
            g=9.81,
            max_torque=1e-3,
        )


class _ZeroTorque:
    """A controller that applies no torque (the plant then swings freely)."""

    name = "zero"
    n_internal = 0

    def torque(self, t, q, dq, ref, z):
        return np.zeros_like(q)

    def internal_rate(self, t, q, dq, ref, z):
        return np.zeros(0)


@pytest.mark.parametrize("finger", ["thumb", "index"])
@pytest.mark.parametrize("g", [0.0, 9.81])
def test_simulator_conserves_energy_without_torque(paper, finger, g):
    # tau = 0: T + V is a constant of the motion; the simulator's default tolerances (rtol 1e-10,
    # atol 1e-12) keep its relative drift over 5 s of free swinging below 1e-8.
    from smarthand.dynamics import kinetic_energy, potential_energy
    from smarthand.simulation import simulate

    setup = paper.fingers[finger]
    f = setup.finger
    ref = scenario_reference(paper, finger)
    q0 = np.full(f.n_joints, 0.3)
    dq0 = np.linspace(1.0, -2.0, f.n_joints)
    res = simulate(f, _ZeroTorque(), ref, t0=0.0, tf=5.0, q0=q0, dq0=dq0, g=g, dt_out=0.05)
    energy = np.array([kinetic_energy(f, q, dq) + potential_energy(f, q, g=g) for q, dq in zip(res.q, res.dq)])
    scale = kinetic_energy(f, q0, dq0) + abs(potential_energy(f, q0, g=g))
    assert res.success
    assert np.max(np.abs(energy - energy[0])) / scale < 1e-8


# --- the SciPy route's work and memory are bounded (smarthand._limits) ----------------------------------------------


def test_a_disturbance_too_fast_for_the_adaptive_route_is_refused(short_paper):
    # 1000 Hz over 20 s ran for more than 300 s without progress; refused at once, naming the key and the limit
    import dataclasses

    from smarthand.models.conditions import Conditions, Disturbance

    fast = dataclasses.replace(
        short_paper, conditions=Conditions(disturbance=Disturbance(amplitude=1e-3, frequency=1000.0))
    )
    with pytest.raises(
        SmarthandError,
        match=r"^conditions\.disturbance\.frequency: 1000 Hz makes 4000 periods over the 4 s motion; the adaptive "
        r"SciPy route resolves at most 2000 \(the limit MAX_ADAPTIVE_DISTURBANCE_PERIODS; .*so at most 500 Hz: use "
        r"the compiled engine with a step of at most 0\.0001 s, or a lower frequency$",
    ):
        simulate_scenario(fast, "thumb", "pid")


def test_a_run_over_the_evaluation_budget_stops_and_says_so(short_paper, monkeypatch):
    from smarthand import _limits

    full = simulate_scenario(short_paper, "thumb", "pid")
    monkeypatch.setattr(_limits, "MAX_ADAPTIVE_EVALUATIONS", 1000)
    res = simulate_scenario(short_paper, "thumb", "pid")
    assert not res.success and 1000 < res.nfev < 1100 < full.nfev
    assert re.match(
        r"stopped at t = 0\.\d+ s after \d+ evaluations of the closed loop, more than the 1000 allowed \(the limit "
        r"MAX_ADAPTIVE_EVALUATIONS\)",
        res.message,
    )
    m = len(res.t)
    assert 0 < m < len(full.t) and res.q.shape == (m, 2)
    np.testing.assert_array_equal(res.q, full.q[:m])  # what was integrated is the full run's, sample for sample


def test_output_samples_over_the_memory_limit_are_refused(short_paper, monkeypatch):
    from smarthand import _limits

    monkeypatch.setattr(_limits, "MAX_RUN_BYTES", 10**6)  # 2900 samples of a two-joint finger (344 bytes each)
    with pytest.raises(
        SmarthandError,
        match=r"^`dt_out` = 0\.001 s gives 4002 output samples, which would need about .* GiB on the SciPy route, "
        r"more than the 0\.000931323 GiB allowed \(the limit MAX_RUN_BYTES\): at least 0\.00138 s$",
    ):
        simulate_scenario(short_paper, "thumb", "pid", dt_out=1e-3)
