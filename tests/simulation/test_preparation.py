"""Whole-scenario validation (`smarthand.simulation.preparation`): absurd values refused by key, silently; and
what a compiled run is refused for before it is prepared (`closed_loop_errors`, `check_compiled_run`).

Oracles for the latter: the engine itself with the check bypassed (just below the slowest rate found it
diverges, just above it tracks; a 1000 Hz disturbance at a 1 ms step vanishes), RK4's stability function, and
the memory estimate's own arithmetic.
"""

import dataclasses
import warnings

import numpy as np
import pytest

from smarthand.models import ScenarioError, scenario_from_dict
from smarthand.models.conditions import Conditions, Disturbance, Sampling
from smarthand.simulation import check_reachability, reachability_errors, simulate_compiled
from smarthand.simulation.preparation import (
    RK4_DISK_RADIUS,
    RK4_REAL_LIMIT,
    _rk4_growth,
    closed_loop_errors,
    run_bytes,
)
from smarthand.simulation.result import SimulationDivergedError


@pytest.mark.parametrize(
    ("fingers", "key"),
    [
        ({"thumb": {"trajectory": {"end": [1e300, 0.06]}}}, "fingers.thumb.trajectory.end"),
        ({"index": {"base": [-1e300, 0.0]}}, "fingers.index.trajectory.start"),
    ],
)
def test_a_target_at_1e300_m_is_unreachable_without_an_overflow_warning(fingers, key):
    scenario = scenario_from_dict({"fingers": fingers})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a NumPy overflow warning would fail here
        errors = reachability_errors(scenario.fingers, scenario.t0, scenario.tf, scenario.hybrid_ik, samples=21)
        with pytest.raises(ScenarioError) as raised:
            check_reachability(scenario, samples=21)
    assert any(e.startswith(f"{key}: target") and "outside the joint-limited workspace" in e for e in errors)
    assert raised.value.errors == errors


# --- what a compiled run is refused for before it is prepared (issue 11) ---------------------------------------------


@pytest.fixture(scope="module")
def short():
    return scenario_from_dict({"simulation": {"tf": 2.0}})


def _unchecked(monkeypatch):
    import smarthand.simulation.compiled.single as single

    monkeypatch.setattr(single, "check_compiled_run", lambda *args, **kw: None)


def test_a_control_rate_too_slow_for_the_fastest_pole_is_refused(short):
    # rate = 0.01 Hz ran and reported q1 = 2e4 rad
    cond = Conditions(control=Sampling(rate=0.01))
    with pytest.raises(ScenarioError) as info:
        simulate_compiled(short, "thumb", "pid", conditions=cond)
    assert info.value.errors == [
        "conditions.control.rate: 0.01 Hz is too slow for controller 'pid' on finger 'thumb': its fastest "
        "closed-loop pole is -99 1/s, and measured and held every 100 s the linearized error (a double integrator "
        "under this gain) grows where the continuous loop decays (spectral radius 5.099e+05); it needs at least "
        "50.02 Hz"
    ]
    assert simulate_compiled(short, "thumb", "pid", conditions=Conditions(control=Sampling(rate=60.0))).success


def test_the_slowest_rate_is_the_engines(short, monkeypatch):
    # with the check bypassed, the engine itself diverges just below the 50.02 Hz found and tracks just above it
    _unchecked(monkeypatch)
    with pytest.raises(SimulationDivergedError):
        simulate_compiled(short, "thumb", "pid", conditions=Conditions(control=Sampling(rate=48.0)))
    res = simulate_compiled(short, "thumb", "pid", conditions=Conditions(control=Sampling(rate=52.0)))
    assert np.abs(res.e[-1]).max() < 0.5


def test_zero_order_hold_every_step_is_checked_as_a_rate(short):
    with pytest.raises(
        ScenarioError, match=r"^`dt` \(sampling 'zoh'\): 0\.05 s is too slow .* step of at most 0\.02 s"
    ):
        simulate_compiled(short, "thumb", "pid", sampling="zoh", dt=0.05, dt_out=0.1)


