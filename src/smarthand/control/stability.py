r"""The linearized closed loop of a registered controller: its poles, continuous and sampled.

Under exact feedback linearization the tracking error obeys :math:`\ddot e = u` (eq. 33), and every compiled
outer loop is :math:`u = -K(t)[e; \dot e] - K_I z`, :math:`\dot z = e` (`CompiledOuterLoop`). The error state
:math:`x = [e, \dot e, z]` (``z`` only with integral action) then obeys :math:`\dot x = A x` with

.. math::

    A = \begin{bmatrix} 0 & I & 0 \\ -K_P & -K_D & -K_I \\ I & 0 & 0 \end{bmatrix},
    \qquad K = [K_P \; K_D].

A model-free torque loop (``pid_torque``: :math:`\tau = K[e; \dot e] + K_I z`) gives the same form with the
gains divided by the inertia, :math:`M(q)^{-1}K` (gravity and velocity terms left out), which varies along the
motion: it is linearized at the configuration, among those given (the initial one and the reference's), where
its loop is slowest, so that a check on it fails only where the loop could settle nowhere along the motion.
`linearized_loop` builds these gains, at sampled times when they follow a schedule (the LQR's :math:`K(t)`);
`LinearizedLoop.poles` gives the eigenvalues of :math:`A`.

**Sampled-data control.** Measured every :math:`T` and held (zero-order hold), the error is a double
integrator driven by a piecewise-constant input, and the integral accumulates the sampled error, exactly
as the compiled engine runs it. Over one period

.. math::

    e_{k+1} = e_k + T\dot e_k + \tfrac{T^2}{2} u_k, \quad
    \dot e_{k+1} = \dot e_k + T u_k, \quad
    z_{k+1} = z_k + T e_k, \qquad u_k = -K[e_k; \dot e_k] - K_I z_k,

an exact discretization of the linearized loop. Sampling is too slow (`LinearizedLoop.sampling_unstable`) when
that map has more modes of magnitude >= 1 than the continuous loop has modes that do not decay: a mode the law
damps then grows. For one joint of a PD the map is stable when :math:`K_D T < 2` and :math:`K_P T < 2 K_D`
(Jury's test); the paper's PID, :math:`K_D = 100` s⁻¹, needs more than 50 Hz. `LinearizedLoop.minimum_rate`
finds the slowest rate at which no decaying mode grows. The delay from sample to actuator is not part of this
map.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand.control.controllers import CONTROLLERS, compiled_outer_loop
from smarthand.dynamics.finger_dynamics import finger_mass_matrix
from smarthand.models.scenario import Scenario

__all__ = ["LinearizedLoop", "linearized_loop"]

#: A mode counts as decaying when its real part is below -this x max(1, |fastest pole|) [1/s], and a sampled mode
#: when its magnitude is below 1 - this: a pole at 0 (an LQR gain with no position term at tf, an integral with
#: K_I = 0) or on the imaginary axis is marginal.
_STABLE_MARGIN = 1e-9


@dataclass(frozen=True, eq=False)
class LinearizedLoop:
    """The linearized error dynamics of one controller on one finger (see the module docstring).

    Attributes
    ----------
    controller, finger : str
        Names.
    K : ndarray, shape (S, n, 2n)
        Gains on :math:`[e, \\dot e]` acting on the error acceleration [1/s^2, 1/s], at ``S`` times (1 if constant).
    K_I : ndarray, shape (n, n)
        Gain on the integral of the error [1/s^3] (zeros without integral action).
    n_internal : int
        0, or ``n`` with integral action.
    """

    controller: str
    finger: str
    K: NDArray[np.float64]
    K_I: NDArray[np.float64]
    n_internal: int

    @property
    def n(self) -> int:
        """Number of joints ``n``."""
        return self.K.shape[1]

    def matrices(self) -> NDArray[np.float64]:
        """The closed-loop matrices :math:`A`, shape (S, m, m), ``m = 2n + n_internal``, state ``[e, de, z]``."""
        n, nz = self.n, self.n_internal
        A = np.zeros((len(self.K), 2 * n + nz, 2 * n + nz))
        A[:, :n, n : 2 * n] = np.eye(n)
        A[:, n : 2 * n, : 2 * n] = -self.K
        if nz:
            A[:, n : 2 * n, 2 * n :] = -self.K_I
            A[:, 2 * n :, :n] = np.eye(n)
        return A

    def poles(self) -> NDArray[np.complex128]:
        """Eigenvalues of the closed loop, shape (S, 2n + n_internal) [1/s], at each of the gains' times."""
        return self._poles.copy()

    @cached_property
    def _poles(self) -> NDArray[np.complex128]:
        return np.linalg.eigvals(self.matrices())

    def not_stable(self) -> NDArray[np.int64]:
        """Modes of the continuous loop that do not decay, at each of the gains' times, shape (S,).

        A mode counts as stable when its real part is below ``-1e-9 max(1, |fastest pole|)``: a pole at 0 (an
        integral with ``K_I = 0``, an LQR gain without a position term) or on the imaginary axis does not.
        """
        lam = self._poles
        scale = np.maximum(1.0, np.abs(lam).max(axis=1, keepdims=True))
        return np.sum(lam.real >= -_STABLE_MARGIN * scale, axis=1)

    def pole_bound(self) -> float:
        """An upper bound on every pole's magnitude [1/s], found without eigenvalues.

        The largest row sum of :math:`|A|` over the gains' times: the closed-loop matrices' infinity norm,
        which bounds their spectral radius.
        """
        rows = np.abs(self.K).sum(axis=2) + np.abs(self.K_I).sum(axis=1)
        return float(max(1.0, rows.max()))

    def fastest_pole(self) -> complex:
        """The pole of largest magnitude over the gains' times [1/s]."""
        lam = self.poles().ravel()
        return complex(lam[np.argmax(np.abs(lam))])

    def sampled_maps(self, period: float) -> NDArray[np.float64]:
        """The one-period maps of the sampled loop (zero-order hold), shape (S, m, m), see the module docstring.

        Parameters
        ----------
        period : float
            Sampling period :math:`T` [s], > 0.
        """
        n, nz, T = self.n, self.n_internal, float(period)
        m = 2 * n + nz
        Phi = np.eye(m)
        Phi[:n, n : 2 * n] = T * np.eye(n)
        if nz:
            Phi[2 * n :, :n] = T * np.eye(n)
        Gamma = np.zeros((m, n))
        Gamma[:n] = 0.5 * T * T * np.eye(n)
        Gamma[n : 2 * n] = T * np.eye(n)
        gain = self.K if not nz else np.concatenate([self.K, np.broadcast_to(self.K_I, (len(self.K), n, n))], axis=2)
        return Phi - Gamma @ gain

    def sampled_radius(self, period: float) -> NDArray[np.float64]:
        """Spectral radius of the sampled loop at each of the gains' times, shape (S,): stable below 1.

        Parameters
        ----------
        period : float
            Sampling period [s], > 0.
        """
        with np.errstate(all="ignore"):
            return np.abs(np.linalg.eigvals(self.sampled_maps(period))).max(axis=1)

    def sampling_unstable(self, period: float) -> bool:
        """Whether sampling every `period` makes a mode grow that decays in continuous time, at some time.

        At each of the gains' times, the sampled loop has more modes of magnitude >= 1 than the continuous
        loop has modes that do not decay (`not_stable`): marginal and unstable modes of the law itself are
        not the sampling's doing.

        Parameters
        ----------
        period : float
            Sampling period [s], > 0.
        """
        with np.errstate(all="ignore"):
            mu = np.abs(np.linalg.eigvals(self.sampled_maps(period)))
        grown = np.sum(~(mu < 1.0 - _STABLE_MARGIN), axis=1)
        return bool(np.any(grown > self.not_stable()))

    def minimum_rate(self) -> float:
        """The slowest sampling rate [Hz] at which sampling makes no decaying mode grow (`sampling_unstable`).

        Found by bisection on the rate (to 0.1 %); 0 if no rate makes a decaying mode grow (none decays), inf
        if every rate up to 1e3 |fastest pole| does.
        """
        if self.not_stable().min() == self._poles.shape[1]:
            return 0.0
        high = 1e3 * max(1.0, abs(self.fastest_pole())) / (2.0 * np.pi)
        if self.sampling_unstable(1.0 / high):
            return float("inf")
        low = high * 1e-9
        while high / low > 1.001:
            mid = np.sqrt(low * high)
            if self.sampling_unstable(1.0 / mid):
                low = mid
            else:
                high = mid
        return float(high)


