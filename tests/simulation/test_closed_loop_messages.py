"""Messages of `smarthand.simulation.closed_loop` (simulate, IK solvers and reachability of a scenario)."""

import math

import pytest

from smarthand import SmarthandError, paper_thumb
from smarthand.control import make_controller
from smarthand.models import ScenarioError, default_scenario, scenario_from_dict
from smarthand.simulation import check_reachability, scenario_ik_solver, scenario_reference, simulate

METHODS = r"\['analytic', 'anfis', 'ga', 'newton'\]"


@pytest.fixture(scope="module")
def thumb_run(paper):
    """What `simulate` needs for the paper's thumb under PID, over 1 s from rest."""
    controller = make_controller("pid", paper, "thumb")
    sim = dict(t0=0.0, tf=1.0, q0=[0, 0], dq0=[0, 0], g=9.81)
    return paper_thumb(), controller, scenario_reference(paper, "thumb"), sim


@pytest.mark.parametrize(("dt_out", "shown"), [(0.0, r"0\.0"), (math.nan, "nan")])
def test_simulate_refuses_a_bad_output_step(thumb_run, dt_out, shown):
    finger, controller, reference, sim = thumb_run
    with pytest.raises(
        SmarthandError, match=rf"`dt_out` must be > 0 and give at most 1e\+07 samples \[s\], got {shown}"
    ):
        simulate(finger, controller, reference, **sim, dt_out=dt_out)


def test_simulate_refuses_q0_of_the_wrong_shape(thumb_run):
    finger, controller, reference, sim = thumb_run
    with pytest.raises(SmarthandError, match=r"`q0` must have shape \(2,\), got \(3,\)"):
        simulate(finger, controller, reference, **{**sim, "q0": [0, 0, 0]})


def test_an_unknown_ik_method_passed_as_an_option_is_refused(paper):
    with pytest.raises(ScenarioError, match=rf"`method`: must be one of {METHODS}, got 'bogus'"):
        scenario_ik_solver(paper, "thumb", "bogus")


def test_an_unknown_ik_method_in_the_scenario_is_refused_naming_its_key():
    bogus = scenario_from_dict({"fingers": {"thumb": {"ik": "bogus"}}})
    with pytest.raises(ScenarioError, match=rf"fingers\.thumb\.ik: must be one of {METHODS}, got 'bogus'"):
        scenario_ik_solver(bogus, "thumb")
    with pytest.raises(ScenarioError, match=r"fingers\.thumb\.ik: must be one of \[.*\], got 'bogus'"):
        check_reachability(bogus)


def test_analytic_ik_for_the_index_finger_is_refused_by_the_reachability_check():
    analytic_index = scenario_from_dict({"fingers": {"index": {"ik": "analytic"}}})
    with pytest.raises(
        ScenarioError, match=r"fingers\.index\.ik: 'analytic' needs a two-link finger without coupling; use 'newton'"
    ):
        check_reachability(analytic_index)


def test_an_ik_solver_refused_for_a_finger_names_the_method():
    with pytest.raises(ScenarioError, match=r"ik\.analytic \(inverse kinematics of finger 'index'\): analytic inverse"):
        scenario_ik_solver(default_scenario(), "index", "analytic")
