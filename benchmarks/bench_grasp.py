"""Benchmark the contact plant: the paper's 2 s pinch at 1 kHz control in MuJoCo, controller in the loop.

The run: thumb and index pinch the 10 g square of figure 4 with a 1 N grip (`simulate_grasp`: approach with the
LQR, force-regulating contact law), the support removed at 1 s, held 1 s more: 2 s of simulated time, 2,000
MuJoCo RK4 steps of 1 ms, each with both fingers' controllers evaluated in Python. Target: <= 1 s wall (issue 14),
the real-time factor reported. Baseline of the same run: MuJoCo stepping the same model with the torques held at
zero (what the plant alone costs). Medians of repeats after a warm-up.

Run::

    python benchmarks/bench_grasp.py [--quick]
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import Row, forget_preparation, median_time, standalone  # noqa: E402


def run(quick: bool) -> list[Row]:
    """The rows: the pinch's wall time, against MuJoCo alone."""
    from smarthand.models import load_scenario
    from smarthand.models.mjcf import square_object
    from smarthand.simulation.contact import MujocoPlant, simulate_grasp

    scenario = load_scenario(None, preset="paper")
    repeats = 2 if quick else 5
    last = {}

    def pinch():
        last["run"] = simulate_grasp(scenario, release_time=1.0, hold_time=1.0)

    def fresh_pinch():
        # end to end from the scenario: every memo of the preparation emptied first (`forget_preparation`),
        # so each repeat plans, builds the model and designs the controllers itself (the approach law's
        # finite-time LQR solves its Riccati equation by DOP853, as the SciPy route's controller)
        forget_preparation()
        pinch()

    fresh, _ = median_time(fresh_pinch, repeats=repeats)
    wall, _ = median_time(pinch, repeats=repeats)
    result = last["run"]
    plant = MujocoPlant(scenario, ["thumb", "index"], objects=(square_object(scenario),), link_collisions=False)

    def plant_only():
        plant.mujoco.mj_resetData(plant.model, plant.data)
        for _ in range(2000):
            plant.step()

    bare, _ = median_time(plant_only, repeats=repeats)
    five = load_scenario(None, preset="five-finger")

    def fresh_cylinder():  # the five-finger hand's power grasp: five fingers' controllers at every step
        forget_preparation()
        last["five"] = simulate_grasp(five, grasp="cylindrical", release_time=1.0, hold_time=1.0)

    power, _ = median_time(fresh_cylinder, repeats=repeats)
    return [
        Row(
            "2 s pinch at 1 kHz, controller in the loop (MuJoCo RK4 1 ms), end to end from the scenario (planning, "
            "model, controllers; compiled code cached)",
            fresh,
            "s",
            "<= 1 s",
            met=fresh <= 1.0 and result.held,
            baseline_name="MuJoCo alone, zero torques, on the model already built",
            baseline=bare,
            note=f"real-time factor {2.0 / fresh:.3g}",
        ),
        Row(
            "the same pinch, the references and the controllers' Riccati solutions reused (memo warm)",
            wall,
            "s",
            "",
            met=None,
            baseline_name="MuJoCo alone, zero torques, on the model already built",
            baseline=bare,
            note=f"real-time factor {2.0 / wall:.3g}; held {result.held}, moved {1e3 * result.max_displacement:.3g} mm",
        ),
        Row(
            "the five-finger hand's cylindrical grasp, 2 s at 1 kHz, five controllers in the loop, end to end from "
            "the scenario (planning, model, controllers; compiled code cached)",
            power,
            "s",
            "",
            met=None,
            baseline_name="MuJoCo alone, zero torques, the pinch's model",
            baseline=bare,
            note=f"real-time factor {2.0 / power:.3g}; held {last['five'].held}",
        ),
    ]


if __name__ == "__main__":
    standalone(__doc__, run, quick_help="2 repeats instead of 5")
