r"""Inverse kinematics by ANFIS networks (section 2.2 of the paper): `ANFISIK`.

`ANFISIK` trains one `~smarthand.learning.ANFISRegressor` per independent
coordinate of a finger on forward-kinematics samples of its joint-limited box,
and is registered as the inverse-kinematics method ``"anfis"``.

A solver is saved as an ``.npz`` archive of format ``"smarthand-anfis-ik"``
(see `smarthand.learning.anfis_format`): its metadata hold the finger's
parameters, the input transform, the reference angle and each network's
record, its arrays those of the networks, named ``model0.coef``,
``model1.coef``, and so on.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smarthand import _limits
from smarthand._validation import SmarthandError, as_array
from smarthand.kinematics.forward import forward_kinematics
from smarthand.kinematics.ik.base import IKResult, PathIndependent, make_result, register_ik_method
from smarthand.learning import ANFISRegressor
from smarthand.learning.anfis import consequent_count
from smarthand.learning.anfis_format import PathLike, read_archive, write_archive
from smarthand.models.finger import Finger

__all__ = [
    "ANFISIK",
    "ANFISRegressor",  # re-exported: the networks of an `ANFISIK` (its home is `smarthand.learning`)
    "IK_INPUTS",
    "IK_TOLERANCE",
    "TrainingReport",
    "fit_ik_anfis",
]

#: Input transforms of the fingertip position offered by `ANFISIK` (see its docstring).
IK_INPUTS = ("cartesian", "polar", "stretch")

#: Default position tolerance of `ANFISIK` [m]: the ANFIS accuracy reported by the paper (section 2.2.2).
IK_TOLERANCE = 1e-4

#: The ``format`` field of an archive written by `ANFISIK.save`.
_FORMAT_IK = "smarthand-anfis-ik"


def _reference_angle(finger: Finger) -> float:
    """Direction [rad] of the fingertip, seen from the base, at the centre of the joint-limited box."""
    box = finger.independent_limits
    box = np.where(np.isfinite(box), box, np.sign(box) * np.pi)
    p = forward_kinematics(finger, finger.coupling_matrix @ box.mean(axis=1)) - np.asarray(finger.base)
    return float(np.arctan2(p[1], p[0]))


def _ik_features(finger: Finger, inputs: str, phi0: float, targets: NDArray[np.float64]) -> NDArray[np.float64]:
    """The network inputs, shape (m, 2), of fingertip targets, shape (m, 2) [m]; see `ANFISIK`."""
    dx, dy = (targets - np.asarray(finger.base)).T
    if inputs == "cartesian":
        return np.column_stack([dx, dy])
    r = np.hypot(dx, dy)
    # unwrap the direction around phi0, so that no workspace narrower than 2 pi is cut by the branch of atan2
    phi = phi0 + (np.arctan2(dy, dx) - phi0 + np.pi) % (2 * np.pi) - np.pi
    if inputs == "polar":
        return np.column_stack([r, phi])
    return np.column_stack([np.sqrt(np.maximum(1.0 - r / finger.reach, 0.0)), phi])


#: Finger fields that the inverse kinematics depends on: a saved solver is refused for a finger differing in one.
_KINEMATIC_FIELDS = ("lengths", "joint_limits", "base", "coupling")


def _finger_record(finger: Finger) -> dict[str, Any]:
    """The finger's parameters as JSON values (floats round-trip exactly)."""
    return json.loads(json.dumps(dataclasses.asdict(finger)))


@dataclasses.dataclass(frozen=True)
class TrainingReport:
    """How the hybrid learning of an `ANFISIK`'s networks ended.

    Attributes
    ----------
    success : bool
        Every training error finite and none larger at the end than at the start.
    message : str
    final_rmse : tuple of float
        Last training RMSE of each network [rad].
    epochs : tuple of int
        Epochs run by each network.
    """

    success: bool
    message: str
    final_rmse: tuple[float, ...]
    epochs: tuple[int, ...]


