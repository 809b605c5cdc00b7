"""The generated C, compiled for this machine and called through ctypes, against the Python controllers.

Oracles: the package's Python laws (`smarthand.control.make_controller`; for ``lqr`` the same law on the
gain table the C holds, the schedule the compiled engine runs), the package's own sampled-data closed loop
(`simulate_compiled(..., sampling="zoh")`), and closed forms (the PID's integral). Tolerances:

* torques at every sample of the paper's runs: ``|tau_C - tau_py|_inf <= 1e-12 |tau_py|_inf`` (float64);
* closed loops over the paper's 20 s at 1 kHz: ``|q_C - q_py| <= 1e-9 rad`` at every period;
* float32: the closed loop within `FLOAT32_Q_BOUND` rad of the float64 one, the torque within
  `FLOAT32_TAU_REL` relative, and the LQR's overshoot within 0.01 percentage point of float64's.
"""

import numpy as np
import pytest
from c_harness import DT, c_step, python_law, python_step, sampled_loop

from smarthand.simulation import scenario_reference, simulate_compiled
from smarthand.simulation.metrics import tracking_metrics

FINGERS = ("thumb", "index")
CONTROLLERS = ("pid", "lqr", "lqr_inf", "pd")
#: float32's closed loop measured at most 5.6e-6 rad from float64's (index, lqr and lqr_inf); the bound
#: leaves a factor of about 3.
FLOAT32_Q_BOUND = 2e-5
#: float32's torque measured at most 1e-6 of float64's largest (relative, per sample); the bound leaves 10x.
FLOAT32_TAU_REL = 1e-5

_LOOPS: dict = {}


def _paper_samples(paper, finger, controller):
    """The paper's run (compiled engine) at its 2001 output samples: t, q, dq, q_des, dq_des, ddq_des, z."""
    run = simulate_compiled(paper, finger, controller)
    qd, dqd, ddqd = scenario_reference(paper, finger)(run.t)
    # the PID's integral at each sample: the trapezoid of the sampled error (a state the law may meet)
    e = run.e
    z = np.concatenate([np.zeros((1, e.shape[1])), np.cumsum(0.5 * (e[1:] + e[:-1]) * np.diff(run.t)[:, None], 0)])
    return run.t, run.q, run.dq, qd, dqd, ddqd, z


def _loop(built, paper, finger, controller, route, precision="float64"):
    key = (finger, controller, route, precision)
    if key not in _LOOPS:
        if route == "c":
            step = c_step(built.get(finger, controller, precision), DT)
        else:
            step = python_step(python_law(paper, finger, controller), DT)
        _LOOPS[key] = sampled_loop(paper, finger, step)
    return _LOOPS[key]


