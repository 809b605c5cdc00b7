"""Tests of the linearized closed loops (`smarthand.control.stability`): poles, sampled maps, the slowest rate.

Oracles: the PID's characteristic polynomial s^3 + kd s^2 + kp s + ki; the infinite-horizon LQR's A - BK;
SciPy's zero-order-hold discretization (`scipy.signal.cont2discrete`) of the double integrator under a state
feedback; Jury's test for one joint under a PD (stable iff kd T < 2 and kp T < 2 kd).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.signal import cont2discrete

from smarthand.control import error_dynamics, lqr_infinite_gain
from smarthand.control.stability import linearized_loop
from smarthand.dynamics.numeric import mass_matrix
from smarthand.models import PIDGains


def _sorted(z):
    return np.sort_complex(np.round(np.asarray(z), 9))


def test_the_pid_poles_are_the_roots_of_its_characteristic_polynomial(paper):
    loop = linearized_loop("pid", paper, "index")
    g = paper.pid
    roots = np.roots([1.0, g.kd, g.kp, g.ki])
    assert loop.poles().shape == (1, 9)  # a constant gain: one time; three joints of [e, de, z]
    np.testing.assert_allclose(_sorted(loop.poles()[0]), _sorted(np.repeat(roots, 3)), rtol=1e-6)
    assert loop.fastest_pole() == pytest.approx(-99.0001, abs=1e-3)


def test_the_lqr_poles_are_those_of_a_minus_bk(paper):
    loop = linearized_loop("lqr_inf", paper, "thumb")
    A, B = error_dynamics(2)
    expected = np.linalg.eigvals(A - B @ lqr_infinite_gain(paper, "thumb"))
    np.testing.assert_allclose(_sorted(loop.poles()[0]), _sorted(expected), rtol=1e-9, atol=1e-9)
    schedule = linearized_loop("lqr", paper, "thumb", samples=11)
    assert schedule.K.shape == (11, 2, 4)  # the finite-horizon gain follows its schedule K(t)


@pytest.mark.parametrize("controller", ["pid", "lqr", "lqr_inf", "pd", "pid_torque"])
def test_the_pole_bound_bounds_every_pole(paper, controller):
    for finger in ("thumb", "index"):
        loop = linearized_loop(controller, paper, finger)
        fastest = np.abs(loop.poles()).max()
        norm = np.abs(loop.matrices()).sum(axis=2).max()  # the infinity norm of each matrix, the largest
        assert fastest <= loop.pole_bound() * (1 + 1e-12)
        assert loop.pole_bound() == pytest.approx(max(1.0, norm), rel=1e-12)


def test_a_torque_loop_acts_through_the_inertia(paper):
    loop = linearized_loop("pid_torque", paper, "thumb")
    setup = paper.fingers["thumb"]
    g = paper.pid_torque["thumb"]
    M = mass_matrix(setup.finger, np.asarray(setup.initial_q))
    np.testing.assert_allclose(loop.K[0], np.linalg.solve(M, np.hstack([np.diag(g.kp), np.diag(g.kd)])))
    np.testing.assert_allclose(loop.K_I, np.linalg.solve(M, np.diag(g.ki)))


def test_a_torque_loop_is_judged_where_it_is_slowest(paper):
    # the thumb starts stretched (q = 0), where its inertia is least: 2520 1/s there, 1160 1/s on its path
    setup = paper.fingers["thumb"]
    sc = dataclasses.replace(
        paper, pid_torque={**paper.pid_torque, "thumb": dataclasses.replace(paper.pid_torque["thumb"], kd=(0.01, 0.01))}
    )
    start, on_path = np.zeros(2), np.array([1.56, -1.04])
    fastest = [
        abs(linearized_loop("pid_torque", sc, "thumb", configurations=[q]).fastest_pole()) for q in (start, on_path)
    ]
    both = linearized_loop("pid_torque", sc, "thumb", configurations=[start, on_path])
    assert fastest[0] > fastest[1] and abs(both.fastest_pole()) == fastest[1]
    assert setup.initial_q == (0.0, 0.0)


@pytest.mark.parametrize("controller", ["pd", "lqr_inf"])
@pytest.mark.parametrize("period", [1e-3, 0.05, 0.3])
def test_the_sampled_map_is_the_zero_order_hold_of_the_double_integrator(paper, controller, period):
    loop = linearized_loop(controller, paper, "thumb")
    A, B = error_dynamics(2)
    Phi, Gamma, *_ = cont2discrete((A, B, np.eye(4), np.zeros((4, 2))), period, method="zoh")
    np.testing.assert_allclose(loop.sampled_maps(period)[0], Phi - Gamma @ loop.K[0], rtol=1e-12, atol=1e-15)


def test_the_integral_accumulates_the_held_sample(paper):
    # as the compiled engine integrates it: z_{k+1} = z_k + T e_k (the sampled error, held over the period)
    loop = linearized_loop("pid", paper, "thumb")
    T = 0.01
    x = np.array([0.1, -0.2, 0.3, 0.05, 0.02, -0.01])  # [e, de, z]
    e, de, z = x[:2], x[2:4], x[4:]
    u = -(paper.pid.kp * e + paper.pid.kd * de + paper.pid.ki * z)
    expected = np.concatenate([e + T * de + 0.5 * T * T * u, de + T * u, z + T * e])
    np.testing.assert_allclose(loop.sampled_maps(T)[0] @ x, expected, rtol=1e-13)


@pytest.mark.parametrize(("kp", "kd"), [(100.0, 20.0), (10.0, 11.0), (400.0, 5.0)])
def test_the_slowest_rate_of_a_pd_is_jurys(paper, kp, kd):
    sc = dataclasses.replace(paper, pd=PIDGains(kp, 0.0, kd))
    loop = linearized_loop("pd", sc, "index")
    longest = min(2.0 / kd, 2.0 * kd / kp)  # the period at which one of Jury's conditions fails
    assert loop.minimum_rate() == pytest.approx(1.0 / longest, rel=2e-3)
    assert not loop.sampling_unstable(0.99 * longest) and loop.sampling_unstable(1.01 * longest)


def test_the_paper_pid_needs_fifty_hertz(paper):
    loop = linearized_loop("pid", paper, "thumb")
    assert loop.minimum_rate() == pytest.approx(50.02, abs=0.05)  # kd T < 2, with kd = 100 1/s
    assert loop.sampling_unstable(1 / 0.01) and loop.sampled_radius(100.0).max() > 1e5
    assert not loop.sampling_unstable(1e-3)


def test_marginal_modes_of_the_law_are_not_the_samplings_doing(paper):
    # ki = 0: the integral is a pole at 0 in continuous time and an eigenvalue 1 when sampled
    sc = dataclasses.replace(paper, pid=PIDGains(100.0, 0.0, 20.0))
    loop = linearized_loop("pid", sc, "thumb")
    assert loop.not_stable().tolist() == [2]
    assert not loop.sampling_unstable(1e-3) and loop.sampling_unstable(0.2)
    # a P on the torque alone: an undamped oscillation, which sampling makes grow slowly, is the law's
    sc = dataclasses.replace(
        sc,
        pid_torque={
            **paper.pid_torque,
            "thumb": dataclasses.replace(paper.pid_torque["thumb"], ki=(0.0, 0.0), kd=(0.0, 0.0)),
        },
    )
    loop = linearized_loop("pid_torque", sc, "thumb")
    assert loop.not_stable().tolist() == [6] and not loop.sampling_unstable(1e-3)
    assert loop.minimum_rate() == 0.0


def test_a_controller_without_a_compiled_form_is_not_analysed(paper):
    from smarthand.control import CONTROLLERS, register_controller

    register_controller("python_only", build=CONTROLLERS["pd"].build, lower=None)
    try:
        assert linearized_loop("python_only", paper, "thumb") is None
    finally:
        CONTROLLERS.pop("python_only")