def _check_training_set(n_train: int, n_mfs: Any) -> None:
    """Refuse a training set too small for the networks (they would interpolate it) or too large for memory.

    Checked before any sample is drawn; `n_mfs` that `ANFISRegressor` would refuse are left to it.
    """
    if n_train > _limits.MAX_TRAINING_SAMPLES:
        raise SmarthandError(
            f"`n_train` must be at most {_limits.MAX_TRAINING_SAMPLES} (the limit MAX_TRAINING_SAMPLES), got {n_train}"
        )
    if isinstance(n_mfs, (int, np.integer)) and not isinstance(n_mfs, bool):
        n_mfs = (int(n_mfs),) * 2
    if not (
        isinstance(n_mfs, (tuple, list)) and len(n_mfs) == 2 and all(isinstance(v, (int, np.integer)) for v in n_mfs)
    ):
        return
    consequents = consequent_count(n_mfs)
    rules = consequents // 3
    least = _limits.MIN_SAMPLES_PER_CONSEQUENT * consequents
    if n_train < least:
        raise SmarthandError(
            f"`n_train` must be at least {least} for networks of {rules} rules on 2 inputs (`n_mfs` = "
            f"{tuple(n_mfs)}): {_limits.MIN_SAMPLES_PER_CONSEQUENT} samples per consequent parameter (the limit "
            f"MIN_SAMPLES_PER_CONSEQUENT; with fewer, least squares interpolates the samples), got {n_train}"
        )
    if n_train * consequents > _limits.MAX_DESIGN_ENTRIES:
        raise SmarthandError(
            f"`n_train` must be at most {_limits.MAX_DESIGN_ENTRIES // consequents} for networks of {rules} rules "
            f"on 2 inputs (`n_mfs` = {tuple(n_mfs)}): the design matrix, n_train x {consequents}, may hold "
            f"{_limits.MAX_DESIGN_ENTRIES:.0e} entries (the limit MAX_DESIGN_ENTRIES), got {n_train}"
        )