def linearized_loop(
    name: str, scenario: Scenario, finger_name: str, *, samples: int = 41, configurations: ArrayLike | None = None
) -> LinearizedLoop | None:
    """The linearized closed loop of the registered controller `name` on one finger of `scenario`.

    Parameters
    ----------
    name : str
        A key of `smarthand.control.CONTROLLERS`.
    scenario : Scenario
    finger_name : str
        A key of ``scenario.fingers``.
    samples : int
        Times over ``[t0, tf]`` at which a gain schedule (the LQR's) is sampled.
    configurations : array_like, shape (c, n), optional
        Joint angles [rad] at which a model-free loop is linearized (the slowest is kept); default the
        finger's initial configuration. Unused by feedback-linearized loops, whose error dynamics do not
        depend on it.

    Returns
    -------
    LinearizedLoop or None
        None for a controller without a compiled form (its law is not known to be linear).

    Examples
    --------
    >>> import smarthand as sh
    >>> loop = linearized_loop("pid", sh.default_scenario(), "thumb")
    >>> round(loop.fastest_pole().real, 2)
    -99.0
    >>> round(loop.minimum_rate(), 1)  # Hz: K_D T < 2
    50.0
    """
    if CONTROLLERS.lookup(name).lower is None:
        return None
    outer = compiled_outer_loop(name, scenario, finger_name)
    n = outer.K.shape[1]
    K = outer.K if outer.t is None else outer.gain_at(np.linspace(scenario.t0, scenario.tf, samples))
    K, K_I = np.array(K, dtype=float), np.diag(outer.K_I)
    if not outer.feedback_linearized:  # tau = K x: the error acceleration is M(q)^-1 tau, slowest where M is largest
        setup = scenario.fingers[finger_name]
        qs = np.atleast_2d(np.asarray(setup.initial_q if configurations is None else configurations, dtype=float))
        loops = []
        for q in qs:
            M = finger_mass_matrix(setup.finger, q)
            loop = LinearizedLoop(
                name, finger_name, np.linalg.solve(M, K[:1]), np.linalg.solve(M, K_I), outer.n_internal
            )
            loops.append((float(np.abs(loop.poles()).max()), len(loops), loop))
        return min(loops)[2]
    if len(K) > 1 and np.all(K == K[0]):
        K = K[:1]
    return LinearizedLoop(controller=name, finger=finger_name, K=K, K_I=K_I.reshape(n, n), n_internal=outer.n_internal)