def test_an_rk4_step_too_long_for_the_fastest_pole_is_refused(short, monkeypatch):
    # kp = 1e9 through feedback linearization: poles -50 +- 31623j 1/s, far beyond RK4's reach at 1 ms
    stiff = dataclasses.replace(short, pid=dataclasses.replace(short.pid, kp=1e9))
    assert closed_loop_errors(stiff, "thumb", "pid", conditions=Conditions(), step=1e-3) == [
        "`dt`: the RK4 step 0.001 s is too long for controller 'pid' on finger 'thumb': its fastest closed-loop pole "
        "is -50+3.162e+04j 1/s, and RK4 makes a decaying mode grow where |R(h lambda)| > 1 (h |lambda| > 2.785 on "
        "the real axis; here |R| = 4.149e+04); use a step of at most 8.95e-05 s"
    ]
    # the torque PID acts through M(q)^-1: judged where its loop is slowest along the motion (-379 1/s)
    assert closed_loop_errors(short, "index", "pid_torque", conditions=Conditions(), step=0.01) == [
        "`dt`: the RK4 step 0.01 s is too long for controller 'pid_torque' on finger 'index': its fastest "
        "closed-loop pole is -379.3 1/s, and RK4 makes a decaying mode grow where |R(h lambda)| > 1 (h |lambda| > "
        "2.785 on the real axis; here |R| = 3.928); use a step of at most 0.00734 s"
    ]
    assert closed_loop_errors(short, "index", "pid_torque", conditions=Conditions(), step=0.007) == []
    _unchecked(monkeypatch)
    with pytest.raises(SimulationDivergedError):  # the engine, unchecked, at that step
        simulate_compiled(short, "index", "pid_torque", dt=0.01)


def test_the_rk4_stability_limit():
    assert _rk4_growth(np.array(-RK4_REAL_LIMIT)) == pytest.approx(1.0, abs=1e-12)
    assert _rk4_growth(np.array(-2.7)) < 1 < _rk4_growth(np.array(-2.9))
    assert _rk4_growth(np.array(2.8j)) < 1 < _rk4_growth(np.array(2.9j))  # |R(iy)| <= 1 up to y = 2 sqrt(2)
    # the half-disk the step check accepts without eigenvalues: |R| <= 1 on a fine polar grid of it, and not
    # on the half-disk of radius 2.62 (the region's boundary is nearest the origin at 2.6157)
    r, theta = np.meshgrid(np.linspace(0.0, 1.0, 801), np.linspace(0.5 * np.pi, 1.5 * np.pi, 801))
    z = r * np.exp(1j * theta)
    assert _rk4_growth(RK4_DISK_RADIUS * z).max() <= 1.0 + 1e-15
    assert _rk4_growth(2.62 * z).max() > 1.0


def test_a_delay_not_shorter_than_the_motion_is_refused(short):
    cond = Conditions(control=Sampling(rate=1000.0, delay=2.0))
    with pytest.raises(
        ScenarioError, match=r"^conditions\.control\.delay: must be shorter than the motion, tf - t0 = 2 s"
    ):
        simulate_compiled(short, "thumb", "pd", conditions=cond)


def test_a_disturbance_the_step_does_not_resolve_is_refused(short, monkeypatch):
    fast = Conditions(disturbance=Disturbance(amplitude=1e-3, frequency=1000.0))
    with pytest.raises(ScenarioError) as info:
        simulate_compiled(short, "thumb", "pid", conditions=fast)
    assert info.value.errors == [
        "conditions.disturbance.frequency: 1000 Hz is not resolved by the RK4 step 0.001 s (`dt`): a period needs "
        "at least 10 steps (the limit MIN_STEPS_PER_DISTURBANCE_PERIOD), so at most 100 Hz at this step; use a "
        "step of at most 0.0001 s or a lower frequency"
    ]
    assert simulate_compiled(short, "thumb", "pid", conditions=fast, dt=1e-4).success
    slow = Conditions(disturbance=Disturbance(amplitude=1e-3, frequency=100.0))
    assert simulate_compiled(short, "thumb", "pid", conditions=slow).success
    # why: unchecked, RK4 at 1 ms samples the 1000 Hz sine at whole periods and the disturbance vanishes
    _unchecked(monkeypatch)
    aliased = simulate_compiled(short, "thumb", "pid", conditions=fast)
    np.testing.assert_allclose(aliased.q, simulate_compiled(short, "thumb", "pid").q, atol=1e-10)


def test_a_run_over_the_memory_limit_is_refused_before_anything_is_allocated(short, monkeypatch):
    from smarthand import _limits

    need = run_bytes(3, stages=2 * 2000 + 1, samples=201)
    assert need == 8 * (4001 * 2 + 201 * 14)  # the grid's times and the output samples: no table of the stages
    monkeypatch.setattr(_limits, "MAX_RUN_BYTES", need - 1)
    with pytest.raises(ScenarioError, match=r"^`dt`: 2000 RK4 steps of 0\.001 s for the 3 joints of finger 'index' "):
        simulate_compiled(short, "index", "lqr")
    assert simulate_compiled(short, "index", "lqr", dt=2e-3).success  # half the stages: within the limit


def test_the_paper_and_realistic_runs_pass_every_check(paper):
    realistic = dataclasses.replace(paper, conditions=Conditions(control=Sampling(rate=1000.0, delay=1e-3)))
    for sc in (paper, realistic):
        for controller in ("pid", "lqr", "lqr_inf", "pd", "pid_torque"):
            for finger in ("thumb", "index"):
                assert closed_loop_errors(sc, finger, controller, conditions=sc.conditions, step=1e-3) == []
