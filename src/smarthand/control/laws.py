r"""Control laws as objects: the protocols the simulators call, and the paper's laws behind them.

A controller maps the time, the measured state, the reference and its own
internal state ``z`` (e.g. the integral of the error) to joint torques, and
gives the rate of ``z``. Feedback-linearized controllers (`FeedbackLinearized`)
pick the outer-loop input ``u = de''`` and the torque follows from eq. 32,
:math:`\tau = M(q)(\ddot q_d - u) + N(q, \dot q)`; a model-free one
(`DirectTorque`) uses the outer loop's output as the torque. `CompiledOuterLoop`
is the linear outer loop :math:`u = -K(t)[e; \dot e] - K_I z` as data, the one
form the compiled engine runs (as SciPy's Runge-Kutta solvers carry their tableaux).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from smarthand._hermite import compiled_hermite
from smarthand.control.linearization import computed_torque
from smarthand.control.riccati import RiccatiSolution
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger

__all__ = [
    "CompiledOuterLoop",
    "Controller",
    "DirectTorque",
    "FeedbackLinearized",
    "GainOuterLoop",
    "LQROuterLoop",
    "OuterLoop",
    "PIDOuterLoop",
    "Reference",
]

Reference = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


class Controller(Protocol):
    """What the simulator needs from a controller."""

    name: str
    n_internal: int

    def torque(
        self, t: float, q: NDArray[np.float64], dq: NDArray[np.float64], ref: Reference, z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Joint torques.

        Parameters
        ----------
        t : float
            Time [s].
        q, dq : ndarray, shape (n,)
            Measured joint angles [rad] and rates [rad/s].
        ref : Reference
            Desired ``(q_d, dq_d, ddq_d)`` at `t`, each shape (n,) [rad, rad/s, rad/s^2].
        z : ndarray, shape (n_internal,)
            The controller's internal state.

        Returns
        -------
        tau : ndarray, shape (n,)
            [N m].
        """
        ...

    def internal_rate(
        self, t: float, q: NDArray[np.float64], dq: NDArray[np.float64], ref: Reference, z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Rate of the internal state.

        Parameters
        ----------
        t : float
            Time [s].
        q, dq : ndarray, shape (n,)
            Measured joint angles [rad] and rates [rad/s].
        ref : Reference
            Desired ``(q_d, dq_d, ddq_d)`` at `t`, each shape (n,) [rad, rad/s, rad/s^2].
        z : ndarray, shape (n_internal,)
            The controller's internal state.

        Returns
        -------
        dz : ndarray, shape (n_internal,)
        """
        ...


class OuterLoop(Protocol):
    """An outer-loop law on the linearized error dynamics :math:`\\ddot e = u`."""

    n_internal: int

    def input(
        self, t: float, e: NDArray[np.float64], de: NDArray[np.float64], z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Commanded error acceleration ``u``.

        Parameters
        ----------
        t : float
            Time [s].
        e, de : ndarray, shape (n,)
            Tracking error :math:`e = q_d - q` [rad] and its rate [rad/s].
        z : ndarray, shape (n_internal,)
            The outer loop's internal state.

        Returns
        -------
        u : ndarray, shape (n,)
            [rad/s^2].
        """
        ...

    def internal_rate(
        self, t: float, e: NDArray[np.float64], de: NDArray[np.float64], z: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Rate of the internal state.

        Parameters
        ----------
        t : float
            Time [s].
        e, de : ndarray, shape (n,)
            Tracking error :math:`e = q_d - q` [rad] and its rate [rad/s].
        z : ndarray, shape (n_internal,)
            The outer loop's internal state.

        Returns
        -------
        dz : ndarray, shape (n_internal,)
        """
        ...


@dataclass(frozen=True)
class PIDOuterLoop:
    """:math:`u = -(K_P e + K_I z + K_D \\dot e)` with :math:`\\dot z = e` (diagonal: scalars or per joint)."""

    kp: float | NDArray[np.float64]
    ki: float | NDArray[np.float64]
    kd: float | NDArray[np.float64]
    n: int
    n_internal: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_internal", self.n)

    def input(self, t, e, de, z):
        """:math:`u = -(K_P e + K_I z + K_D \\dot e)` [rad/s^2], shape (n,).

        Parameters
        ----------
        t : float
            Time [s] (unused: the gains are constant).
        e, de : ndarray, shape (n,)
            Tracking error :math:`e = q_d - q` [rad] and its rate [rad/s].
        z : ndarray, shape (n,)
            Integral of the error [rad s].
        """
        return -(self.kp * e + self.ki * z + self.kd * de)

    def internal_rate(self, t, e, de, z):
        """:math:`\\dot z = e` [rad], shape (n,).

        Parameters
        ----------
        t : float
            Time [s] (unused).
        e, de : ndarray, shape (n,)
            Tracking error [rad] and its rate [rad/s] (unused).
        z : ndarray, shape (n,)
            Integral of the error [rad s] (unused).
        """
        return e


@dataclass(frozen=True)
class LQROuterLoop:
    """:math:`u^* = -K(t)\\,[e, \\dot e]` from a `RiccatiSolution` (eq. 36)."""

    riccati: RiccatiSolution
    n_internal: int = 0

    def input(self, t, e, de, z):
        """:math:`u^* = -K(t)\\,[e, \\dot e]` [rad/s^2], shape (n,) (eq. 36).

        Parameters
        ----------
        t : float
            Time at which the gain :math:`K(t)` is read [s].
        e, de : ndarray, shape (n,)
            Tracking error :math:`e = q_d - q` [rad] and its rate [rad/s].
        z : ndarray, shape (0,)
            No internal state (unused).
        """
        return -self.riccati.K_at(t) @ np.concatenate([e, de])

    def internal_rate(self, t, e, de, z):
        """An empty array: this loop has no internal state.

        Parameters
        ----------
        t : float
            Time [s] (unused).
        e, de : ndarray, shape (n,)
            Tracking error [rad] and its rate [rad/s] (unused).
        z : ndarray, shape (0,)
            No internal state (unused).
        """
        return np.zeros(0)


@dataclass(frozen=True)
class GainOuterLoop:
    r"""A constant gain, :math:`u = -K\,[e, \dot e]` (PD, infinite-time LQR)."""

    K: NDArray[np.float64]
    n_internal: int = 0

    def input(self, t, e, de, z):
        """:math:`u = -K\\,[e, \\dot e]` [rad/s^2], shape (n,).

        Parameters
        ----------
        t : float
            Time [s] (unused: the gain is constant).
        e, de : ndarray, shape (n,)
            Tracking error :math:`e = q_d - q` [rad] and its rate [rad/s].
        z : ndarray, shape (0,)
            No internal state (unused).
        """
        return -self.K @ np.concatenate([e, de])

    def internal_rate(self, t, e, de, z):
        """An empty array: this loop has no internal state.

        Parameters
        ----------
        t : float
            Time [s] (unused).
        e, de : ndarray, shape (n,)
            Tracking error [rad] and its rate [rad/s] (unused).
        z : ndarray, shape (0,)
            No internal state (unused).
        """
        return np.zeros(0)


@dataclass(frozen=True)
class FeedbackLinearized:
    """Computed torque around an outer loop: :math:`\\tau = M(q)(\\ddot q_d - u) + N(q, \\dot q)` (eq. 32).

    Attributes
    ----------
    name : str
    finger : Finger or SpatialFinger
        The controller's model.
    outer : OuterLoop
    g : float or tuple of float, shape (3,)
        The model's gravity: along -y of a planar finger's plane [m/s^2], or the vector in the finger's base frame.
    """

    name: str
    finger: Finger | SpatialFinger
    outer: OuterLoop
    g: float | tuple[float, float, float]

    @property
    def n_internal(self) -> int:
        return self.outer.n_internal

    def torque(self, t, q, dq, ref, z):
        """Computed torque :math:`\\tau = M(q)(\\ddot q_d - u) + N(q, \\dot q)` [N m], shape (n,) (eq. 32).

        Parameters
        ----------
        t : float
            Time [s].
        q, dq : ndarray, shape (n,)
            Measured joint angles [rad] and rates [rad/s].
        ref : Reference
            Desired ``(q_d, dq_d, ddq_d)`` at `t`, each shape (n,) [rad, rad/s, rad/s^2].
        z : ndarray, shape (n_internal,)
            The outer loop's internal state.
        """
        q_d, dq_d, ddq_d = ref
        u = self.outer.input(t, q_d - q, dq_d - dq, z)
        return computed_torque(self.finger, q, dq, ddq_d, u, g=self.g)

    def internal_rate(self, t, q, dq, ref, z):
        """The outer loop's internal rate at the error :math:`e = q_d - q`, shape (n_internal,).

        Parameters
        ----------
        t : float
            Time [s].
        q, dq : ndarray, shape (n,)
            Measured joint angles [rad] and rates [rad/s].
        ref : Reference
            Desired ``(q_d, dq_d, ddq_d)`` at `t`, each shape (n,) [rad, rad/s, rad/s^2];
            ``ddq_d`` is unused.
        z : ndarray, shape (n_internal,)
            The outer loop's internal state.
        """
        q_d, dq_d, _ = ref
        return self.outer.internal_rate(t, q_d - q, dq_d - dq, z)


@dataclass(frozen=True)
class DirectTorque:
    r"""A model-free controller: the outer loop's output is the torque itself, :math:`\tau = -u` [N m]."""

    name: str
    outer: OuterLoop

    @property
    def n_internal(self) -> int:
        return self.outer.n_internal

    def torque(self, t, q, dq, ref, z):
        """The torque :math:`\\tau = -u` [N m], shape (n,), from the outer loop at :math:`e = q_d - q`.

        Parameters
        ----------
        t : float
            Time [s].
        q, dq : ndarray, shape (n,)
            Measured joint angles [rad] and rates [rad/s].
        ref : Reference
            Desired ``(q_d, dq_d, ddq_d)`` at `t`, each shape (n,) [rad, rad/s, rad/s^2];
            ``ddq_d`` is unused.
        z : ndarray, shape (n_internal,)
            The outer loop's internal state.
        """
        q_d, dq_d, _ = ref
        return -self.outer.input(t, q_d - q, dq_d - dq, z)

    def internal_rate(self, t, q, dq, ref, z):
        """The outer loop's internal rate at the error :math:`e = q_d - q`, shape (n_internal,).

        Parameters
        ----------
        t : float
            Time [s].
        q, dq : ndarray, shape (n,)
            Measured joint angles [rad] and rates [rad/s].
        ref : Reference
            Desired ``(q_d, dq_d, ddq_d)`` at `t`, each shape (n,) [rad, rad/s, rad/s^2];
            ``ddq_d`` is unused.
        z : ndarray, shape (n_internal,)
            The outer loop's internal state.
        """
        q_d, dq_d, _ = ref
        return self.outer.internal_rate(t, q_d - q, dq_d - dq, z)


@dataclass(frozen=True)
class CompiledOuterLoop:
    r"""A linear outer loop :math:`u = -K(t)[e; \dot e] - K_I z`, :math:`\dot z = e`, as the compiled kernel runs it.

    A gain schedule :math:`K(t)` is given by its values and first two time derivatives at nodes; between
    them it is their quintic Hermite interpolant (`smarthand._hermite`), which the compiled loop evaluates at
    each of its stage times.

    Attributes
    ----------
    K : ndarray, shape (1, n, 2n) or (m, n, 2n)
        A constant gain, or a schedule's values at its nodes `t` [1/s^2, 1/s].
    K_I : ndarray, shape (n,)
        Diagonal integral gain [1/s^3] (zeros when ``n_internal = 0``).
    n_internal : int
        0, or ``n`` for an integral state.
    feedback_linearized : bool
        True: :math:`\tau = M(q)(\ddot q_d - u) + N(q, \dot q)` through the model; False: the outer loop
        drives the torque itself, :math:`\tau = -u` (gains in N m units, no model).
    t : ndarray, shape (m,), optional
        A schedule's node times [s], increasing, ``m >= 2``; None: `K` is constant.
    dK, ddK : ndarray, shape (m, n, 2n), optional
        A schedule's first and second time derivatives at its nodes [1/s^3, 1/s^2 and 1/s^4, 1/s^3].
    """

    K: NDArray[np.float64]
    K_I: NDArray[np.float64]
    n_internal: int
    feedback_linearized: bool = True
    t: NDArray[np.float64] | None = None
    dK: NDArray[np.float64] | None = None
    ddK: NDArray[np.float64] | None = None

    @classmethod
    def pid(cls, kp, ki, kd, n: int, *, feedback_linearized: bool = True) -> CompiledOuterLoop:
        """The PID with diagonal gains (scalars: the same on every joint): :math:`K = [K_P I, K_D I]`.

        Parameters
        ----------
        kp, ki, kd : float or array_like, shape (n,)
            Proportional, integral and derivative gains.
        n : int
            Number of joints.
        feedback_linearized : bool
            Whether the torque goes through the model (see the class).
        """
        kp, ki, kd = (np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in (kp, ki, kd))
        return cls(np.hstack([np.diag(kp), np.diag(kd)])[None], ki.copy(), n, feedback_linearized)

    @classmethod
    def gain(cls, K) -> CompiledOuterLoop:
        """A state feedback without integral action and with a constant gain.

        Parameters
        ----------
        K : array_like, shape (n, 2n)
            The gain [1/s^2, 1/s].
        """
        K = np.asarray(K, dtype=float)
        return cls(K=K[None], K_I=np.zeros(K.shape[0]), n_internal=0)

    @classmethod
    def schedule(cls, t, K, dK, ddK) -> CompiledOuterLoop:
        """A state feedback without integral action and with a gain schedule, given at its nodes.

        Parameters
        ----------
        t : array_like, shape (m,)
            Node times [s], increasing, ``m >= 2``.
        K, dK, ddK : array_like, shape (m, n, 2n)
            The gain at the nodes [1/s^2, 1/s] and its first and second time derivatives.
        """
        t, K, dK, ddK = (np.ascontiguousarray(a, dtype=float) for a in (t, K, dK, ddK))
        return cls(K=K, K_I=np.zeros(K.shape[1]), n_internal=0, t=t, dK=dK, ddK=ddK)

    def gain_nodes(self) -> tuple[NDArray[np.float64], ...]:
        """The gain's node times, shape (m,), and values and derivatives there, shape (m, 2n^2), for the kernels.

        A constant gain is one node (at t = 0, derivatives zero).
        """
        m, w = len(self.K), self.K[0].size
        if self.t is None:
            V = np.ascontiguousarray(self.K, dtype=float).reshape(1, w)
            return np.zeros(1), V, np.zeros_like(V), np.zeros_like(V)
        return (self.t, *(np.ascontiguousarray(a, dtype=float).reshape(m, w) for a in (self.K, self.dK, self.ddK)))

    def gain_at(self, times) -> NDArray[np.float64]:
        """:math:`K` at ascending `times`, shape (len(times), n, 2n) [1/s^2, 1/s].

        Parameters
        ----------
        times : array_like, shape (k,)
            Ascending times [s]; a schedule rests at its end values outside its nodes.
        """
        times = np.ascontiguousarray(times, dtype=float)
        if self.t is None:
            return np.repeat(self.K, len(times), axis=0)
        t, V, dV, ddV = self.gain_nodes()
        out = np.empty((len(times), 1, V.shape[1]))
        compiled_hermite()(t, V, dV, ddV, times, out)
        return out.reshape((len(times), *self.K.shape[1:]))