@register_ik_method("anfis")
class ANFISIK(PathIndependent):
    r"""Inverse kinematics by ANFIS networks, one per independent coordinate.

    Network ``j`` maps the fingertip position to :math:`\theta_j` (the thumb's
    :math:`q_1, q_2`; the index finger's :math:`q_1, q_2`), and
    :math:`q = S\theta` gives the rest (:math:`q_3 = 0.7 q_2`). The training set
    is ``n_train`` seeded uniform samples of :math:`\theta` in
    ``finger.independent_limits`` mapped through `forward_kinematics`, so it
    picks the branch (elbow up for the thumb). Without `models`, the networks
    are trained when the solver is built.

    Parameters
    ----------
    finger : Finger
        A finger with one or two independent coordinates, bounded by the joint
        limits (a planar target fixes at most two).
    n_mfs : int or tuple of int
        Membership functions per input, see `ANFISRegressor`. The default,
        sixteen on the radial input and one on the direction, fits the polar
        inputs: rotating the whole finger by :math:`q_1` about its base gives
        :math:`\theta_1 = \varphi - g(r)` and :math:`\theta_j = h_j(r)` for the
        others, so rules linear in :math:`\varphi` need no partition of it.
    mf : {"gauss", "gbell"}
        Membership family. Gaussians are the default: on the paper's fingers
        they were three orders of magnitude more accurate than bells at the same cost.
    epochs : int
        Epochs of hybrid learning per network.
    n_train : int
        Number of training samples: at least two per consequent parameter of a network
        (`smarthand._limits.MIN_SAMPLES_PER_CONSEQUENT`: 96 for the default 16 x 1 rules on 2 inputs), at most
        `smarthand._limits.MAX_TRAINING_SAMPLES` and `smarthand._limits.MAX_DESIGN_ENTRIES` / consequents.
    inputs : {"stretch", "polar", "cartesian"}
        Transform of the target :math:`(x, y)`, relative to the base, fed to the
        networks: ``"cartesian"`` is :math:`(x, y)`; ``"polar"`` is
        :math:`(r, \varphi)`, the distance and direction of the target;
        ``"stretch"`` is :math:`(\sqrt{1 - r/L}, \varphi)` with
        :math:`L` = ``finger.reach``. The direction is unwrapped around that of
        the centre of the joint box. In polar coordinates the rotation of the
        whole finger by :math:`q_1` is the linear term :math:`\varphi`, and
        :math:`\sqrt{1 - r/L}` unfolds the square-root singularity of the
        inverse map at the stretched finger (:math:`r \to L`, where
        :math:`\partial q/\partial r \to \infty`), which makes the map smooth.
    rng : numpy.random.Generator, int or None
        Seed of the training samples.
    models : sequence of ANFISRegressor, optional
        Fitted networks (``finger.n_independent`` of them, two inputs each,
        trained on the same `inputs`); skips training.
    tolerance : float
        Position tolerance [m] of `IKResult.reachable`.
    callback : callable, optional
        ``callback(coordinate, epoch, train_error, check_error)`` after each
        epoch of each network; returning True stops that network's training.

    Attributes
    ----------
    models : list of ANFISRegressor
    phi0 : float
        Direction [rad] around which the target direction is unwrapped.

    Notes
    -----
    With the defaults, on 10 000 held-out targets drawn uniformly over the
    joint-limited box, the fingertip error was 1.0e-12 m RMS (max 4.7e-12 m)
    for the paper's thumb and 2.4e-10 m RMS (max 1.3e-9 m) for its index
    finger, every answer within the joint limits, after 0.3 s of training
    per finger on one core. The paper reports 1e-4 m for its ANFIS.
    """

    name = "anfis"

    def __init__(
        self,
        finger: Finger,
        *,
        n_mfs: int | tuple[int, ...] = (16, 1),
        mf: str = "gauss",
        epochs: int = 50,
        n_train: int = 2000,
        inputs: str = "stretch",
        rng: np.random.Generator | int | None = 0,
        models: Sequence[ANFISRegressor] | None = None,
        tolerance: float = IK_TOLERANCE,
        callback: Callable[[int, int, float, float], bool | None] | None = None,
    ):
        if inputs not in IK_INPUTS:
            raise SmarthandError(f"`inputs` must be one of {list(IK_INPUTS)}, got {inputs!r}")
        if not (isinstance(tolerance, (int, float)) and tolerance > 0):
            raise SmarthandError(f"`tolerance` must be a number > 0 [m], got {tolerance!r}")
        self.finger = finger
        self.inputs = inputs
        self.tolerance = float(tolerance)
        self.phi0 = _reference_angle(finger)
        k = finger.n_independent
        if k > 2:
            raise SmarthandError(
                f"ANFIS inverse kinematics needs at most 2 independent coordinates (a planar target fixes 2); "
                f"finger {finger.name!r} has {k}: couple its joints or use 'newton'"
            )
        if models is None:
            if not isinstance(n_train, (int, np.integer)) or isinstance(n_train, bool) or n_train < 1:
                raise SmarthandError(f"`n_train` must be a positive int, got {n_train!r}")
            _check_training_set(int(n_train), n_mfs)
            box = finger.independent_limits
            if not np.all(np.isfinite(box)):
                raise SmarthandError(
                    f"finger {finger.name!r} has an unbounded independent coordinate: ANFIS needs a bounded box"
                )
            theta = np.random.default_rng(rng).uniform(box[:, 0], box[:, 1], size=(int(n_train), k))
            F = self.features(forward_kinematics(finger, theta @ finger.coupling_matrix.T))
            models = []
            for j in range(k):
                cb = None if callback is None else (lambda e, t, c, j=j: callback(j, e, t, c))
                model = ANFISRegressor(n_mfs=n_mfs, mf=mf, epochs=epochs)
                models.append(model.fit(F, theta[:, j], callback=cb))
        models = list(models)
        if len(models) != k:
            raise SmarthandError(f"`models` must hold {k} networks (one per independent coordinate), got {len(models)}")
        for j, model in enumerate(models):
            if not isinstance(model, ANFISRegressor):
                raise SmarthandError(f"`models[{j}]` must be an ANFISRegressor, got {type(model).__name__}")
            model._check_fitted()
            if model.n_features_in_ != 2:
                raise SmarthandError(f"`models[{j}]` must take 2 inputs, got {model.n_features_in_}")
        self.models = models

    @property
    def training(self) -> TrainingReport:
        """How the networks' hybrid learning ended (from their error histories)."""
        final = tuple(float(m.train_error_[-1]) for m in self.models)
        first = tuple(float(m.train_error_[0]) for m in self.models)
        finite = all(np.all(np.isfinite(m.train_error_)) for m in self.models)
        diverged = [j for j, (a, b) in enumerate(zip(first, final)) if not b <= a]
        if not finite:
            msg = "training produced a non-finite error"
        elif diverged:
            msg = f"training error grew over the epochs for network(s) {diverged}"
        else:
            msg = "training converged: final RMSE " + ", ".join(f"{v:.3g}" for v in final) + " rad"
        return TrainingReport(
            success=finite and not diverged,
            message=msg,
            final_rmse=final,
            epochs=tuple(len(m.train_error_) for m in self.models),
        )

    def features(self, targets: ArrayLike) -> NDArray[np.float64]:
        """Network inputs of fingertip targets.

        Parameters
        ----------
        targets : array_like, shape (m, 2)
            Fingertip positions [m].

        Returns
        -------
        features : ndarray, shape (m, 2)
            See `inputs`.
        """
        return _ik_features(self.finger, self.inputs, self.phi0, as_array(targets, "targets", (None, 2)))

    def solve(self, targets: NDArray[np.float64], *, initial: NDArray[np.float64] | None = None) -> IKResult:
        """Joint angles predicted by the networks; nothing is clipped, `IKResult` flags misses.

        Parameters
        ----------
        targets : ndarray, shape (m, 2)
            Fingertip positions [m].
        initial : ndarray, shape (m, n), optional
            Ignored (the networks are not iterative).

        Returns
        -------
        IKResult
            Joint angles ``q = S theta``, shape (m, n) [rad].
        """
        targets = as_array(targets, "targets", (None, 2))
        F = self.features(targets)
        theta = np.column_stack([model.predict(F) for model in self.models])
        return make_result(self.finger, targets, theta @ self.finger.coupling_matrix.T, self.name, self.tolerance)

    def save(self, path: PathLike) -> None:
        """Write the networks, the input transform and the finger's parameters (format ``smarthand-anfis-ik``).

        Parameters
        ----------
        path : str, path-like or binary file
            Where the ``.npz`` archive goes; `load` reads it back.
        """
        meta: dict[str, Any] = {
            "finger": _finger_record(self.finger),
            "inputs": self.inputs,
            "phi0": self.phi0,
            "models": [],
        }
        arrays: dict[str, NDArray] = {}
        for j, model in enumerate(self.models):
            m_meta, m_arrays = model._to_arrays(f"model{j}.")
            meta["models"].append(m_meta)
            arrays.update(m_arrays)
        write_archive(path, _FORMAT_IK, meta, arrays)

    @classmethod
    def load(cls, path: PathLike, finger: Finger | None = None, *, tolerance: float = IK_TOLERANCE) -> ANFISIK:
        """Read a solver written by `save`.

        Parameters
        ----------
        path : str, path-like or binary file
        finger : Finger, optional
            The finger the solver is for; its kinematic parameters (lengths,
            joint limits, base, coupling) must be those recorded in the file.
            Default: the recorded finger.
        tolerance : float
            Position tolerance [m] of the results.

        Raises
        ------
        SmarthandError
            If the file is unreadable, of another format or version, or was
            trained for another finger than `finger`.
        """
        meta, data, where = read_archive(path, _FORMAT_IK)
        try:
            record = meta["finger"]
            recorded = Finger(**record)
            inputs, phi0, model_meta = meta["inputs"], float(meta["phi0"]), list(meta["models"])
        except (KeyError, TypeError, ValueError) as exc:
            raise SmarthandError(f"{where} is corrupt: missing or invalid entry {exc}") from None
        given = None if finger is None else _finger_record(finger)
        diff = [] if given is None else [k for k in _KINEMATIC_FIELDS if given[k] != _finger_record(recorded)[k]]
        if finger is None:
            finger = recorded
        elif diff:
            raise SmarthandError(
                f"{where} was trained for finger {record.get('name')!r}, whose kinematic parameters differ "
                f"from those of `finger` {finger.name!r} in {diff}"
            )
        models = [ANFISRegressor._from_arrays(mm, data, f"model{j}.", where) for j, mm in enumerate(model_meta)]
        if inputs not in IK_INPUTS:
            raise SmarthandError(f"{where} is corrupt: unknown input transform {inputs!r}")
        solver = cls(finger, inputs=inputs, models=models, tolerance=tolerance)
        if solver.phi0 != phi0:
            raise SmarthandError(f"{where} is corrupt: reference angle {phi0} differs from the finger's {solver.phi0}")
        return solver


