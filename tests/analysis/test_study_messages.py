"""Messages of the paper's comparison (`smarthand.analysis.study`)."""

import pytest

from smarthand.analysis.study import SimulationFailedError, run_study
from smarthand.models import scenario_from_dict


def test_a_run_that_stops_early_fails_the_study():
    # a real failure of the adaptive route: half a second at t = 1e6 s with the tightest tolerances the scenario
    # admits needs steps below the spacing of the floating-point times there
    late = scenario_from_dict({"simulation": {"t0": 1e6 - 0.5, "tf": 1e6, "rtol": 1e-13, "atol": 1e-20}})
    with pytest.raises(
        SimulationFailedError,
        match=r"run pid/thumb stopped before tf: Required step size is less than spacing between numbers",
    ):
        run_study(late, controllers=["pid"], fingers=["thumb"], hybrid=False, engine="scipy")
