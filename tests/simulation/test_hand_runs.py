"""Runs on the five-finger and anatomical hands: both routes, batches, every controller.

Oracles: the closed form of the PID's error dynamics (with exact feedback linearization they do not depend on
the finger: the same overshoot and settling on every joint, `pid_overshoot_pct`); the paper's planar fingers
(the five-finger hand's index is the paper's index, in space); the SciPy route (DOP853 at the scenario's
tolerances) for the compiled engine; single runs for batches.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smarthand.analysis.tuning import tune_scenario
from smarthand.control.controllers import CONTROLLERS, compiled_controllers
from smarthand.control.error_response import pid_overshoot_pct
from smarthand.models import default_scenario, load_scenario
from smarthand.models.conditions import ModelError
from smarthand.simulation import BatchRun, simulate_batch, simulate_compiled, simulate_scenario, tracking_metrics

HANDS = {"five-finger": 14, "anatomical": 20}


@pytest.fixture(scope="module", params=list(HANDS))
def hand(request):
    return request.param, load_scenario(None, preset=request.param)


def test_pid_overshoots_and_settles_alike_on_every_joint(hand):
    preset, sc = hand
    paper = tracking_metrics(*_tes(simulate_compiled(default_scenario(), "index", "pid")))
    closed_form = pid_overshoot_pct(sc.pid.kp, sc.pid.ki, sc.pid.kd)
    joints = 0
    for name in sc.fingers:
        m = tracking_metrics(*_tes(simulate_compiled(sc, name, "pid")))
        joints += len(m.overshoot_pct)
        # the closed form to 1e-3 % (the 10 ms output samples); the paper's index to 1e-9 %
        np.testing.assert_allclose(m.overshoot_pct, closed_form, atol=1e-3)
        np.testing.assert_allclose(m.overshoot_pct, paper.overshoot_pct[0], atol=1e-9)
        np.testing.assert_allclose(m.settling_time_s, paper.settling_time_s[0], atol=1e-9)
    assert joints == HANDS[preset]
    assert round(closed_form, 2) == 30.29 and round(paper.settling_time_s[0], 2) == 7.48


def _tes(res):
    return res.t, res.e, res.tau


@pytest.mark.parametrize("controller", ["pid", "lqr"])
def test_the_five_finger_index_is_the_papers_index(controller):
    hand, paper = load_scenario(None, preset="five-finger"), default_scenario()
    a, b = simulate_compiled(hand, "index", controller), simulate_compiled(paper, "index", controller)
    # the same chain, its plane in space: gravity (0, -g, -6e-16) from the mount's rotation, rounding elsewhere
    assert np.abs(a.q - b.q).max() < 1e-13 and np.abs(a.tau - b.tau).max() < 1e-12


def test_compiled_engine_equals_the_scipy_route_on_a_spatial_finger():
    # a 5 s motion (the SciPy route at rtol 1e-10 takes ~15 s per 20 s run of a four-joint chain)
    sc = dataclasses.replace(load_scenario(None, preset="anatomical"), tf=5.0)
    for controller in ("lqr", "pid_torque"):
        a = simulate_compiled(sc, "thumb", controller)
        b = simulate_scenario(sc, "thumb", controller)
        assert np.abs(a.q - b.q).max() < 1e-6, controller  # RK4 1 ms against DOP853 rtol 1e-10


def test_a_perturbed_spatial_plant_on_both_routes():
    sc = load_scenario(None, preset="five-finger")
    sc = dataclasses.replace(
        sc, conditions=dataclasses.replace(sc.conditions, model=ModelError(mass=0.2, inertia=-0.1, length=0.05))
    )
    a, b = simulate_compiled(sc, "ring", "lqr"), simulate_scenario(sc, "ring", "lqr")
    ideal = simulate_compiled(load_scenario(None, preset="five-finger"), "ring", "lqr")
    assert np.abs(a.q - b.q).max() < 1e-6
    assert np.abs(a.q - ideal.q).max() > 1e-4  # the model error acts


def test_every_compiled_controller_runs_on_every_finger_of_a_hand():
    sc = load_scenario(None, preset="five-finger")
    names = [c for c in compiled_controllers() if c != "pid_ga"]  # pid_ga: a GA tuning first, below
    runs = [BatchRun(sc, f, c) for f in sc.fingers for c in names]
    batch = simulate_batch(runs)
    assert all(batch.success), batch.messages
    for i in (0, len(runs) // 2, len(runs) - 1):  # a batch's run equals the single run
        single = tracking_metrics(*_tes(simulate_compiled(sc, runs[i].finger, runs[i].controller)))
        np.testing.assert_allclose(batch.metric("iae_rad_s").run(i), single.iae_rad_s, rtol=1e-12)
    assert set(compiled_controllers()) <= set(CONTROLLERS)


def test_the_ga_tuned_pid_on_a_spatial_finger():
    sc = load_scenario(None, preset="anatomical")
    sc = dataclasses.replace(sc, pid_ga=dataclasses.replace(sc.pid_ga, popsize=3, maxiter=2))
    sc = tune_scenario(sc, ["middle"])
    res = simulate_compiled(sc, "middle", "pid_ga")
    assert res.success and np.abs(res.e[-1]).max() < 1e-3
