"""docs/architecture.md's plug-in examples run as written: a new controller works on both routes, a finger validates."""

import re
from pathlib import Path

import numpy as np

from smarthand.control import CONTROLLERS

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(encoding="utf-8"), re.S)


def test_the_controller_example_registers_a_controller_that_runs_on_both_routes(short_paper):
    from smarthand.simulation import simulate_compiled, simulate_scenario

    (block,) = [b for b in _blocks() if "register_controller(" in b]
    try:
        exec(compile(block, str(DOC), "exec"), {})
        assert "pd2" in CONTROLLERS
        a = simulate_compiled(short_paper, "thumb", "pd2")
        b = simulate_scenario(short_paper, "thumb", "pd2")
        np.testing.assert_allclose(a.q, b.q, atol=1e-6)  # RK4 at 1 ms against DOP853: the engine's promise
        pd = simulate_compiled(short_paper, "thumb", "pd")
        assert not np.allclose(a.q, pd.q)  # it is a controller of its own, with twice the gains
    finally:
        CONTROLLERS.pop("pd2", None)


def test_the_finger_example_builds_a_valid_finger():
    (block,) = [b for b in _blocks() if "Finger(" in b]
    namespace: dict = {}
    exec(compile(block, str(DOC), "exec"), namespace)
    assert namespace["middle"].n_joints == 3
