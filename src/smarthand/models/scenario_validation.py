"""Building a `Scenario` from a mapping: merging it over the defaults and checking every section.

`scenario_from_dict` merges a (partial) mapping, as read from TOML, over the paper's scenario
(``data/paper.toml``, which also defines every key a scenario has) and checks every value. It reports every
problem found at once, each with its key path (``fingers.index.masses[1]``), the value and what was
expected, in one `ScenarioError`.

Each section has its checking function (`_times`, `_finger`, `_lqr`, `_ik`, `_pid_gains`, `_joint_gains`,
`_pid_tuning`, `_conditions`); each appends ``"key: message"`` lines to a `_Checker` and returns a usable
value, so that one bad value does not hide the others.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import tomllib
from functools import lru_cache
from importlib import resources
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from smarthand import _limits
from smarthand._limits import MAX_ABS_TIME, MAX_SAMPLES
from smarthand._validation import SmarthandError
from smarthand.models.conditions import (
    Actuator,
    Conditions,
    Disturbance,
    ModelError,
    Sampling,
    SensorNoise,
    plant_finger,
)
from smarthand.models.finger import Finger
from smarthand.models.mjcf import CONES, INTEGRATORS, MujocoSettings
from smarthand.models.scenario import (
    FingerSetup,
    JointGains,
    LQRWeights,
    PathSpec,
    PIDGains,
    PIDTuning,
    Scenario,
    ScenarioError,
)

if TYPE_CHECKING:
    from smarthand.models.hand_presets import HandPreset

__all__ = ["ATOL_RANGE", "MAX_ABS_TIME", "MAX_SAMPLES", "RTOL_RANGE", "SCHEMA_VERSION", "scenario_from_dict"]

#: Version of the scenario format; a mapping must state this one (the defaults do).
SCHEMA_VERSION = 1

# MAX_ABS_TIME (largest |time| [s]) and MAX_SAMPLES (output samples of one run) live in `smarthand._limits`.
#: Admissible integrator tolerances.
RTOL_RANGE = (1e-13, 0.1)
ATOL_RANGE = (1e-20, 1.0)
#: Rules for the options of the inverse-kinematics methods (``[ik.<method>]``): the kind, the minimum and the
#: name of the limit in `smarthand._limits` (None: no upper limit); they mirror the solvers' own checks so that
#: a bad option is refused before any work starts.
_IK_OPTIONS: dict[str, tuple[str, Any, str | None]] = {
    "seed": ("int", 0, None),
    "n_train": ("int", 1, "MAX_TRAINING_SAMPLES"),
    "epochs": ("int", 1, "MAX_EPOCHS"),
    "popsize": ("int", 1, "MAX_POPSIZE"),
    "maxiter": ("int", 1, "MAX_GENERATIONS"),
    "n_mfs": ("ints", 1, "MAX_ANFIS_RULES"),
    "mf": ("choice", ("gauss", "gbell"), None),
    "inputs": ("choice", ("stretch", "polar", "cartesian"), None),
}


@lru_cache(maxsize=1)
def _default_mapping() -> dict[str, Any]:
    """Every key a scenario has, with its default: the paper's scenario (``data/paper.toml``; not to be modified)."""
    return tomllib.loads(resources.files("smarthand.models").joinpath("data/paper.toml").read_text(encoding="utf-8"))


