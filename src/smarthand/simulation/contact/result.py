"""The result of a grasp in the contact plant: time series, forces, phases, and whether the object was held."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from smarthand.models.mjcf import GraspObject

__all__ = ["GraspResult"]


@dataclass(frozen=True, eq=False)
class GraspResult:
    """One grasp run (`smarthand.simulation.contact.simulate_grasp`), sampled every control period.

    Attributes
    ----------
    fingers : tuple of str
        The grasping fingers (the order of the per-finger arrays' first axis).
    controller : str
        The approach law (a registered controller).
    t : ndarray, shape (m,)
        Sample times [s].
    q, dq, q_des, tau : tuple of ndarray, each shape (m, n_f)
        Per finger: joint angles [rad], rates [rad/s], the approach reference [rad] and the applied torques [N m].
    normal_force, friction_force : ndarray, shape (f, m)
        Per finger: the sum of its contacts' normal forces on the object [N], and the magnitude of the summed
        tangential (friction) force [N].
    net_force : ndarray, shape (m, 3)
        Total contact force on the object, world frame [N].
    object_position : ndarray, shape (m, 3)
        The object's centre, world frame [m].
    penetration : ndarray, shape (m,)
        The deepest finger-object penetration at each sample [m] (0: none).
    coupling_error : ndarray, shape (m,)
        The largest coupling residual :math:`|q - S\\theta|` over the fingers' coupled joints [rad] (0 without
        coupling).
    phase : ndarray of int, shape (f, m)
        Per finger, the index in `smarthand.control.grasp.PHASES` of its phase.
    switches : tuple of tuple of (float, str)
        Per finger, every ``(t, phase)`` switch [s].
    release_time : float
        When the support was removed [s].
    hold_window : float
        The hold's measurement window after the release [s].
    grip_force : float
        The set-point [N] of the finger pressing hardest (every finger's in a pinch).
    object_mass : float
        [kg].
    gravity : float
        [m/s^2].
    friction : float
        The object's friction coefficient.
    info : dict
        The plant's settings, the wall time [s] and the real-time factor; ``render_note`` if a picture was asked
        for and offscreen rendering failed.
    image : ndarray of uint8, shape (h, w, 3), or None
        An offscreen picture of the final state (the held object), if one was asked for and could be rendered.
    frames : tuple of ndarray of uint8, each shape (h, w, 3)
        Offscreen frames every ``frame_period`` s, if asked for (and rendering works); wall time includes them.
    shares : tuple of float
        Per finger, its normal-force set-point over `grip_force` (`smarthand.kinematics.grasp.FingerGrasp.share`);
        default all 1.
    object : GraspObject or None
        The object grasped (its shape, size, mass, friction and initial pose).
    """

    fingers: tuple[str, ...]
    controller: str
    t: NDArray[np.float64]
    q: tuple[NDArray[np.float64], ...]
    dq: tuple[NDArray[np.float64], ...]
    q_des: tuple[NDArray[np.float64], ...]
    tau: tuple[NDArray[np.float64], ...]
    normal_force: NDArray[np.float64]
    friction_force: NDArray[np.float64]
    net_force: NDArray[np.float64]
    object_position: NDArray[np.float64]
    penetration: NDArray[np.float64]
    coupling_error: NDArray[np.float64]
    phase: NDArray[np.int64]
    switches: tuple[tuple[tuple[float, str], ...], ...]
    release_time: float
    hold_window: float
    grip_force: float
    object_mass: float
    gravity: float
    friction: float
    info: dict = field(default_factory=dict)
    image: NDArray[np.uint8] | None = None
    frames: tuple[NDArray[np.uint8], ...] = ()
    shares: tuple[float, ...] = ()
    object: GraspObject | None = None

    def __post_init__(self) -> None:
        if not self.shares:
            object.__setattr__(self, "shares", (1.0,) * len(self.fingers))

    @property
    def grip_forces(self) -> tuple[float, ...]:
        """Per finger, its normal-force set-point [N]."""
        return tuple(self.grip_force * s for s in self.shares)

    @property
    def _after(self) -> NDArray[np.bool_]:
        return (self.t >= self.release_time - 1e-12) & (self.t <= self.release_time + self.hold_window + 1e-12)

    @property
    def displacement(self) -> NDArray[np.float64]:
        """The object's distance from its position at the release, at every sample [m], shape (m,)."""
        k = int(np.searchsorted(self.t, self.release_time - 1e-12))
        return np.linalg.norm(self.object_position - self.object_position[k], axis=1)

    @property
    def max_displacement(self) -> float:
        """The largest displacement within the hold window after the release [m]."""
        return float(self.displacement[self._after].max())

    @property
    def held(self) -> bool:
        """Whether the object moved at most 1 mm in the hold window (issue 14's criterion)."""
        return self.max_displacement <= 1e-3

    @property
    def slip(self) -> float:
        """The object's fall along gravity over the hold window [m] (positive down)."""
        k = int(np.searchsorted(self.t, self.release_time - 1e-12))
        z = self.object_position[self._after, 2]
        return float(self.object_position[k, 2] - z.min())

    @property
    def friction_limit(self) -> float:
        """The closed form :math:`\\mu \\sum_i F_i` (the fingers' set-points) against which the weight
        :math:`m g` must be held [N]."""
        return self.friction * sum(self.grip_forces)

    @property
    def weight(self) -> float:
        """The object's weight :math:`m g` [N]."""
        return self.object_mass * self.gravity

    def weight_balance(self, window: float = 0.5) -> float:
        """The relative imbalance :math:`|F_{net} + m g| / (m g)` averaged over the last `window` s of the hold.

        Parameters
        ----------
        window : float
            [s].

        Returns
        -------
        float
        """
        end = self.release_time + self.hold_window
        pick = (self.t > end - window) & (self.t <= end + 1e-12)
        mean = self.net_force[pick].mean(axis=0)
        return float(np.linalg.norm(mean - np.array([0.0, 0.0, self.weight])) / self.weight)

    @property
    def peak_penetration(self) -> float:
        """The deepest penetration of the run [m]."""
        return float(self.penetration.max())

    @property
    def peak_torques(self) -> tuple[NDArray[np.float64], ...]:
        """Per finger, the largest torque magnitude of each joint [N m]."""
        return tuple(np.abs(tau).max(axis=0) for tau in self.tau)
