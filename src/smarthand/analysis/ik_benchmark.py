"""The paper's comparison of inverse-kinematics methods, on held-out targets (seeded)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.ik.base import IKSolver
from smarthand.models.finger import Finger

__all__ = ["IKBenchmarkRow", "benchmark_ik", "held_out_targets"]


@dataclass(frozen=True)
class IKBenchmarkRow:
    """One finger and method.

    Attributes
    ----------
    finger, method : str
    n_targets : int
    position_rms_m, position_max_m : float
        Fingertip error ``|FK(q) - target|`` [m].
    joint_rms_rad, joint_max_rad : float
        Joint error against the configuration that generated the target [rad]
        (the exact solution: inverse kinematics is unique inside the joint limits).
    reached_fraction : float
        Fraction of targets reached within the method's tolerance and the joint limits.
    time_per_target_s : float
        Wall time of ``solve`` divided by the number of targets [s].
    setup_time_s : float
        Time to build the solver (ANFIS: training) [s].
    """

    finger: str
    method: str
    n_targets: int
    position_rms_m: float
    position_max_m: float
    joint_rms_rad: float
    joint_max_rad: float
    reached_fraction: float
    time_per_target_s: float
    setup_time_s: float

    def as_dict(self) -> dict:
        return asdict(self)


def held_out_targets(finger: Finger, n: int, rng: np.random.Generator | int | None) -> tuple[np.ndarray, np.ndarray]:
    """``n`` configurations uniform over the joint-limited box and their fingertip positions.

    The independent coordinates are drawn uniformly over ``finger.independent_limits`` and mapped to joint
    angles by the coupling, :math:`q = S\\theta`.

    Parameters
    ----------
    finger : Finger
    n : int
        Number of configurations.
    rng : numpy.random.Generator or int or None
        Random source, or a seed for `numpy.random.default_rng`.

    Returns
    -------
    q : ndarray, shape (n, n_joints)
        [rad].
    p : ndarray, shape (n, 2)
        [m].
    """
    box = finger.independent_limits
    theta = np.random.default_rng(rng).uniform(box[:, 0], box[:, 1], size=(n, len(box)))
    q = theta @ finger.coupling_matrix.T
    return q, forward_kinematics(finger, q)


def benchmark_ik(
    finger: Finger,
    factories: dict[str, Callable[[], IKSolver]],
    *,
    n_targets: int = 200,
    rng: np.random.Generator | int | None = 12345,
    n_targets_for: dict[str, int] | None = None,
) -> list[IKBenchmarkRow]:
    """Accuracy and speed of each method on the same held-out targets.

    Parameters
    ----------
    finger : Finger
    factories : dict of str to callable
        ``name -> () -> IKSolver``; building the solver is timed as setup.
    n_targets : int
        Held-out targets (the same for every method).
    rng : Generator, int or None
        Seed of the targets.
    n_targets_for : dict of str to int, optional
        Use only the first ``k`` targets for slow methods (e.g. ``{"ga": 50}``).
    """
    q_true, p = held_out_targets(finger, n_targets, rng)
    rows = []
    for name, factory in factories.items():
        k = min(n_targets, (n_targets_for or {}).get(name, n_targets))
        t0 = time.perf_counter()
        solver = factory()
        t1 = time.perf_counter()
        res = solver.solve(p[:k])
        t2 = time.perf_counter()
        dq = res.q - q_true[:k]
        rows.append(
            IKBenchmarkRow(
                finger=finger.name,
                method=name,
                n_targets=k,
                position_rms_m=float(np.sqrt(np.mean(res.position_error**2))),
                position_max_m=float(np.max(res.position_error)),
                joint_rms_rad=float(np.sqrt(np.mean(dq**2))),
                joint_max_rad=float(np.max(np.abs(dq))),
                reached_fraction=float(np.mean(res.reachable)),
                time_per_target_s=(t2 - t1) / k,
                setup_time_s=t1 - t0,
            )
        )
    return rows