def _merge(base: dict, override: dict, path: str, errors: list[str]) -> dict:
    """Deep-merge `override` into a copy of `base`; unknown keys are errors."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        where = f"{path}.{key}" if path else key
        if key not in base:
            hint = difflib.get_close_matches(key, list(base), n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else f"; expected one of {sorted(base)}"
            errors.append(f"{where}: unknown key{extra}")
        elif isinstance(base[key], dict):
            if not isinstance(value, dict):
                errors.append(f"{where}: must be a table, got {value!r}")
            else:
                out[key] = _merge(base[key], value, where, errors)
        else:
            out[key] = value
    return out


# --- validation helpers: each appends "key: message" and returns a usable value ----


def _short(value: Any) -> str:
    """`repr` of a value, cut to one readable line."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _Checker:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def fail(self, where: str, msg: str) -> None:
        self.errors.append(f"{where}: {msg}")

    def number(self, value: Any, where: str, *, positive: bool = False, nonnegative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(where, f"must be a number, got {_short(value)}")
            return math.nan
        try:
            v = float(value)
        except OverflowError:
            self.fail(where, f"must be a finite number, got an integer of {len(str(value))} digits")
            return math.nan
        if not math.isfinite(v):
            self.fail(where, f"must be finite, got {value!r}")
        elif positive and v <= 0:
            self.fail(where, f"must be > 0, got {value!r}")
        elif nonnegative and v < 0:
            self.fail(where, f"must be >= 0, got {value!r}")
        return v

    def integer(self, value: Any, where: str, *, minimum: int, limit: str | None = None) -> int:
        """`value` if it is an integer >= `minimum` and at most the `smarthand._limits` constant named `limit`."""
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            self.fail(where, f"must be an integer >= {minimum}, got {_short(value)}")
            return minimum
        maximum = None if limit is None else getattr(_limits, limit)
        if maximum is not None and value > maximum:
            self.fail(where, f"must be at most {maximum} (the limit {limit}), got {_short(value)}")
            return minimum
        return value

    def vector(self, value: Any, where: str, n: int | None = None, **kw: bool) -> tuple[float, ...]:
        if not isinstance(value, list):
            self.fail(where, f"must be a list of numbers, got {_short(value)}")
            return tuple([math.nan] * (n or 0))
        if n is not None and len(value) != n:
            self.fail(where, f"must have {n} entries, got {len(value)}")
        return tuple(self.number(v, f"{where}[{i}]", **kw) for i, v in enumerate(value))

    def matrix(self, value: Any, where: str, shape: tuple[int, int]) -> NDArray[np.float64]:
        rows = value if isinstance(value, list) and all(isinstance(r, list) for r in value) else None
        if rows is None or len(rows) != shape[0] or any(len(r) != shape[1] for r in rows):
            got = f"{len(rows)} rows" if rows is not None else repr(value)[:60]
            self.fail(
                where,
                f"must be a {shape[0]}x{shape[1]} matrix (list of {shape[0]} rows of {shape[1]} numbers), got {got}",
            )
            return np.full(shape, np.nan)
        return np.array([[self.number(v, f"{where}[{i}][{j}]") for j, v in enumerate(r)] for i, r in enumerate(rows)])

    def string(self, value: Any, where: str, choices: tuple[str, ...]) -> str:
        if value not in choices:
            self.fail(where, f"must be one of {list(choices)}, got {value!r}")
        return str(value)

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            self.fail(where, f"must be true or false, got {value!r}")
        return bool(value)


def _definiteness(M: NDArray[np.float64]) -> float:
    return float(np.linalg.eigvalsh(0.5 * (M + M.T))[0])


def _check_weight(
    ck: _Checker, M: NDArray[np.float64], where: str, *, definite: bool, allow_indefinite: bool = False
) -> None:
    if not np.all(np.isfinite(M)):
        return
    asym = float(np.max(np.abs(M - M.T)))
    if asym > 1e-12 * max(1.0, float(np.max(np.abs(M)))):
        ck.fail(where, f"must be symmetric; max |M - M'| is {asym:.3g}")
        return
    lam = _definiteness(M)
    if definite and lam <= 0:
        ck.fail(where, f"must be positive definite; its smallest eigenvalue is {lam:.4g}")
    elif not definite and lam < -1e-12 * max(1.0, float(np.max(np.abs(M)))) and not allow_indefinite:
        hint = " (set controllers.lqr.allow_indefinite_q = true to run it anyway)" if where.endswith(".Q") else ""
        ck.fail(where, f"must be positive semidefinite; its smallest eigenvalue is {lam:.4g}{hint}")


def _times(ck: _Checker, sim: dict[str, Any]) -> tuple[float, ...]:
    t0 = ck.number(sim["t0"], "simulation.t0")
    tf = ck.number(sim["tf"], "simulation.tf")
    for key, v in (("t0", t0), ("tf", tf)):
        if math.isfinite(v) and abs(v) > MAX_ABS_TIME:
            ck.fail(f"simulation.{key}", f"must lie in [-{MAX_ABS_TIME:g}, {MAX_ABS_TIME:g}] s, got {v}")
    span_ok = math.isfinite(t0) and math.isfinite(tf) and abs(t0) <= MAX_ABS_TIME and abs(tf) <= MAX_ABS_TIME
    if span_ok and tf <= t0:
        ck.fail("simulation.tf", f"must be greater than simulation.t0 = {t0}, got {tf}")
    dt_out = ck.number(sim["dt_out"], "simulation.dt_out", positive=True)
    if span_ok and tf > t0 and dt_out > 0:
        if dt_out > tf - t0:
            ck.fail("simulation.dt_out", f"must be at most tf - t0 = {tf - t0}, got {dt_out}")
        elif (tf - t0) / dt_out > MAX_SAMPLES:
            ck.fail(
                "simulation.dt_out",
                f"must be at least (tf - t0) / {MAX_SAMPLES:.0e} = "
                f"{(tf - t0) / MAX_SAMPLES:.3g} s (at most {MAX_SAMPLES:.0e} samples), got {dt_out}",
            )
    gravity = ck.number(sim["gravity"], "simulation.gravity", nonnegative=True)
    rtol = ck.number(sim["rtol"], "simulation.rtol", positive=True)
    atol = ck.number(sim["atol"], "simulation.atol", positive=True)
    # SciPy's integrators cannot honour tighter tolerances than these in double precision
    if rtol > 0 and not RTOL_RANGE[0] <= rtol <= RTOL_RANGE[1]:
        ck.fail("simulation.rtol", f"must lie in [{RTOL_RANGE[0]:g}, {RTOL_RANGE[1]:g}], got {rtol}")
    if atol > 0 and not ATOL_RANGE[0] <= atol <= ATOL_RANGE[1]:
        ck.fail("simulation.atol", f"must lie in [{ATOL_RANGE[0]:g}, {ATOL_RANGE[1]:g}] (rad, rad/s), got {atol}")
    return t0, tf, dt_out, gravity, rtol, atol


def _motion(ck: _Checker, where: str, f: dict[str, Any], n: int, d: int) -> tuple:
    """A finger table's initial state, IK method and `d`-dimensional fingertip path (n joints)."""
    q0 = ck.vector(f["initial_q"], f"{where}.initial_q", n)
    dq0 = ck.vector(f["initial_dq"], f"{where}.initial_dq", n)
    ik = f["ik"]
    if not isinstance(ik, str):
        ck.fail(f"{where}.ik", f"must be the name of an inverse-kinematics method, got {_short(ik)}")
    tr = f["trajectory"]
    keys = ("start", "end", "start_velocity", "end_velocity")
    return q0, dq0, ik, PathSpec(*(ck.vector(tr[k], f"{where}.trajectory.{k}", d) for k in keys))


def _finger(ck: _Checker, name: str, f: dict[str, Any]) -> tuple[int, FingerSetup | None]:
    """Check one finger's table; return its number of joints (0 if unknown) and its setup if valid."""
    where = f"fingers.{name}"
    n_errors = len(ck.errors)
    if isinstance(f["lengths"], list) and len(f["lengths"]) > _limits.MAX_LINKS:
        # refused by its size alone: every other key of the finger is sized by it (its LQR weights are 2n x 2n)
        ck.fail(
            f"{where}.lengths",
            f"must list at most {_limits.MAX_LINKS} link lengths (the limit MAX_LINKS), got {len(f['lengths'])}",
        )
        return 0, None
    lengths = ck.vector(f["lengths"], f"{where}.lengths", positive=True)
    n = len(lengths)
    if n == 0:
        if isinstance(f["lengths"], list):
            ck.fail(f"{where}.lengths", "must list at least one link length [m], got []")
        return 0, None
    masses = ck.vector(f["masses"], f"{where}.masses", n, positive=True)
    inertias = ck.vector(f["inertias"], f"{where}.inertias", n, positive=True)
    com = ck.vector(f["com"], f"{where}.com", n, nonnegative=True)
    for i, (c, L) in enumerate(zip(com, lengths)):
        if c > L:
            ck.fail(f"{where}.com[{i}]", f"must lie on the link, in [0, {L}] m, got {c}")
    lim_raw = f["joint_limits_deg"]
    limits = []
    if not isinstance(lim_raw, list) or len(lim_raw) != n:
        ck.fail(f"{where}.joint_limits_deg", f"must be a list of {n} [lower, upper] pairs, got {_short(lim_raw)}")
    else:
        for i, pair in enumerate(lim_raw):
            lo, hi = (ck.vector(pair, f"{where}.joint_limits_deg[{i}]", 2) + (math.nan, math.nan))[:2]
            if lo >= hi:
                ck.fail(f"{where}.joint_limits_deg[{i}]", f"must have lower < upper, got [{lo}, {hi}]")
            limits.append((math.radians(lo), math.radians(hi)))
    base_xy = ck.vector(f["base"], f"{where}.base", 2)
    coupling = None
    if "coupling" in f:
        c_raw = f["coupling"]
        k = len(c_raw[0]) if isinstance(c_raw, list) and c_raw and isinstance(c_raw[0], list) else 0
        coupling = tuple(map(tuple, ck.matrix(c_raw, f"{where}.coupling", (n, max(k, 1)))))
    q0, dq0, ik, path = _motion(ck, where, f, n, 2)
    if len(ck.errors) > n_errors:
        return n, None
    try:
        finger = Finger(
            name=name,
            lengths=lengths,
            masses=masses,
            inertias=inertias,
            com=com,
            joint_limits=tuple(limits),
            base=base_xy,
            coupling=coupling,
        )
    except SmarthandError as exc:
        ck.fail(where, str(exc))
        return n, None
    return n, FingerSetup(finger=finger, path=path, initial_q=q0, initial_dq=dq0, ik=ik)


def _spatial_finger(ck: _Checker, name: str, f: dict[str, Any], preset: HandPreset) -> tuple[int, FingerSetup | None]:
    """Check one finger's table of a scenario with a hand: the chain is the hand's, the motion the table's."""
    where = f"fingers.{name}"
    n_errors = len(ck.errors)
    hand = preset.hand
    finger = hand.finger(name)
    n = finger.n_joints
    q0, dq0, ik, path = _motion(ck, where, f, n, 3)
    if ik == "anfis":
        ck.fail(
            f"{where}.ik",
            "the ANFIS inverse kinematics is not available in a hand's scenario yet ([ik.anfis] holds the planar "
            "network's options); use 'newton', 'analytic' or 'ga'",
        )
    if len(ck.errors) > n_errors:
        return n, None
    direction = tuple(float(v) for v in hand.finger_down(name))  # world -z in the finger's base frame
    return n, FingerSetup(finger=finger, path=path, initial_q=q0, initial_dq=dq0, ik=ik, gravity_direction=direction)


def _hand_defaults(base: dict[str, Any], preset: HandPreset) -> dict[str, Any]:
    """The defaults of a scenario on `preset`'s hand: the paper's settings, the hand's fingers, no paper finger.

    Each finger starts at the preset's initial posture, at rest, with Newton's inverse kinematics and the
    preset's LQR weights; its trajectory and its model-free PID gains (``controllers.pid_torque``) have no
    default. The hybrid (ANFIS) runs are off.
    """
    base = copy.deepcopy(base)
    base["hand"] = {"preset": preset.name, "urdf": "", "palm": preset.hand.palm.name, "orientation": ""}
    lqr: dict[str, Any] = {"allow_indefinite_q": any(fp.allow_indefinite_q for fp in preset.fingers)}
    base["fingers"], pid_torque = {}, {}
    for finger, fp in zip(preset.hand.fingers, preset.fingers):
        n = finger.n_joints
        trajectory = {"start": None, "end": None, "start_velocity": [0.0] * 3, "end_velocity": [0.0] * 3}
        base["fingers"][finger.name] = {
            "initial_q": list(fp.initial), "initial_dq": [0.0] * n, "ik": "newton", "trajectory": trajectory
        }  # fmt: skip
        lqr[finger.name] = {key: [list(row) for row in getattr(fp, key)] for key in ("Q", "R", "F")}
        pid_torque[finger.name] = {"kp": None, "ki": None, "kd": None}
    base["controllers"]["lqr"] = lqr
    base["controllers"]["pid_torque"] = pid_torque
    base["ik"]["hybrid"] = "none"
    return base


def _lqr(ck: _Checker, lqr_raw: dict[str, Any], user: dict[str, Any], sizes: dict[str, int]) -> tuple[bool, dict]:
    allow = ck.boolean(lqr_raw["allow_indefinite_q"], "controllers.lqr.allow_indefinite_q")
    # The paper preset opts in for its own Q matrices only: a file that brings its own Q must opt in itself.
    user_lqr = user.get("controllers", {}).get("lqr", {}) if isinstance(user.get("controllers"), dict) else {}
    user_lqr = user_lqr if isinstance(user_lqr, dict) else {}
    user_opted = "allow_indefinite_q" in user_lqr
    weights: dict[str, LQRWeights] = {}
    for name, n in sizes.items():
        if n == 0:
            continue
        w = lqr_raw.get(name)
        where = f"controllers.lqr.{name}"
        if not isinstance(w, dict):
            ck.fail(where, "missing LQR weights Q, R, F for this finger")
            continue
        Q = ck.matrix(w.get("Q"), f"{where}.Q", (2 * n, 2 * n))
        R = ck.matrix(w.get("R"), f"{where}.R", (n, n))
        F = ck.matrix(w.get("F"), f"{where}.F", (2 * n, 2 * n))
        own_q = isinstance(user_lqr.get(name), dict) and "Q" in user_lqr[name]
        _check_weight(ck, Q, f"{where}.Q", definite=False, allow_indefinite=allow and (user_opted or not own_q))
        _check_weight(ck, R, f"{where}.R", definite=True)
        _check_weight(ck, F, f"{where}.F", definite=False)
        weights[name] = LQRWeights(Q=Q, R=R, F=F)
    return allow, weights


def _ik(ck: _Checker, ik_raw: dict[str, Any]) -> tuple[str, dict[str, dict[str, Any]]]:
    hybrid = ik_raw["hybrid"]
    if not isinstance(hybrid, str):
        ck.fail("ik.hybrid", f'must be the name of an inverse-kinematics method or "none", got {_short(hybrid)}')
    options: dict[str, dict[str, Any]] = {}
    for method, opts in ik_raw.items():
        if method == "hybrid":
            continue
        options[method] = {}
        n_errors = len(ck.errors)
        for key, value in opts.items():
            where = f"ik.{method}.{key}"
            kind, arg, limit = _IK_OPTIONS.get(key, ("any", None, None))
            if kind == "int":
                value = ck.integer(value, where, minimum=arg, limit=limit)
            elif kind == "ints" and isinstance(value, list) and 1 <= len(value) <= 2:
                value = tuple(ck.integer(v, f"{where}[{k}]", minimum=arg, limit=limit) for k, v in enumerate(value))
            elif kind == "ints" and isinstance(value, list):
                ck.fail(
                    where, f"must be an integer >= {arg} or a list of one per input (2 inputs), got {_short(value)}"
                )
            elif kind == "ints":
                value = (ck.integer(value, where, minimum=arg, limit=limit),)
            elif kind == "choice":
                value = ck.string(value, where, arg)
            options[method][key] = value
        if method == "anfis" and len(ck.errors) == n_errors:
            _anfis_training_set(ck, options[method])
    return hybrid, options


def _anfis_training_set(ck: _Checker, opts: dict[str, Any]) -> None:
    """``ik.anfis.n_train`` against the networks it trains: enough samples to fit, few enough to fit in memory."""
    if "n_train" not in opts or "n_mfs" not in opts:
        return
    m, n_mfs = opts["n_train"], opts["n_mfs"]
    n_mfs = n_mfs * 2 if len(n_mfs) == 1 else n_mfs  # one entry: the same on both inputs
    rules = math.prod(n_mfs)
    consequents = rules * (len(n_mfs) + 1)  # a first-order rule on d inputs has d + 1 (smarthand.learning.anfis)
    least = _limits.MIN_SAMPLES_PER_CONSEQUENT * consequents
    if m < least:
        ck.fail(
            "ik.anfis.n_train",
            f"must be at least {least} for networks of {rules} rules on 2 inputs (ik.anfis.n_mfs = {list(n_mfs)}): "
            f"{_limits.MIN_SAMPLES_PER_CONSEQUENT} per consequent parameter (the limit MIN_SAMPLES_PER_CONSEQUENT; "
            f"with fewer, least squares interpolates the samples), got {m}",
        )
    elif m * consequents > _limits.MAX_DESIGN_ENTRIES:
        ck.fail(
            "ik.anfis.n_train",
            f"must be at most {_limits.MAX_DESIGN_ENTRIES // consequents} for networks of {rules} rules on 2 inputs "
            f"(ik.anfis.n_mfs = {list(n_mfs)}): the design matrix, n_train x {consequents}, may hold "
            f"{_limits.MAX_DESIGN_ENTRIES:.0e} entries (the limit MAX_DESIGN_ENTRIES), got {m}",
        )


def _pid_gains(ck: _Checker, raw: dict[str, Any], where: str, keys: tuple[str, ...] = ("kp", "ki", "kd")) -> PIDGains:
    values = {k: ck.number(raw[k], f"{where}.{k}", nonnegative=True) for k in keys}
    return PIDGains(values["kp"], values.get("ki", 0.0), values["kd"])


def _joint_gains(ck: _Checker, raw: dict[str, Any], sizes: dict[str, int]) -> dict[str, JointGains]:
    out = {}
    for name, n in sizes.items():
        if n == 0:
            continue
        where = f"controllers.pid_torque.{name}"
        out[name] = JointGains(
            *(ck.vector(raw[name][k], f"{where}.{k}", n, nonnegative=True) for k in ("kp", "ki", "kd"))
        )
    return out


def _pid_tuning(ck: _Checker, raw: dict[str, Any]) -> PIDTuning:
    bounds = []
    for k in ("kp", "ki", "kd"):
        where = f"controllers.pid_ga.{k}"
        lo, hi = (ck.vector(raw[k], where, 2, positive=True) + (math.nan, math.nan))[:2]
        if lo >= hi:
            ck.fail(where, f"must be [low, high] with low < high, got [{lo}, {hi}]")
        bounds.append((lo, hi))
    seed = ck.integer(raw["seed"], "controllers.pid_ga.seed", minimum=0)
    popsize = ck.integer(raw["popsize"], "controllers.pid_ga.popsize", minimum=1, limit="MAX_POPSIZE")
    maxiter = ck.integer(raw["maxiter"], "controllers.pid_ga.maxiter", minimum=1, limit="MAX_GENERATIONS")
    return PIDTuning(*bounds, seed=seed, popsize=popsize, maxiter=maxiter)


_CONDITION_SECTIONS = {
    "model": ModelError,
    "sensor": SensorNoise,
    "actuator": Actuator,
    "disturbance": Disturbance,
    "control": Sampling,
}


def _conditions(ck: _Checker, raw: dict[str, Any]) -> Conditions:
    """Each leaf checked on its own (so that every bad leaf is reported), then the conditions together."""
    parts = {}
    n_errors = len(ck.errors)
    for name, cls in _CONDITION_SECTIONS.items():
        for key, value in raw[name].items():
            try:
                cls(**{key: value})
            except SmarthandError as exc:
                ck.errors.append(str(exc))
        if len(ck.errors) == n_errors:
            parts[name] = cls(**raw[name])
    if len(ck.errors) > n_errors:
        return Conditions()
    try:
        return Conditions(**parts)
    except SmarthandError as exc:
        ck.errors.append(str(exc))
        return Conditions()


def _mujoco(ck: _Checker, raw: dict[str, Any]) -> MujocoSettings:
    """The ``[mujoco]`` table (`MujocoSettings`), each key checked on its own so that every bad key is reported."""
    where = "mujoco."
    values: dict[str, Any] = {
        name: ck.number(raw[name], where + name, positive=True)
        for name in ("timestep", "impratio", "pad_radius", "link_radius", "friction", "torsional_friction")
    }
    values["margin"] = ck.number(raw["margin"], where + "margin", nonnegative=True)
    values["noslip_iterations"] = ck.integer(raw["noslip_iterations"], where + "noslip_iterations", minimum=0)
    values["integrator"] = ck.string(raw["integrator"], where + "integrator", INTEGRATORS)
    values["cone"] = ck.string(raw["cone"], where + "cone", CONES)
    for name, n in (("coupling_solref", 2), ("coupling_solimp", 3), ("contact_solref", 2)):
        values[name] = ck.vector(raw[name], where + name, n)
    try:
        return MujocoSettings(**values)
    except SmarthandError:  # a bad value above, already reported
        return MujocoSettings()


def scenario_from_dict(data: dict[str, Any], *, hand: HandPreset | None = None) -> Scenario:
    """Build a validated `Scenario` from a mapping merged over the default.

    Parameters
    ----------
    data : dict
        A (partial) scenario mapping, as read from TOML.
    hand : HandPreset, optional
        The hand of a mapping with a ``[hand]`` table, as `smarthand.models.scenario_files.scenario_from_mapping`
        reads it (preset, URDF, orientation): the fingers are its chains, and the defaults those of
        `_hand_defaults`. A mapping with a ``[hand]`` table needs it.

    Raises
    ------
    ScenarioError
        Listing every invalid or unknown key found; its `draft` holds what did validate.
    """
    ck = _Checker()
    if not isinstance(data, dict):
        raise ScenarioError([f"scenario must be a table, got {_short(data)}"])
    base = copy.deepcopy(_default_mapping())
    if hand is not None:
        base = _hand_defaults(base, hand)
    elif "hand" in data:
        raise ScenarioError(["hand: a scenario with a hand is read by smarthand.models.scenario_from_mapping"])
    # a new finger name gets the defaults of no finger, so it cannot be completed: refuse it
    for name in data.get("fingers", {}) if isinstance(data.get("fingers"), dict) else {}:
        if name not in base["fingers"]:
            ck.fail(f"fingers.{name}", f"unknown finger; expected one of {sorted(base['fingers'])}")
    raw = _merge(base, data, "", ck.errors)

    version = raw.get("schema_version")
    if isinstance(version, bool) or version != SCHEMA_VERSION:
        ck.fail("schema_version", f"must be {SCHEMA_VERSION}, got {_short(version)}")
    t0, tf, dt_out, gravity, rtol, atol = _times(ck, raw["simulation"])
    fingers: dict[str, FingerSetup] = {}
    sizes: dict[str, int] = {}
    for name, f in raw["fingers"].items():
        sizes[name], setup = _finger(ck, name, f) if hand is None else _spatial_finger(ck, name, f, hand)
        if setup is not None:
            fingers[name] = setup
    ctl = raw["controllers"]
    compare = ctl["compare"]
    if not (isinstance(compare, list) and compare and all(isinstance(c, str) for c in compare)):
        ck.fail("controllers.compare", f"must be a non-empty list of controller names, got {_short(compare)}")
        compare = []
    for i, name in enumerate(compare):
        if name in compare[:i]:
            first = compare.index(name)
            ck.fail(f"controllers.compare[{i}]", f"{name!r} is listed twice (also controllers.compare[{first}])")
    pid = _pid_gains(ck, ctl["pid"], "controllers.pid")
    pd = _pid_gains(ck, ctl["pd"], "controllers.pd", ("kp", "kd"))
    pid_torque = _joint_gains(ck, ctl["pid_torque"], sizes)
    pid_ga = _pid_tuning(ck, ctl["pid_ga"])
    conditions = _conditions(ck, raw["conditions"])
    mujoco = _mujoco(ck, raw["mujoco"])
    delay = conditions.control.delay
    if math.isfinite(t0) and math.isfinite(tf) and tf > t0 and delay >= tf - t0:
        ck.fail(
            "conditions.control.delay",
            f"must be shorter than the motion, tf - t0 = {tf - t0:g} s (a command would reach the actuator "
            f"after tf), got {delay:g} s",
        )
    for name, setup in fingers.items():  # the plant under the model error must be a finger too
        try:
            plant_finger(setup.finger, conditions.model)
        except SmarthandError as exc:
            ck.fail("conditions.model", f"makes the plant of finger {name!r} invalid: {exc}")
    allow, lqr = _lqr(ck, raw["controllers"]["lqr"], data, sizes)
    hybrid_ik, ik_options = _ik(ck, raw["ik"])
    if hand is not None and hybrid_ik != "none":
        ck.fail(
            "ik.hybrid", f"the hybrid (ANFIS) runs are not available on a hand yet; must be 'none', got {hybrid_ik!r}"
        )
    figs = raw["figures"]
    side = ck.number(figs["object_side"], "figures.object_side", positive=True)
    object_mass = ck.number(figs["object_mass"], "figures.object_mass", positive=True)
    object_friction = ck.number(figs["object_friction"], "figures.object_friction", positive=True)
    center = ck.vector(figs["object_center"], "figures.object_center", 2)

    if ck.errors:
        time_ok = not any(e.startswith("simulation.t") for e in ck.errors)
        hybrid = hybrid_ik if isinstance(hybrid_ik, str) else "none"  # its own error is already listed
        draft = {"t0": t0, "tf": tf, "fingers": fingers, "hybrid_ik": hybrid, "compare": compare} if time_ok else None
        raise ScenarioError(ck.errors, draft=draft)
    return Scenario(
        t0=t0,
        tf=tf,
        dt_out=dt_out,
        gravity=gravity,
        rtol=rtol,
        atol=atol,
        fingers=fingers,
        compare=tuple(compare),
        pid=pid,
        pd=pd,
        pid_torque=pid_torque,
        pid_ga=pid_ga,
        lqr=lqr,
        allow_indefinite_q=allow,
        hybrid_ik=hybrid_ik,
        ik_options=ik_options,
        object_side=side,
        object_mass=object_mass,
        object_friction=object_friction,
        object_center=center,
        conditions=conditions,
        mujoco=mujoco,
        raw=raw,
        hand=None if hand is None else dataclasses.replace(hand.hand, g=gravity),  # one gravity: simulation.gravity
    )
