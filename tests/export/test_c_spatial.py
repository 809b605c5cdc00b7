"""The spatial fingers of the five-finger and anatomical hands: symbolic RNEA, and their generated C.

Oracles: the package's compiled recursive algorithms (`spatial_mass_matrix_and_bias`, themselves verified
against Pinocchio in tests/dynamics), and the feedback-linearizing torque computed from them in NumPy.
Tolerances: ``M`` and ``b`` within 1e-12 of their largest entry; the C torque within 1e-12 of its largest.
"""

import numpy as np
import pytest

from smarthand.dynamics.spatial import spatial_mass_matrix_and_bias
from smarthand.export.c_build import build_shared_library, host_compiler, load_controller
from smarthand.export.c_code import C_CONTROLLERS, export_hand_c
from smarthand.export.gain_table import riccati_table
from smarthand.export.spatial_dynamics import spatial_dynamics_expressions
from smarthand.models import default_scenario
from smarthand.models.hand_presets import load_hand_preset

FINGERS = [(p, f) for p in ("five-finger", "anatomical") for f in load_hand_preset(p).hand.finger_names]


def _states(n, count, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.5, 1.5, (count, n)), rng.uniform(-3.0, 3.0, (count, n))


@pytest.mark.parametrize(("preset", "name"), FINGERS)
def test_the_symbolic_rnea_is_the_compiled_one(preset, name):
    import sympy as sp

    hp = load_hand_preset(preset)
    finger = hp.hand.finger(name)
    g = hp.hand.finger_gravity(name)
    ex = spatial_dynamics_expressions(finger, g=g)
    n = ex.n
    fn = sp.lambdify([*ex.c, *ex.s, *ex.dq], [*ex.M_upper, *ex.b], "math", cse=True)
    upper = [(i, j) for i in range(n) for j in range(i, n)]
    for q, dq in zip(*_states(n, 25, 7)):
        M, b = spatial_mass_matrix_and_bias(finger, q, dq, gravity=g)
        out = np.array(fn(*np.cos(q), *np.sin(q), *dq))
        got_M = np.zeros((n, n))
        for (i, j), v in zip(upper, out[: len(upper)]):
            got_M[i, j] = got_M[j, i] = v
        assert np.max(np.abs(got_M - M)) <= 1e-12 * np.max(np.abs(M))
        assert np.max(np.abs(out[len(upper) :] - b)) <= 1e-12 * np.max(np.abs(b))


def _python_torque(preset, name, controller, t, q, dq, qd, dqd, ddqd, z):
    """tau = M(q) (ddq_d - u) + b(q, dq) with the preset's gains, in NumPy."""
    hp = load_hand_preset(preset)
    finger, fp = hp.hand.finger(name), hp.finger(name)
    n = finger.n_joints
    e, de = qd - q, dqd - dq
    paper = default_scenario()
    if controller == "pid":
        u = -(fp.pid.kp * e + fp.pid.ki * z + fp.pid.kd * de)
    else:
        if controller == "pd":
            K = np.hstack([paper.pd.kp * np.eye(n), paper.pd.kd * np.eye(n)])
        elif controller == "lqr_inf":
            from scipy.linalg import solve_continuous_are

            from smarthand.control.linearization import error_dynamics

            A, B = error_dynamics(n)
            K = np.linalg.solve(np.array(fp.R), B.T @ solve_continuous_are(A, B, np.array(fp.Q), np.array(fp.R)))
        else:
            K = riccati_table(n, fp.Q, fp.R, fp.F, paper.t0, paper.tf).K_at(t)
        u = -K @ np.concatenate([e, de])
    M, b = spatial_mass_matrix_and_bias(finger, q, dq, gravity=hp.hand.finger_gravity(name))
    return M @ (ddqd - u) + b


@pytest.mark.skipif(host_compiler() is None, reason="no C compiler (cc or gcc) on the PATH")
@pytest.mark.parametrize("controller", C_CONTROLLERS)
@pytest.mark.parametrize(("preset", "name"), [("five-finger", "thumb"), ("five-finger", "little"),
                                              ("anatomical", "thumb"), ("anatomical", "index")])  # fmt: skip
def test_the_generated_c_is_the_feedback_linearized_torque_of_the_spatial_chain(tmp_path, preset, name, controller):
    ex = export_hand_c(preset, name, controller)
    c = load_controller(build_shared_library(ex, tmp_path), ex)
    n = ex.n
    rng = np.random.default_rng(3)
    qs, dqs = _states(n, 30, 11)
    for q, dq in zip(qs, dqs):
        t = float(rng.uniform(0.0, 20.0))
        qd, dqd, ddqd = rng.uniform(-1, 1, (3, n))
        z = rng.uniform(-0.1, 0.1, n) if controller == "pid" else np.zeros(n)
        if controller == "pid":
            c.z = z
        tau_c = c.step(t, 0.0, q, dq, qd, dqd, ddqd)
        tau_py = _python_torque(preset, name, controller, t, q, dq, qd, dqd, ddqd, z)
        assert np.max(np.abs(tau_c - tau_py)) <= 1e-12 * np.max(np.abs(tau_py))


def test_an_unknown_finger_of_a_hand_is_refused():
    from smarthand._validation import SmarthandError

    with pytest.raises(
        SmarthandError, match=r"^`finger` must be one of \['thumb', 'index', 'middle', 'ring', 'little'\]"
    ):
        export_hand_c("five-finger", "pinky", "pd")
