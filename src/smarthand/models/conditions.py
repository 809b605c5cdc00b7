"""Realistic operating conditions: what separates a real hand from the paper's ideal simulation.

The paper simulates a perfect model, noise-free, with unlimited torque. Each
condition below is a scenario option (``[conditions.*]`` in the scenario
file); the defaults are the paper's ideal conditions, so a scenario that sets
none of them runs exactly as before.

* `ModelError`: the simulated plant differs from the model the controller
  linearizes with: each plant parameter is the model's times ``1 + error``.
* `SensorNoise`: white Gaussian noise on the measured ``q`` and ``dq``, one draw
  per control sample.
* `Actuator`: torque limits (saturation) and rate limits on every joint.
* `Disturbance`: a torque :math:`d(t) = d_0 + A \\sin(2\\pi f t)` added to every joint's actuator torque.
* `Sampling`: sampled-data control at a rate, with a delay from sample to actuator.

Noise, rate limits and delays act on samples, so they need sampled-data
control (``Sampling.rate > 0``); saturation and disturbances apply to the
continuous-time law too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from smarthand._limits import MAX_RATE  # highest control rate accepted [Hz]
from smarthand._validation import SmarthandError
from smarthand.models.finger import Finger
from smarthand.models.spatial import SpatialFinger

__all__ = ["Actuator", "Conditions", "Disturbance", "ModelError", "Sampling", "SensorNoise", "plant_finger"]


def _real(obj, name: str, *, low: float | None = None, strict: bool = False, allow_inf: bool = False) -> None:
    value = getattr(obj, name)
    where = f"{obj._section}.{name}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SmarthandError(f"{where}: must be a number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:
        raise SmarthandError(f"{where}: must be a finite number, got an integer of {len(str(value))} digits") from None
    if math.isnan(number) or (math.isinf(number) and not (allow_inf and number > 0)):
        raise SmarthandError(f"{where}: must be finite{' or inf' if allow_inf else ''}, got {value!r}")
    if low is not None and (number <= low if strict else number < low):
        raise SmarthandError(f"{where}: must be {'>' if strict else '>='} {low:g}, got {value!r}")
    object.__setattr__(obj, name, number)


@dataclass(frozen=True)
class ModelError:
    """Relative error of the plant against the controller's model: plant value = model value x (1 + error).

    Attributes
    ----------
    mass, inertia, length, com : float
        Applied to every link's mass, inertia about its centre of mass, length
        and centre-of-mass distance; each > -1 (0: the plant is the model).
    """

    mass: float = 0.0
    inertia: float = 0.0
    length: float = 0.0
    com: float = 0.0
    _section = "conditions.model"

    def __post_init__(self) -> None:
        for f in fields(self):
            _real(self, f.name, low=-1.0, strict=True)

    @property
    def active(self) -> bool:
        return any(getattr(self, f.name) != 0.0 for f in fields(self))


@dataclass(frozen=True)
class SensorNoise:
    """White Gaussian measurement noise, drawn once per control sample.

    Attributes
    ----------
    q_noise : float
        Standard deviation on each measured joint angle [rad], >= 0.
    dq_noise : float
        Standard deviation on each measured joint rate [rad/s], >= 0.
    seed : int
        Seed of the noise, in [0, 2**32).
    """

    q_noise: float = 0.0
    dq_noise: float = 0.0
    seed: int = 0
    _section = "conditions.sensor"

    def __post_init__(self) -> None:
        _real(self, "q_noise", low=0.0)
        _real(self, "dq_noise", low=0.0)
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**32:
            raise SmarthandError(f"conditions.sensor.seed: must be an integer in [0, 2**32), got {s!r}")

    @property
    def active(self) -> bool:
        return self.q_noise > 0.0 or self.dq_noise > 0.0


@dataclass(frozen=True)
class Actuator:
    """Limits of every joint's actuator.

    Attributes
    ----------
    torque_limit : float
        :math:`|\\tau| \\le` this [N m], > 0; ``inf``: none.
    rate_limit : float
        :math:`|\\dot\\tau| \\le` this [N m/s], > 0; ``inf``: none.
    """

    torque_limit: float = math.inf
    rate_limit: float = math.inf
    _section = "conditions.actuator"

    def __post_init__(self) -> None:
        _real(self, "torque_limit", low=0.0, strict=True, allow_inf=True)
        _real(self, "rate_limit", low=0.0, strict=True, allow_inf=True)


@dataclass(frozen=True)
class Disturbance:
    """A torque :math:`d(t) = d_0 + A \\sin(2 \\pi f t)` added to every joint's actuator torque.

    Attributes
    ----------
    constant : float
        :math:`d_0` [N m].
    amplitude : float
        :math:`A` [N m], >= 0.
    frequency : float
        :math:`f` [Hz], >= 0.
    """

    constant: float = 0.0
    amplitude: float = 0.0
    frequency: float = 0.0
    _section = "conditions.disturbance"

    def __post_init__(self) -> None:
        _real(self, "constant")
        _real(self, "amplitude", low=0.0)
        _real(self, "frequency", low=0.0)


@dataclass(frozen=True)
class Sampling:
    """Sampled-data control: measure, compute and command at `rate`; the command reaches the actuator `delay` later.

    Attributes
    ----------
    rate : float
        Control rate [Hz], >= 0; 0: a continuous-time controller.
    delay : float
        Time from sample to actuator [s], >= 0.
    """

    rate: float = 0.0
    delay: float = 0.0
    _section = "conditions.control"

    def __post_init__(self) -> None:
        _real(self, "rate", low=0.0)
        _real(self, "delay", low=0.0)
        if self.rate > MAX_RATE:
            raise SmarthandError(f"conditions.control.rate: must be at most {MAX_RATE:g} Hz, got {self.rate!r}")

    @property
    def period(self) -> float:
        """Control period [s]; 0 for continuous-time control."""
        return 1.0 / self.rate if self.rate > 0 else 0.0


@dataclass(frozen=True)
class Conditions:
    """All realistic conditions of a run; the defaults are the paper's ideal ones.

    Raises
    ------
    SmarthandError
        If noise, a rate limit or a delay is asked for without sampled-data control.
    """

    model: ModelError = field(default_factory=ModelError)
    sensor: SensorNoise = field(default_factory=SensorNoise)
    actuator: Actuator = field(default_factory=Actuator)
    disturbance: Disturbance = field(default_factory=Disturbance)
    control: Sampling = field(default_factory=Sampling)

    def __post_init__(self) -> None:
        if self.control.rate > 0:
            return
        need = (
            ("sensor.q_noise", self.sensor.q_noise, 0.0),
            ("sensor.dq_noise", self.sensor.dq_noise, 0.0),
            ("actuator.rate_limit", self.actuator.rate_limit, math.inf),
            ("control.delay", self.control.delay, 0.0),
        )
        for name, value, off in need:
            if value != off:
                raise SmarthandError(
                    f"conditions.{name}: acts on control samples, so it needs sampled-data control "
                    f"(conditions.control.rate > 0 Hz); got {value!r} with conditions.control.rate = 0"
                )

    @property
    def ideal(self) -> bool:
        """Whether these are the paper's conditions (no condition set)."""
        return self == Conditions()


