r"""A grasp study: the paper's pinch over sampled object mass, friction and size, and the approach controller.

Each case draws, from one seeded `numpy.random.Generator`, a mass, a friction coefficient and a cube edge
uniformly in their ranges, takes the controllers in turn, and runs `smarthand.simulation.contact.simulate_grasp`
with the grip-force set-point. Its outcome is ``held`` (at most 1 mm in the hold window, issue 14's criterion),
``slid`` (moved more than 1 mm but less than the cube's edge: still pinched, e.g. an object near the friction
limit creeping through the release's transient), ``dropped`` (moved more than its edge: it left the pinch), or
``unreachable`` (the planner refused the size: no run). Alongside, the closed form of a two-finger pinch:
friction can hold it only if :math:`\mu \cdot 2 F_{grip} \ge m g` (`GraspCase.friction_margin`, the ratio of
the two), so the study also reports how often "not dropped" agrees with that prediction.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.control.grasp import GripParameters
from smarthand.models.mjcf import GraspObject, square_object
from smarthand.models.scenario import Scenario
from smarthand.simulation.contact import simulate_grasp

__all__ = ["GraspCase", "GraspStudy", "grasp_study"]

#: The outcomes of a case.
OUTCOMES = ("held", "slid", "dropped", "unreachable")


@dataclass(frozen=True)
class GraspCase:
    """One case of a grasp study.

    Attributes
    ----------
    controller : str
    mass : float
        [kg].
    friction : float
    size : float
        Cube edge [m].
    grip_force : float
        [N].
    outcome : {"held", "slid", "dropped", "unreachable"}
    max_displacement : float
        [m]; NaN if unreachable.
    message : str
        The planner's refusal, if unreachable; else empty.
    """

    controller: str
    mass: float
    friction: float
    size: float
    grip_force: float
    outcome: str
    max_displacement: float
    message: str = ""

    @property
    def friction_margin(self) -> float:
        r"""The closed form's ratio :math:`\mu \cdot 2 F_{grip} / (m g)` (>= 1: the pinch can hold), g = 9.81."""
        return self.friction * 2 * self.grip_force / (self.mass * 9.81)


@dataclass(frozen=True)
class GraspStudy:
    """The cases of a grasp study and their summaries.

    Attributes
    ----------
    cases : tuple of GraspCase
    seed : int
        The generator's seed.
    """

    cases: tuple[GraspCase, ...]
    seed: int

    def success_rates(self) -> dict[str, dict[str, float]]:
        """Per controller: the share of reachable cases held, the number of cases, and the agreement with the
        closed form (share of reachable cases where "not dropped" equals ``friction_margin >= 1``).

        Returns
        -------
        dict of str to dict
            ``{controller: {"cases": n, "reachable": r, "held_rate": ..., "closed_form_agreement": ...}}``.
        """
        out = {}
        for c in sorted({case.controller for case in self.cases}):
            mine = [case for case in self.cases if case.controller == c]
            reach = [case for case in mine if case.outcome != "unreachable"]
            held = [case.outcome == "held" for case in reach]
            agree = [(case.outcome != "dropped") == (case.friction_margin >= 1.0) for case in reach]
            out[c] = {
                "cases": len(mine),
                "reachable": len(reach),
                "held_rate": float(np.mean(held)) if reach else float("nan"),
                "closed_form_agreement": float(np.mean(agree)) if reach else float("nan"),
            }
        return out


def _range(value, name: str) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo <= hi):
        raise SmarthandError(f"`{name}` must be a range (low, high) with 0 < low <= high, got {tuple(value)!r}")
    return lo, hi


def grasp_study(
    scenario: Scenario,
    *,
    n: int,
    controllers: Sequence[str] = ("lqr", "pid"),
    mass: tuple[float, float] = (0.005, 0.2),
    friction: tuple[float, float] = (0.05, 1.0),
    size: tuple[float, float] = (0.008, 0.012),
    grip_force: float = 1.0,
    hold_time: float = 1.0,
    rng: np.random.Generator | int | None = 0,
    progress: Callable[[int, int], None] | None = None,
) -> GraspStudy:
    """Run `n` sampled pinches of the scenario's square (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
    n : int
        Cases, >= 1.
    controllers : sequence of str
        Approach laws, taken in turn.
    mass, friction, size : tuple of float, shape (2,)
        Uniform ranges of the object's mass [kg], friction coefficient and cube edge [m].
    grip_force : float
        Set-point [N].
    hold_time : float
        The hold window after the support's removal at 1 s [s].
    rng : numpy.random.Generator or int or None
        The draws' generator or seed (default 0).
    progress : callable, optional
        ``progress(done, total)`` after each case.

    Returns
    -------
    GraspStudy
    """
    if not (isinstance(n, int) and n >= 1):
        raise SmarthandError(f"`n` must be an integer >= 1, got {n!r}")
    if not controllers:
        raise SmarthandError("`controllers` must name at least one controller, got none")
    ranges = {name: _range(v, name) for name, v in (("mass", mass), ("friction", friction), ("size", size))}
    seed = rng if isinstance(rng, int) else None
    gen = np.random.default_rng(rng)
    draws = {name: gen.uniform(lo, hi, n) for name, (lo, hi) in ranges.items()}
    square = square_object(scenario)
    cases = []
    for i in range(n):
        c = controllers[i % len(controllers)]
        m, mu, s = (float(draws[k][i]) for k in ("mass", "friction", "size"))
        obj = GraspObject("box", (s, s, s), m, mu, square.position, name="square")
        try:
            run = simulate_grasp(
                scenario, obj=obj, controller=c, grip=GripParameters(grip_force=grip_force), hold_time=hold_time
            )
        except SmarthandError as exc:
            if "unreachable" not in str(exc):
                raise
            cases.append(GraspCase(c, m, mu, s, grip_force, "unreachable", float("nan"), str(exc)))
        else:
            outcome = "held" if run.held else ("slid" if run.max_displacement < s else "dropped")
            cases.append(GraspCase(c, m, mu, s, grip_force, outcome, run.max_displacement))
        if progress is not None:
            progress(i + 1, n)
    return GraspStudy(tuple(cases), -1 if seed is None else seed)