def fit_ik_anfis(
    finger: Finger,
    *,
    n_mfs: int | tuple[int, ...] = (16, 1),
    mf: str = "gauss",
    epochs: int = 50,
    n_train: int = 2000,
    inputs: str = "stretch",
    rng: np.random.Generator | int | None = 0,
    tolerance: float = IK_TOLERANCE,
    callback: Callable[[int, int, float, float], bool | None] | None = None,
) -> ANFISIK:
    """Train ANFIS inverse kinematics for `finger`: ``ANFISIK(finger, ...)`` with the same options.

    Parameters
    ----------
    finger : Finger
        A finger with one or two independent coordinates, bounded by the joint limits.
    n_mfs : int or tuple of int
        Membership functions per network input (radial, direction); see `ANFISIK`.
    mf : {"gauss", "gbell"}
        Membership family.
    epochs : int
        Epochs of hybrid learning per network.
    n_train : int
        Number of training samples, drawn uniformly over ``finger.independent_limits``.
    inputs : {"stretch", "polar", "cartesian"}
        Transform of the target, relative to the base, fed to the networks; see `ANFISIK`.
    rng : numpy.random.Generator, int or None
        Seed of the training samples.
    tolerance : float
        Position tolerance [m] of `IKResult.reachable`.
    callback : callable, optional
        ``callback(coordinate, epoch, train_error, check_error)`` after each epoch of each network;
        returning True stops that network's training.

    Returns
    -------
    ANFISIK
        The trained solver; ``solver.models[j].train_error_`` holds the
        training RMSE history of coordinate ``j`` [rad].
    """
    return ANFISIK(
        finger,
        n_mfs=n_mfs,
        mf=mf,
        epochs=epochs,
        n_train=n_train,
        inputs=inputs,
        rng=rng,
        tolerance=tolerance,
        callback=callback,
    )
