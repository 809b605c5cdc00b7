"""Shared fixtures: the paper's scenario and cheap variants of it."""

import pytest

from smarthand.models import default_scenario, scenario_from_dict


@pytest.fixture(scope="session")
def paper():
    """The paper's scenario (Table 1)."""
    return default_scenario()


@pytest.fixture(scope="session")
def short_paper():
    """The paper's scenario over 0-4 s (enough for the initial transient), to keep tests quick."""
    return scenario_from_dict({"simulation": {"tf": 4.0}})
