"""Output directories written by the real commands, once per session: the paper's study and two small studies."""

from __future__ import annotations

import pytest

from browser import browser  # noqa: F401  (the shared fixture)
from smarthand.cli.main import main


@pytest.fixture(scope="session")
def paper_dir(tmp_path_factory):
    """What ``smarthand reproduce`` writes: the paper's study, in full (the size limit is about this one)."""
    out = tmp_path_factory.mktemp("reproduce") / "paper"
    assert main(["reproduce", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def sweep_dir(tmp_path_factory):
    """A 2 x 3 gain sweep of the PID on the thumb, over a 2 s motion."""
    out = tmp_path_factory.mktemp("sweep") / "sweep"
    args = ["study", "sweep", "--controller", "pid", "--x", "kp=10:1000:2", "--y", "kd=10,50,100"]
    assert main([*args, "--fingers", "thumb", "--duration", "2", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="session")
def robustness_dir(tmp_path_factory):
    """A Monte Carlo study of 2 plants, PID and LQR, over a 2 s motion."""
    out = tmp_path_factory.mktemp("robustness") / "robustness"
    args = ["study", "robustness", "--n", "2", "--controllers", "pid,lqr", "--duration", "2"]
    assert main([*args, "--out", str(out)]) == 0
    return out
