"""Shared fixtures: the paper's scenario and cheap variants of it."""

from dataclasses import replace

import pytest

from smarthand.models import PIDGains, default_scenario, scenario_from_dict


@pytest.fixture(scope="session")
def paper():
    """The paper's scenario (Table 1)."""
    return default_scenario()


@pytest.fixture(scope="session")
def short_paper():
    """The paper's scenario over 0-4 s (enough for the initial transient), to keep tests quick.

    It carries fixed GA-PID gains (``tuned_pid``), so that every registered controller runs on it without a
    tuning (tuning itself is tested in tests/analysis/test_tuning.py).
    """
    sc = scenario_from_dict({"simulation": {"tf": 4.0}})
    return replace(sc, tuned_pid={"thumb": PIDGains(300.0, 20.0, 30.0), "index": PIDGains(250.0, 10.0, 25.0)})
