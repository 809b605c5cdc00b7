r"""The grasp controller: approach with the paper's law, then regulate the grip force in contact.

The paper's laws track joint positions. Tracking a target inside an object makes the torque grow without bound (the
PID's integral winds up against the surface), and the force the finger then applies is whatever the position error
makes it. The grasp controller of one finger therefore has two phases:

**approach** — the registered controller (the paper's LQR or PID, feedback linearized; `SampledLaw`) tracks the
approach reference: the fingertip pad moving along the contact normal from a pre-contact point to a target
pressed a little into the object (`smarthand.kinematics.grasp`).

**contact** — an impedance law in the fingertip's task space with a commanded normal force, chosen over a hybrid
force/position scheme (which needs the contact's constraint frame in joint space and a selection matrix, exact only
for a known flat contact) and over a force outer loop around the LQR (whose inner position loop would fight the
rigid object with the LQR's gains):

.. math::

    \tau = b(q, \dot q) + J(q)^T \big[ \big(F_d(t) + k_F \textstyle\int (F_d - F_n)\,dt
    - K_n\, n^T (x - x_c)\big)\, n + K_t (I - n n^T)(x_c - x) - D\,\dot x \big], \qquad \dot x = J(q)\,\dot q,

with :math:`b = C\dot q + G` the finger's model (`smarthand.dynamics.spatial_bias`), :math:`J` the
fingertip Jacobian, :math:`n` the inward contact normal in the finger's base frame, :math:`x_c` the fingertip
latched at the switch, :math:`F_n` the measured normal force, :math:`k_F` the force loop's integral gain
(`GripParameters.force_gain`, on where the normal leaves the fingertip's range of motion), :math:`K_n` a weak
normal stiffness (20 N/m) that holds the pinch's otherwise neutral common mode. At rest it makes the finger press
the object with exactly :math:`F_d` along :math:`n` (the static balance :math:`\tau = G + J^T f`, to :math:`K_n`
times the normal motion since the latch): the grip force is a set-point in newtons, not a consequence of a
position error, and nothing winds up.
Tangentially the finger is a spring :math:`K_t` (default 2000 N/m: a 10 g object's
half weight, 0.049 N, deflects it 0.025 mm) with damping :math:`D` (default 2 N s/m; measured on the paper's
pinch: 500 N/m and 1 N s/m let the square move 0.17 mm after its release and a 120 g cube 2.0 mm, 2000 N/m and
2 N s/m 0.054 mm and 0.88 mm, stable at 1 and 2 ms steps). :math:`F_d` ramps from zero to
the set-point over `GripParameters.ramp` (50 ms) after the switch, so that the pads do not strike the object. With a
coupled finger (the index's :math:`q_3 = 0.7 q_2` as MuJoCo's equality) the torques act on every joint and the
constraint's reaction, orthogonal to the coupled motions, leaves :math:`F_d` unchanged.

**Switching** (per finger, on the measured normal force :math:`F_n` of the finger's contacts with the object — a
fingertip force sensor): approach -> contact once :math:`F_n \ge` `force_on` (1 mN) has held for `dwell` (5 ms);
contact -> approach once :math:`F_n <` `force_off` (0.2 mN) has held for `dwell`. The two thresholds (hysteresis)
and the dwell stop chattering at the surface; on returning to approach the law's internal state (the PID's
integral) restarts from zero, so no wound-up integral is released onto the object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand._validation import SmarthandError, check_finite
from smarthand.dynamics.spatial import spatial_kernels, spatial_model
from smarthand.kinematics.fingertip import FingertipKinematics
from smarthand.kinematics.spatial import fingertip_position
from smarthand.models.spatial import SpatialFinger

__all__ = ["PHASES", "GraspController", "GripParameters", "SampledLaw"]

#: The grasp controller's phases, in order.
PHASES = ("approach", "contact")


class SampledLaw:
    """A registered controller tracking a joint reference, sampled and held (the paper's laws in a digital loop).

    Parameters
    ----------
    controller : Controller
        From `smarthand.control.make_controller`.
    reference : callable
        ``reference(t) -> (q_d, dq_d, ddq_d)``, each shape (n,) [rad, rad/s, rad/s^2].

    Attributes
    ----------
    z : ndarray, shape (n_internal,)
        The controller's internal state (the PID's integral [rad s]).
    """

    def __init__(self, controller, reference) -> None:
        self.controller = controller
        self.reference = reference
        self.z = np.zeros(controller.n_internal)
        self._rate = np.zeros(controller.n_internal)

    def command(self, t: float, q: NDArray[np.float64], dq: NDArray[np.float64]) -> NDArray[np.float64]:
        """The torque [N m], shape (n,), from the state sampled at `t` [s]; stores the internal state's rate.

        Parameters
        ----------
        t : float
            Sample time [s].
        q, dq : ndarray, shape (n,)
            Measured joint angles [rad] and rates [rad/s].

        Returns
        -------
        tau : ndarray, shape (n,)
        """
        ref = self.reference(t)
        tau = np.asarray(self.controller.torque(t, q, dq, ref, self.z), dtype=float)
        if self.z.size:
            self._rate = np.asarray(self.controller.internal_rate(t, q, dq, ref, self.z), dtype=float)
        return tau

    def advance(self, h: float) -> None:
        """Advance the internal state over one held period: ``z += h * rate``.

        Parameters
        ----------
        h : float
            The period [s].
        """
        if self.z.size:
            self.z = self.z + h * self._rate

    def reset(self) -> None:
        """Restart the internal state from zero."""
        self.z = np.zeros_like(self.z)
        self._rate = np.zeros_like(self._rate)


def _nonnegative(value, name: str, *, positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SmarthandError(f"`{name}` must be a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise SmarthandError(f"`{name}` must be finite and {'> 0' if positive else '>= 0'}, got {value!r}")
    return v


@dataclass(frozen=True)
class GripParameters:
    r"""The grasp controller's contact law and switching (see the module docstring).

    Attributes
    ----------
    grip_force : float
        Normal force set-point of each finger [N], >= 0 (default 1 N).
    stiffness : float
        Tangential stiffness :math:`K_t` [N/m], >= 0 (default 2000).
    damping : float
        Task-space damping :math:`D` [N s/m], >= 0 (default 2).
    ramp : float
        Time over which the force set-point ramps up after the switch [s], >= 0 (default 50 ms).
    force_on : float
        Normal force above which contact is detected [N], > 0 (default 1 mN).
    force_off : float
        Normal force below which contact is lost [N], >= 0 and < `force_on` (default 0.2 mN).
    dwell : float
        How long a switching condition must hold [s], >= 0 (default 5 ms).
    force_gain : float or None
        Integral gain of an optional force loop [1/s], >= 0: the set-point is corrected by
        :math:`k_F \int (F_d - F_n)\,dt`. Default None: `simulate_grasp` chooses per finger, 20 1/s where the
        contact's normal leaves the range of the fingertip's motion (`FingerGrasp.reach` < 0.99: a planar
        finger pressing a surface that is not square to its plane, where the feed-forward :math:`F_d n` leaves
        the normal force undetermined and friction takes part of it — measured on the five-finger lateral pinch:
        0.38 N for 1 N without the loop, 1.000 N with it), else 0 (off: on the paper's pinch, whose normals lie
        in the fingers' plane, 20 1/s settles the forces on 1.0000 N but cancels the damping along the grip
        axis, and the pinched object drifted 3.6 mm in 2 s). Used directly, None is off.
    normal_stiffness : float
        A weak stiffness :math:`K_n` along the normal about the latched point [N/m], >= 0 (default 20): it
        restores the pinch's common mode (both fingers and the object moving together along the grip axis,
        otherwise neutral). Without it the fingers' 0.7 mN force difference (the pad friction's moment about the
        fingertip point) drifted the object 0.35 mm/s; with it the grip force departs from :math:`F_d` by
        :math:`K_n` times the normal motion since the latch (20 mN/mm).
    """

    grip_force: float = 1.0
    stiffness: float = 2000.0
    damping: float = 2.0
    ramp: float = 0.05
    force_on: float = 1e-3
    force_off: float = 2e-4
    dwell: float = 5e-3
    force_gain: float | None = None
    normal_stiffness: float = 20.0

    def __post_init__(self) -> None:
        for name in (
            "grip_force",
            "stiffness",
            "damping",
            "ramp",
            "force_off",
            "dwell",
            "normal_stiffness",
        ):
            object.__setattr__(self, name, _nonnegative(getattr(self, name), name))
        object.__setattr__(self, "force_on", _nonnegative(self.force_on, "force_on", positive=True))
        if self.force_gain is not None:
            object.__setattr__(self, "force_gain", _nonnegative(self.force_gain, "force_gain"))
        if not self.force_off < self.force_on:
            raise SmarthandError(
                f"`force_off` must be < `force_on` (hysteresis), got {self.force_off!r} >= {self.force_on!r} N"
            )


class GraspController:
    """One finger's grasp controller: `SampledLaw` in approach, the force-regulating impedance in contact.

    Parameters
    ----------
    finger : SpatialFinger
        The finger's model (the contact law's :math:`b` and :math:`J`).
    gravity : array_like, shape (3,)
        Gravity in the finger's base frame [m/s^2].
    approach : SampledLaw
        The paper's law on the approach reference.
    normal : array_like, shape (3,)
        The inward contact normal in the finger's base frame (normalised here).
    parameters : GripParameters, optional
    regulated : bool
        Whether the finger switches to the force-regulating contact law (default); false: a support finger (a
        lateral pinch's index), which stays in the approach phase, its law holding the reference's posture.

    Attributes
    ----------
    phase : str
        The current phase, one of `PHASES`.
    switches : list of tuple (float, str)
        ``(t, phase)`` at every switch [s], starting with ``(t0, "approach")``.
    """

    def __init__(self, finger: SpatialFinger, gravity: ArrayLike, approach: SampledLaw, normal: ArrayLike,
                 parameters: GripParameters | None = None, regulated: bool = True) -> None:  # fmt: skip
        if not isinstance(finger, SpatialFinger):
            raise SmarthandError(f"`finger` must be a SpatialFinger, got {type(finger).__name__}")
        n = np.asarray(normal, dtype=float).reshape(3)
        norm = float(np.linalg.norm(n))
        if not norm > 0:
            raise SmarthandError(f"`normal` must be a nonzero vector, got {n.tolist()}")
        self.finger = finger
        self.gravity = np.asarray(gravity, dtype=float).reshape(3)
        check_finite(self.gravity, "gravity")
        self.approach = approach
        self.normal = n / norm
        self.parameters = GripParameters() if parameters is None else parameters
        self.regulated = bool(regulated)
        self.phase = "approach"
        self.switches: list[tuple[float, str]] = []
        self._timer = 0.0
        self._since = 0.0
        self._latched = np.zeros(3)
        self._force_integral = 0.0
        self._force_error = 0.0
        self._kinematics = FingertipKinematics(finger)
        # the bias b = C dq + G: the compiled RNEA at rest acceleration on the finger's model, called directly
        # (`smarthand.dynamics.spatial_bias` without its per-call checks; command checks the shapes)
        self._model = spatial_model(finger).arrays
        self._rest = np.zeros(finger.n_joints)

    def _switch(self, t: float, phase: str, q) -> None:
        self.phase = phase
        self.switches.append((t, phase))
        self._timer = 0.0
        self._since = t
        self._force_integral = 0.0
        self._force_error = 0.0
        if phase == "contact":
            self._latched = fingertip_position(self.finger, q)
        else:
            self.approach.reset()

    def force_set_point(self, t: float) -> float:
        """The commanded normal force at `t` [N]: ramping up after the last switch to contact, 0 in approach.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        float
        """
        if self.phase != "contact":
            return 0.0
        p = self.parameters
        return p.grip_force if p.ramp == 0 else p.grip_force * min(1.0, (t - self._since) / p.ramp)

    def command(self, t: float, q: NDArray[np.float64], dq: NDArray[np.float64], normal_force: float,
                h: float) -> NDArray[np.float64]:  # fmt: skip
        """Update the phase from the measured normal force, and return the torque to hold over the period.

        Parameters
        ----------
        t : float
            Sample time [s].
        q, dq : ndarray, shape (n,)
            Measured joint angles [rad] and rates [rad/s].
        normal_force : float
            Measured normal force of the finger on the object [N], >= 0.
        h : float
            The control period [s] (the dwell counts periods).

        Returns
        -------
        tau : ndarray, shape (n,)
            [N m].
        """
        p = self.parameters
        if not self.switches:
            self.switches.append((t, self.phase))
            self._since = t
        leaving = self.regulated and (
            normal_force >= p.force_on if self.phase == "approach" else normal_force < p.force_off
        )
        self._timer = self._timer + h if leaving else 0.0
        if leaving and self._timer >= p.dwell - 1e-12:
            self._switch(t, "contact" if self.phase == "approach" else "approach", q)
        if self.phase == "approach":
            return self.approach.command(t, q, dq)
        q, dq = np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(dq, dtype=float)
        shape = self._rest.shape
        if q.shape != shape or dq.shape != shape:
            raise SmarthandError(f"`q` and `dq` must have shape {shape}, got {q.shape} and {dq.shape}")
        b = np.empty(shape)
        spatial_kernels().rnea_kernel(*self._model, q, dq, self._rest, self.gravity, b)
        x, J = self._kinematics.evaluate(q)
        n = self.normal
        offset = x - self._latched
        along = float(n @ offset)
        tangential = offset - n * along
        F_d = self.force_set_point(t)
        self._force_error = F_d - normal_force
        F = F_d + (p.force_gain or 0.0) * self._force_integral
        f = (F - p.normal_stiffness * along) * n - p.stiffness * tangential - p.damping * (J @ dq)
        return b + J.T @ f

    def advance(self, h: float) -> None:
        """Advance the approach law's internal state over one period `h` [s] (only while approaching).

        Parameters
        ----------
        h : float
            The period [s].
        """
        if self.phase == "approach":
            self.approach.advance(h)
        else:
            self._force_integral += h * self._force_error
