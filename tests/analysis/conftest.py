"""Shared fixtures of the studies' tests: a short paper scenario and one small Monte Carlo study on it."""

import pytest

from smarthand.analysis.robustness import robustness_study
from smarthand.models import scenario_from_dict


@pytest.fixture(scope="session")
def short():
    """The paper's scenario over a 2 s motion."""
    return scenario_from_dict({"simulation": {"tf": 2.0}})


@pytest.fixture(scope="session")
def study(short):
    """4 plants x 2 controllers x 2 fingers x 2 durations, in chunks of 5 runs."""
    return robustness_study(short, n=4, controllers=["pid", "lqr_inf"], durations=[2.0, 0.5], seed=11, chunk_size=5)
