"""Free motion: MuJoCo driven by smarthand's controllers equals the compiled engine's zero-order-hold loop.

Oracle: `simulate_compiled(..., dt=h, sampling="zoh")`, the same digital loop (torque from the state at each step's
start, held over an RK4 step; the PID integral advanced by h times the sampled error) on smarthand's own dynamics.
MuJoCo's plant (`simulate_mujoco`: no joint limits, the coupling left to the motors, as the engine's plant) runs on
the MJCF of `smarthand.models.mjcf`. Over the paper's 20 s runs at h = 1 ms, with no object, every compiled
controller on both paper fingers and on the five-finger hand's middle finger must agree to 1e-6 rad in q (measured:
about 1e-14 rad, 2e-11 rad for the thumb's LQR, whose Python law interpolates the Riccati solution the engine
tabulates). ``pid_ga`` runs on gains from a small GA tuning (3 individuals, 2 generations, seed 0, on 1 s).
A run with the plant's step doubled (2 ms, the engine's 1 ms) must differ by more than 1e-6 rad: the check can
fail.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from smarthand._validation import SmarthandError
from smarthand.analysis.tuning import tune_scenario
from smarthand.control.controllers import compiled_controllers
from smarthand.models import load_scenario, scenario_from_dict
from smarthand.models.mjcf import MujocoSettings
from smarthand.simulation import simulate_compiled
from smarthand.simulation.contact import simulate_mujoco

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering: read when MuJoCo is first imported
pytest.importorskip("mujoco", reason="the contact plant needs MuJoCo: pip install 'smarthand[mujoco]'")

TOL = 1e-6  # rad, over 20 s
H = 1e-3  # s, MuJoCo's step and the engine's


def _tuned(preset: str, fingers):
    base = load_scenario(None, preset=preset)
    short = scenario_from_dict({"simulation": {"tf": 1.0}, "controllers": {"pid_ga": {"popsize": 3, "maxiter": 2}}})
    if preset != "paper":
        short = dataclasses.replace(base, tf=1.0, pid_ga=short.pid_ga)
    gains = tune_scenario(short, fingers).tuned_pid
    return dataclasses.replace(base, tuned_pid=gains)


@pytest.fixture(scope="module")
def paper():
    return _tuned("paper", ["thumb", "index"])


@pytest.fixture(scope="module")
def five():
    return _tuned("five-finger", ["middle"])


def _worst(scenario, finger, controller):
    mj = simulate_mujoco(scenario, finger, controller)
    engine = simulate_compiled(scenario, finger, controller, dt=H, sampling="zoh")
    assert np.array_equal(mj.t, engine.t)
    return float(np.abs(mj.q - engine.q).max()), mj


@pytest.mark.parametrize("controller", compiled_controllers())
@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_paper_fingers_equal_the_engine(paper, finger, controller):
    worst, run = _worst(paper, finger, controller)
    assert worst <= TOL, worst
    assert run.t[-1] == paper.tf and run.info["integrator"] == "RK4" and run.info["dt"] == H


@pytest.mark.parametrize("controller", compiled_controllers())
def test_five_finger_middle_equals_the_engine(five, controller):
    worst, _ = _worst(five, "middle", controller)
    assert worst <= TOL, worst


def test_a_different_step_is_detected(paper):
    mj = simulate_mujoco(paper, "index", "pid", settings=MujocoSettings(timestep=2e-3))
    engine = simulate_compiled(paper, "index", "pid", dt=H, sampling="zoh")
    assert np.abs(mj.q - engine.q).max() > TOL


def test_the_coupling_as_an_equality_holds_in_free_motion(paper):
    # the index's q3 = 0.7 q2 as MuJoCo's stiff equality: the motors' torques on joint 3 then fight it a little
    run = simulate_mujoco(paper, "index", "pid", coupling="equality")
    assert np.abs(run.q[:, 2] - 0.7 * run.q[:, 1]).max() <= 1e-3


def test_bad_output_sampling(paper):
    with pytest.raises(SmarthandError, match=r"`dt_out` must be a multiple of the step 0.001 s, got 0.0015"):
        simulate_mujoco(paper, "index", "pd", dt_out=0.0015)


def test_unknown_finger(paper):
    with pytest.raises(SmarthandError, match=r"`fingers` must be among \['thumb', 'index'\], got 'ring'"):
        simulate_mujoco(paper, "ring", "pd")
