"""Scenario: everything one study needs, parsed and validated from a TOML mapping.

The default scenario is the paper's (``data/paper.toml``, Table 1). A user's
file overrides any subset of its keys. Validation reports every problem found,
each with its key path (``fingers.index.masses[1]``), the value and what was
expected.
"""

from __future__ import annotations

import copy
import difflib
import math
import tomllib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.models.finger import Finger

__all__ = [
    "ScenarioError",
    "PathSpec",
    "FingerSetup",
    "PIDGains",
    "LQRWeights",
    "Scenario",
    "default_scenario",
    "default_scenario_text",
    "load_scenario",
    "scenario_from_dict",
]

SCHEMA_VERSION = 1


class ScenarioError(SmarthandError):
    """A scenario is invalid; `errors` lists every problem found, one line each."""

    def __init__(self, errors: list[str]):
        self.errors = list(errors)
        super().__init__("; ".join(self.errors))


@dataclass(frozen=True)
class PathSpec:
    """Fingertip boundary conditions of the cubic trajectory (eqs. 1-7).

    Attributes
    ----------
    start, end : tuple of float, shape (2,)
        Fingertip positions at ``t0`` and ``tf`` [m].
    start_velocity, end_velocity : tuple of float, shape (2,)
        Fingertip velocities at ``t0`` and ``tf`` [m/s].
    """

    start: tuple[float, float]
    end: tuple[float, float]
    start_velocity: tuple[float, float] = (0.0, 0.0)
    end_velocity: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class FingerSetup:
    """A finger with its desired motion, initial state and inverse-kinematics method."""

    finger: Finger
    path: PathSpec
    initial_q: tuple[float, ...]
    initial_dq: tuple[float, ...]
    ik: str


@dataclass(frozen=True)
class PIDGains:
    """Diagonal PID gains (same for every joint) [1/s^2, 1/s^3, 1/s]."""

    kp: float
    ki: float
    kd: float


@dataclass(frozen=True)
class LQRWeights:
    """Weights of the LQR cost (eq. 35) for one finger.

    Attributes
    ----------
    Q : ndarray, shape (2n, 2n)
        State weight on ``x = [e, de]``.
    R : ndarray, shape (n, n)
        Control weight.
    F : ndarray, shape (2n, 2n)
        Terminal weight, ``P(tf) = F``.
    """

    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    F: NDArray[np.float64]


@dataclass(frozen=True)
class Scenario:
    """A validated study: time span, fingers, controller settings.

    Attributes
    ----------
    t0, tf : float
        Time span [s].
    dt_out : float
        Sampling of written time series [s].
    gravity : float
        Gravitational acceleration along -y [m/s^2].
    rtol, atol : float
        Tolerances of the adaptive reference integrator.
    fingers : dict of str to FingerSetup
        The fingers, by name.
    pid : PIDGains
    lqr : dict of str to LQRWeights
        LQR weights, by finger name.
    allow_indefinite_q : bool
        Whether an indefinite LQR ``Q`` is accepted. The default (paper)
        scenario sets it for its own matrices; a mapping that supplies a ``Q``
        must set it itself for that ``Q`` to be accepted when indefinite.
    hybrid_ik : str
        Inverse-kinematics method of the paper's hybrid runs (``"anfis"``), or ``"none"``.
    ik_options : dict of str to dict
        Options of each inverse-kinematics method (``seed`` is its random seed).
    object_side : float
        Side of the square object of figure 4 [m].
    object_center : tuple of float, shape (2,)
        Centre of that object [m].
    raw : dict
        The full merged mapping the scenario was built from (recorded in outputs).
    """

    t0: float
    tf: float
    dt_out: float
    gravity: float
    rtol: float
    atol: float
    fingers: dict[str, FingerSetup]
    pid: PIDGains
    lqr: dict[str, LQRWeights]
    allow_indefinite_q: bool
    hybrid_ik: str
    ik_options: dict[str, dict[str, Any]]
    object_side: float
    object_center: tuple[float, float]
    raw: dict[str, Any]


# --- reading -----------------------------------------------------------------


def default_scenario_text() -> str:
    """The default (paper) scenario file, as TOML text with comments."""
    return resources.files("smarthand.models").joinpath("data/paper.toml").read_text(encoding="utf-8")


@lru_cache(maxsize=1)
def _default_mapping() -> dict[str, Any]:
    return tomllib.loads(default_scenario_text())


