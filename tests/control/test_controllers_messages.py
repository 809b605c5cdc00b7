"""Messages of the controller registry (`smarthand.control.make_controller`) matched word for word."""

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.control import make_controller
from smarthand.models import scenario_from_dict


def test_a_controller_for_an_unknown_finger_is_refused(paper):
    with pytest.raises(SmarthandError, match=r"`finger` must be one of \['index', 'thumb'\], got 'middle'"):
        make_controller("pid", paper, "middle")


def test_a_riccati_equation_that_cannot_be_integrated_names_the_finger():
    # a strongly negative (opted-in) Q: the Riccati solution escapes to -infinity before t0
    q = (-100.0 * np.eye(4)).tolist()
    scenario = scenario_from_dict(
        {"simulation": {"tf": 2.0}, "controllers": {"lqr": {"allow_indefinite_q": True, "thumb": {"Q": q}}}}
    )
    with pytest.raises(
        SmarthandError, match=r"the Riccati equation of finger 'thumb' could not be integrated: Required step size"
    ):
        make_controller("lqr", scenario, "thumb")