def plant_finger(finger: Finger | SpatialFinger, error: ModelError) -> Finger | SpatialFinger:
    """The plant of a controller model `finger` under `error`: every mass, inertia, length, com x (1 + error).

    For a `SpatialFinger`, "length" is each link's extent: the origins of joints 2..n and the tip (the first
    joint's origin places the chain on its base and is kept, like a planar finger's ``base``); "com" is
    each link's centre of mass, and "inertia" each inertia tensor about it.

    Parameters
    ----------
    finger : Finger or SpatialFinger
    error : ModelError

    Returns
    -------
    Finger or SpatialFinger
        Same name, limits, base, axes and coupling.
    """

    def scaled(values, e):
        return tuple(v * (1.0 + e) for v in values)

    if isinstance(finger, SpatialFinger):
        joints = finger.joints[:1] + tuple(replace(j, xyz=scaled(j.xyz, error.length)) for j in finger.joints[1:])
        links = tuple(
            replace(
                lk,
                mass=lk.mass * (1.0 + error.mass),
                com=scaled(lk.com, error.com),
                inertia=tuple(scaled(row, error.inertia) for row in lk.inertia),
            )
            for lk in finger.links
        )
        return replace(finger, joints=joints, links=links, tip=scaled(finger.tip, error.length))
    return replace(
        finger,
        masses=scaled(finger.masses, error.mass),
        inertias=scaled(finger.inertias, error.inertia),
        lengths=scaled(finger.lengths, error.length),
        com=scaled(finger.com, error.com),
    )