@pytest.mark.parametrize("finger", FINGERS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_torques_equal_the_python_controllers_at_every_sample_of_the_papers_runs(built, paper, finger, controller):
    c = built.get(finger, controller)
    law = python_law(paper, finger, controller)
    t, q, dq, qd, dqd, ddqd, z = _paper_samples(paper, finger, controller)
    worst = 0.0
    for k in range(len(t)):
        zk = z[k] if law.n_internal else np.zeros(0)
        if law.n_internal:
            c.z = zk
        tau_c = c.step(t[k], 0.0, q[k], dq[k], qd[k], dqd[k], ddqd[k])
        tau_py = law.torque(t[k], q[k], dq[k], (qd[k], dqd[k], ddqd[k]), zk)
        rel = np.max(np.abs(tau_c - tau_py)) / np.max(np.abs(tau_py))
        worst = max(worst, rel)
    assert len(t) == 2001 and worst <= 1e-12, f"largest relative torque difference {worst:.3g}"


def test_the_pid_integral_in_the_state_advances_by_the_error_times_the_period(built):
    # closed form: after k steps at constant error e, z = k e dt; the torque uses z before the step adds to it
    c = built.get("index", "pid")
    c.init()
    q, q_des = np.array([0.1, 0.2, 0.3]), np.array([0.15, 0.1, 0.3])
    zero = np.zeros(3)
    taus = [c.step(0.01 * k, 2e-3, q, zero, q_des, zero, zero) for k in range(5)]
    np.testing.assert_allclose(c.z, 5 * (q_des - q) * 2e-3, rtol=1e-14, atol=0)
    assert np.all(taus[0] != taus[1])  # the integral acts from the second step on
    c.init()
    assert np.all(c.z == 0.0)


@pytest.mark.parametrize("finger", FINGERS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_closed_loop_with_the_c_controller_equals_the_one_with_the_python_controller(
    built, paper, finger, controller
):
    run_c = _loop(built, paper, finger, controller, "c")
    run_py = _loop(built, paper, finger, controller, "py")
    assert run_c.q.shape == (20001, paper.fingers[finger].finger.n_joints)
    assert np.max(np.abs(run_c.q - run_py.q)) <= 1e-9
    # and the package's own sampled-data loop (compiled engine, zoh at 1 ms) at its output samples
    engine = simulate_compiled(paper, finger, controller, sampling="zoh", dt=DT)
    np.testing.assert_allclose(engine.t, run_c.t[::10], rtol=0, atol=1e-9)
    assert np.max(np.abs(engine.q - run_c.q[::10])) <= 1e-9


@pytest.mark.parametrize("finger", FINGERS)
def test_a_thinned_gain_table_is_the_python_law_on_the_same_nodes(built, paper, finger):
    c = built.get(finger, "lqr", gain_tol=1e-6)
    law = python_law(paper, finger, "lqr", gain_tol=1e-6)
    t, q, dq, qd, dqd, ddqd, _ = _paper_samples(paper, finger, "lqr")
    for k in range(0, len(t), 7):
        tau_c = c.step(t[k], 0.0, q[k], dq[k], qd[k], dqd[k], ddqd[k])
        tau_py = law.torque(t[k], q[k], dq[k], (qd[k], dqd[k], ddqd[k]), np.zeros(0))
        assert np.max(np.abs(tau_c - tau_py)) <= 1e-12 * np.max(np.abs(tau_py))
    assert c.export.table_nodes < 30  # from 224 (thumb) and 246 (index) nodes


@pytest.mark.parametrize("finger", FINGERS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_float32_stays_within_its_measured_bound_and_the_lqr_still_does_not_overshoot(built, paper, finger, controller):
    run64 = _loop(built, paper, finger, controller, "c")
    run32 = _loop(built, paper, finger, controller, "c", "float32")
    dq_max = float(np.max(np.abs(run32.q - run64.q)))
    assert dq_max <= FLOAT32_Q_BOUND, f"float32 closed loop {dq_max:.3g} rad from float64"
    m32 = tracking_metrics(run32.t, run32.e, run32.tau)
    m64 = tracking_metrics(run64.t, run64.e, run64.tau)
    np.testing.assert_allclose(m32.overshoot_pct, m64.overshoot_pct, rtol=0, atol=0.01)
    if controller == "lqr":
        # the paper's behaviour: no overshoot on the thumb; the index's coupled, indefinite-Q LQR peaks at
        # most 0.14 % beyond (PID: 30 %)
        assert max(m32.overshoot_pct) <= (0.0 if finger == "thumb" else 0.14)
    # the torque, sample by sample, at the float64 loop's states
    c32 = built.get(finger, controller, "float32")
    c64 = built.get(finger, controller)
    c32.init()
    c64.init()
    qd, dqd, ddqd = scenario_reference(paper, finger)(run64.t)
    dq64 = np.gradient(run64.q, run64.t, axis=0)  # any rates will do: both see the same
    worst = 0.0
    for k in range(0, len(run64.t), 50):
        a = c64.step(run64.t[k], DT, run64.q[k], dq64[k], qd[k], dqd[k], ddqd[k])
        b = c32.step(run64.t[k], DT, run64.q[k], dq64[k], qd[k], dqd[k], ddqd[k])
        worst = max(worst, float(np.max(np.abs(a - b)) / np.max(np.abs(a))))
    assert worst <= FLOAT32_TAU_REL, f"float32 torque {worst:.3g} relative from float64"