def default_scenario() -> Scenario:
    """The paper's scenario (Table 1, section 4)."""
    return scenario_from_dict({})


def load_scenario(path: str | Path) -> Scenario:
    """Read a TOML scenario file and merge it over the default scenario.

    Raises
    ------
    ScenarioError
        If the file cannot be read or parsed, or any value is invalid.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError([f"cannot read scenario file {str(path)!r}: {exc.strerror}"]) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            [f"scenario file {str(path)!r} is not UTF-8 text: {exc.reason} at byte {exc.start}"]
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"scenario file {str(path)!r} is not valid TOML: {exc}"]) from None
    return scenario_from_dict(data)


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


class _Checker:
    def __init__(self) -> None:
        self.errors: list[str] = []

    def fail(self, where: str, msg: str) -> None:
        self.errors.append(f"{where}: {msg}")

    def number(self, value: Any, where: str, *, positive: bool = False, nonnegative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(where, f"must be a number, got {value!r}")
            return math.nan
        v = float(value)
        if not math.isfinite(v):
            self.fail(where, f"must be finite, got {value!r}")
        elif positive and v <= 0:
            self.fail(where, f"must be > 0, got {value!r}")
        elif nonnegative and v < 0:
            self.fail(where, f"must be >= 0, got {value!r}")
        return v

    def vector(self, value: Any, where: str, n: int | None = None, **kw: bool) -> tuple[float, ...]:
        if not isinstance(value, list):
            self.fail(where, f"must be a list of numbers, got {value!r}")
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


def scenario_from_dict(data: dict[str, Any]) -> Scenario:
    """Build a validated `Scenario` from a mapping merged over the default.

    Parameters
    ----------
    data : dict
        A (partial) scenario mapping, as read from TOML.

    Raises
    ------
    ScenarioError
        Listing every invalid or unknown key found.
    """
    ck = _Checker()
    if not isinstance(data, dict):
        raise ScenarioError([f"scenario must be a table, got {data!r}"])
    default = _default_mapping()
    # A new finger name gets the defaults of no finger: it must give every key.
    base = copy.deepcopy(default)
    for name in data.get("fingers", {}) if isinstance(data.get("fingers"), dict) else {}:
        if name not in base["fingers"]:
            ck.fail(f"fingers.{name}", f"unknown finger; expected one of {sorted(base['fingers'])}")
    raw = _merge(base, data, "", ck.errors)

    if raw.get("schema_version") != SCHEMA_VERSION:
        ck.fail("schema_version", f"must be {SCHEMA_VERSION}, got {raw.get('schema_version')!r}")
    sim = raw["simulation"]
    t0 = ck.number(sim["t0"], "simulation.t0")
    tf = ck.number(sim["tf"], "simulation.tf")
    if math.isfinite(t0) and math.isfinite(tf) and tf <= t0:
        ck.fail("simulation.tf", f"must be greater than simulation.t0 = {t0}, got {tf}")
    dt_out = ck.number(sim["dt_out"], "simulation.dt_out", positive=True)
    if math.isfinite(t0) and math.isfinite(tf) and tf > t0 and dt_out > tf - t0:
        ck.fail("simulation.dt_out", f"must be at most tf - t0 = {tf - t0}, got {dt_out}")
    gravity = ck.number(sim["gravity"], "simulation.gravity", nonnegative=True)
    rtol = ck.number(sim["rtol"], "simulation.rtol", positive=True)
    atol = ck.number(sim["atol"], "simulation.atol", positive=True)

    fingers: dict[str, FingerSetup] = {}
    for name, f in raw["fingers"].items():
        where = f"fingers.{name}"
        lengths = ck.vector(f["lengths"], f"{where}.lengths", positive=True)
        n = len(lengths)
        masses = ck.vector(f["masses"], f"{where}.masses", n, positive=True)
        inertias = ck.vector(f["inertias"], f"{where}.inertias", n, positive=True)
        com = ck.vector(f["com"], f"{where}.com", n, nonnegative=True)
        for i, (c, L) in enumerate(zip(com, lengths)):
            if c > L:
                ck.fail(f"{where}.com[{i}]", f"must lie on the link, in [0, {L}] m, got {c}")
        lim_raw = f["joint_limits_deg"]
        limits = []
        if not isinstance(lim_raw, list) or len(lim_raw) != n:
            ck.fail(f"{where}.joint_limits_deg", f"must be a list of {n} [lower, upper] pairs, got {lim_raw!r}")
        else:
            for i, pair in enumerate(lim_raw):
                lo, hi = (ck.vector(pair, f"{where}.joint_limits_deg[{i}]", 2) + (math.nan, math.nan))[:2]
                if lo >= hi:
                    ck.fail(f"{where}.joint_limits_deg[{i}]", f"must have lower < upper, got [{lo}, {hi}]")
                limits.append((math.radians(lo), math.radians(hi)))
        base_xy = ck.vector(f["base"], f"{where}.base", 2)
        coupling = None
        if "coupling" in f:
            k = (
                len(f["coupling"][0])
                if isinstance(f["coupling"], list) and f["coupling"] and isinstance(f["coupling"][0], list)
                else 0
            )
            S = ck.matrix(f["coupling"], f"{where}.coupling", (n, max(k, 1)))
            coupling = tuple(map(tuple, S))
        q0 = ck.vector(f["initial_q"], f"{where}.initial_q", n)
        dq0 = ck.vector(f["initial_dq"], f"{where}.initial_dq", n)
        ik = f["ik"]
        if not isinstance(ik, str):
            ck.fail(f"{where}.ik", f"must be the name of an inverse-kinematics method, got {ik!r}")
        tr = f["trajectory"]
        path = PathSpec(
            *(
                ck.vector(tr[k], f"{where}.trajectory.{k}", 2)
                for k in ("start", "end", "start_velocity", "end_velocity")
            )
        )
        finger = None
        if not any(e.startswith(where + ".") for e in ck.errors):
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
        if finger is not None:
            fingers[name] = FingerSetup(finger=finger, path=path, initial_q=q0, initial_dq=dq0, ik=ik)

    pid_raw = raw["controllers"]["pid"]
    pid = PIDGains(*(ck.number(pid_raw[k], f"controllers.pid.{k}", nonnegative=True) for k in ("kp", "ki", "kd")))
    lqr_raw = raw["controllers"]["lqr"]
    allow = ck.boolean(lqr_raw["allow_indefinite_q"], "controllers.lqr.allow_indefinite_q")
    # The paper preset opts in for its own Q matrices only: a file that brings
    # its own Q must opt in itself.
    user_lqr = data.get("controllers", {}).get("lqr", {}) if isinstance(data.get("controllers"), dict) else {}
    user_lqr = user_lqr if isinstance(user_lqr, dict) else {}
    user_opted = "allow_indefinite_q" in user_lqr
    lqr: dict[str, LQRWeights] = {}
    for name, setup in fingers.items():
        n = setup.finger.n_joints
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
        lqr[name] = LQRWeights(Q=Q, R=R, F=F)

    ik_raw = raw["ik"]
    hybrid_ik = ik_raw["hybrid"]
    if not isinstance(hybrid_ik, str):
        ck.fail("ik.hybrid", f'must be the name of an inverse-kinematics method or "none", got {hybrid_ik!r}')
    ik_options: dict[str, dict[str, Any]] = {}
    for method, opts in ik_raw.items():
        if method == "hybrid":
            continue
        ik_options[method] = {}
        for key, value in opts.items():
            where = f"ik.{method}.{key}"
            if isinstance(value, bool) or not isinstance(value, (int, float, str, list)):
                ck.fail(where, f"must be a number, a string or a list, got {value!r}")
            elif isinstance(value, float) and not math.isfinite(value):
                ck.fail(where, f"must be finite, got {value!r}")
            elif key == "seed" and not (isinstance(value, int) and value >= 0):
                ck.fail(where, f"must be an integer >= 0, got {value!r}")
            ik_options[method][key] = tuple(value) if isinstance(value, list) else value

    figs = raw["figures"]
    side = ck.number(figs["object_side"], "figures.object_side", positive=True)
    center = ck.vector(figs["object_center"], "figures.object_center", 2)

    if ck.errors:
        raise ScenarioError(ck.errors)
    return Scenario(
        t0=t0,
        tf=tf,
        dt_out=dt_out,
        gravity=gravity,
        rtol=rtol,
        atol=atol,
        fingers=fingers,
        pid=pid,
        lqr=lqr,
        allow_indefinite_q=allow,
        hybrid_ik=hybrid_ik,
        ik_options=ik_options,
        object_side=side,
        object_center=center,
        raw=raw,
    )
