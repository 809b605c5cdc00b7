"""Gain sweeps: their costs against the closed-form integral of the squared error, and the grid's best point."""

import numpy as np
import pytest

from oracles import pid_ise
from smarthand import SmarthandError
from smarthand.analysis.sweep import SweepResult, best_points, gain_sweep
from smarthand.analysis.tables import Table
from smarthand.simulation import scenario_reference


def test_sweep_costs_are_the_closed_form_integrals(short):
    kp = np.array([30.0, 100.0, 300.0])
    kd = np.array([10.0, 30.0])
    res = gain_sweep(short, "pid", ("kp", kp), ("kd", kd), fingers=["thumb"])
    e0 = scenario_reference(short, "thumb")(np.array([0.0]))[0][0]
    assert res.cost["thumb"].shape == (2, 3)
    for iy, d in enumerate(kd):
        for ix, p in enumerate(kp):
            assert res.cost["thumb"][iy, ix] == pytest.approx(pid_ise((p, short.pid.ki, d), e0, 2.0), rel=3e-3)
    assert len(res.table) == 6 * 2 and set(res.table["kp"]) == set(kp)
    # the best point is the grid's least cost
    best = best_points(res)
    c = res.cost["thumb"]
    iy, ix = np.unravel_index(np.argmin(c), c.shape)
    assert list(best["finger"]) == ["thumb"] and best["ise_rad2_s"][0] == c.min()
    assert best["kp"][0] == kp[ix] and best["kd"][0] == kd[iy] and best["failed_points"][0] == 0


def test_sweep_of_lqr_weights_and_bad_parameters(short):
    res = gain_sweep(short, "lqr_inf", ("q_scale", [0.5, 2.0]), ("r_scale", [1.0, 0.1]), fingers=["index"])
    c = res.cost["index"]
    assert np.all(np.isfinite(c)) and c[1, 1] < c[0, 0]  # more weight on the error (or cheaper torque): less error
    with pytest.raises(SmarthandError, match=r"`x` parameter of 'pid' must be one of \['kp', 'ki', 'kd'\], got 'q'"):
        gain_sweep(short, "pid", ("q", [1.0]), ("kd", [1.0]))
    with pytest.raises(SmarthandError, match="`y` values must be a list of positive numbers"):
        gain_sweep(short, "pid", ("kp", [1.0]), ("kd", [-1.0]))
    with pytest.raises(SmarthandError, match="`x` and `y` must be two different parameters"):
        gain_sweep(short, "pid", ("kp", [1.0]), ("kp", [2.0]))
    with pytest.raises(SmarthandError, match=r"`controller` of a sweep must be one of \['lqr', 'lqr_inf', 'pd'"):
        gain_sweep(short, "pid_ga", ("kp", [1.0]), ("kd", [2.0]))
    with pytest.raises(SmarthandError, match=r"`fingers` must be a non-empty list of \['index', 'thumb'\]"):
        gain_sweep(short, "pid", ("kp", [1.0]), ("kd", [2.0]), fingers=["pinky"])


def test_best_points_count_failures_and_give_nan_where_every_point_failed():
    nan = np.nan
    res = SweepResult(
        table=Table({}),
        x=("kp", np.array([1.0, 2.0, 3.0])),
        y=("kd", np.array([10.0, 20.0])),
        cost={"thumb": np.array([[5.0, nan, 4.0], [nan, 3.0, 6.0]]), "index": np.full((2, 3), nan)},
        controller="pid",
        elapsed_s=0.0,
    )
    best = best_points(res)
    assert list(best.columns) == ["finger", "kp", "kd", "ise_rad2_s", "failed_points"]
    assert list(best["finger"]) == ["thumb", "index"] and list(best["failed_points"]) == [2, 6]
    assert (best["kp"][0], best["kd"][0], best["ise_rad2_s"][0]) == (2.0, 20.0, 3.0)
    assert np.isnan([best["kp"][1], best["kd"][1], best["ise_rad2_s"][1]]).all()


def test_a_sweep_too_large_is_refused(tmp_path):
    # under an address-space limit: if the checks regressed, a million scenarios would be built
    from limited import refusals

    setup = (
        "import numpy as np\n"
        "from smarthand.models import scenario_from_dict\n"
        "from smarthand.analysis.sweep import gain_sweep\n"
        "short = scenario_from_dict({'simulation': {'tf': 2.0}})"
    )
    got = refusals(
        {
            "axis": "gain_sweep(short, 'pid', ('kp', np.ones(1001)), ('kd', [1.0]))",
            "grid": "gain_sweep(short, 'pid', ('kp', np.arange(1.0, 1001.0)), ('kd', np.arange(1.0, 1001.0)))",
        },
        cwd=tmp_path,
        setup=setup,
    )
    assert got["axis"] == "`x` must hold at most 1000 values (the limit MAX_AXIS_POINTS), got 1001"
    assert got["grid"] == (
        "`x` x `y` = 1000 x 1000 points x 2 fingers gives 2000000 runs, more than the 1000000 allowed (the limit "
        "MAX_RUNS)"
    )


def test_points_the_control_rate_cannot_follow_fail_with_their_reason(short):
    from dataclasses import replace

    from smarthand.analysis.robustness import failure_reasons

    sampled = replace(
        short, conditions=replace(short.conditions, control=replace(short.conditions.control, rate=100.0))
    )
    # kd T < 2 at 100 Hz: kd = 300 cannot be followed, kd = 30 can
    res = gain_sweep(sampled, "pid", ("kp", [100.0]), ("kd", [30.0, 300.0]), fingers=["thumb"])
    ok, refused = res.table["joint"] == 1, None
    assert list(res.table["success"][ok]) == [True, False]
    refused = str(res.table["message"][ok][1])
    assert refused.startswith("conditions.control.rate: 100 Hz is too slow for controller 'pid' on finger 'thumb'")
    assert np.isfinite(res.cost["thumb"][0, 0]) and np.isnan(res.cost["thumb"][1, 0])
    assert best_points(res)["failed_points"][0] == 1
    ((label, _, count, example),) = failure_reasons(res.table)
    assert (label, count, example) == ("thumb", 1, refused)
    every = gain_sweep(sampled, "pid", ("kp", [100.0]), ("kd", [300.0, 400.0]), fingers=["thumb"])  # none is run
    assert not every.table["success"].any() and np.isnan(every.cost["thumb"]).all()


def test_a_condition_that_fails_every_point_refuses_the_sweep(short):
    from dataclasses import replace

    from smarthand.models import ScenarioError
    from smarthand.models.conditions import Disturbance

    fast = replace(
        short, conditions=replace(short.conditions, disturbance=Disturbance(amplitude=1e-3, frequency=500.0))
    )
    with pytest.raises(ScenarioError, match=r"^conditions\.disturbance\.frequency: 500 Hz is not resolved"):
        gain_sweep(fast, "pid", ("kp", [100.0]), ("kd", [30.0]))
