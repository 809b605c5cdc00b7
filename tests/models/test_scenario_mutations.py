"""Mutations of the paper's scenario file: each one either runs or is refused, one line per problem, naming a key.

Oracle: the contract of the command line (README, "A bad scenario value ends the command with one line per
problem, naming the key, the value and what was expected, and exit code 2"): never a traceback, never an output
file from a refused run, and every error line names a key path of the scenario as read. Mutations are random
(Hypothesis) and exhaustive (every leaf of the default mapping against every kind of bad value).
"""

from __future__ import annotations

import contextlib
import copy
import fnmatch
import io
import math
import re
import signal
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smarthand.cli.main import main
from smarthand.models import ScenarioError, default_scenario_text, scenario_from_dict
from smarthand.simulation import check_reachability

DEFAULT: dict[str, Any] = tomllib.loads(default_scenario_text())
PREFIX = "smarthand: error: "
NAN, INF = math.nan, math.inf

# --- a tiny TOML writer (NaN and infinities as TOML's nan/inf) ------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _toml_string(s: str) -> str:
    out = []
    for ch in s:
        if ch in '"\\':
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_key(key: str) -> str:
    return key if _BARE_KEY.match(key) else _toml_string(key)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def toml_dumps(data: dict[str, Any], prefix: tuple[str, ...] = ()) -> str:
    """TOML text of `data`: scalars and arrays first, then one [table] per nested mapping."""
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append("[" + ".".join(_toml_key(p) for p in (*prefix, k)) + "]")
            lines.append(toml_dumps(v, (*prefix, k)))
    return "\n".join(lines) + "\n"


def _same(a: Any, b: Any) -> bool:
    """Equality with NaN equal to NaN (and int/float kept apart, as TOML keeps them)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_toml_writer_round_trips():
    special = {
        "a": {"nan": NAN, "inf": INF, "minf": -INF, "big": 10**400, "neg0": -0.0, "tiny": 5e-324, "s": 'q"\\\x7f\n'},
        "b": {"empty": [], "nested": [[], [1, [2.5]]], "inline": [{"x": 1}], "t": {}},
        "weird key": True,
    }
    for mapping in (DEFAULT, special):
        assert _same(tomllib.loads(toml_dumps(mapping)), mapping)


# --- key paths --------------------------------------------------------------------------------------------

Path_ = tuple[str | int, ...]


def _dotted(path: Path_) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _parse_key(key: str) -> Path_ | None:
    if not re.fullmatch(r"[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+|\[\d+\])*", key):
        return None
    return tuple(int(i) if i else name for name, i in re.findall(r"\.?([A-Za-z0-9_-]+)|\[(\d+)\]", key))


def _exists(mapping: Any, path: Path_) -> bool:
    if isinstance(mapping, _Either):
        return any(_exists(m, path) for m in mapping.mappings)
    node = mapping
    for p in path:
        if isinstance(p, int):
            if not (isinstance(node, list) and p < len(node)):
                return False
        elif not (isinstance(node, dict) and p in node):
            return False
        node = node[p]
    return True


class _Either:
    """The key paths of several mappings: a message may name a key of the file or one the default fills in."""

    def __init__(self, *mappings: Any):
        self.mappings = mappings


def _union(base: Any, over: Any) -> _Either:
    """Every key path a message about `over` read over `base` may name: those of either, and of their merge."""

    def merge(b: Any, o: Any) -> Any:
        if isinstance(b, dict) and isinstance(o, dict):
            return {**b, **{k: merge(b[k], v) if k in b else v for k, v in o.items()}}
        return o

    return _Either(over, base, merge(base, over))


def _positions(value: Any, path: Path_ = ()):
    """Every (path, value) below `value`: tables, leaves and list elements."""
    yield path, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _positions(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _positions(v, (*path, i))


def _head(path: Path_) -> Path_:
    """The key part of a path: ``fingers.thumb.masses[0]`` -> ``fingers.thumb.masses``."""
    return path[: next((i for i, p in enumerate(path) if isinstance(p, int)), len(path))]


def _get(mapping: Any, path: Path_) -> Any:
    for p in path:
        mapping = mapping[p]
    return mapping


def _set(mapping: Any, path: Path_, value: Any) -> None:
    _get(mapping, path[:-1])[path[-1]] = value


# --- running the command line in-process ----------------------------------------------------------------


class _TooSlow(Exception):
    pass


@contextlib.contextmanager
def _watchdog(seconds: int):
    """Fail (rather than hang the suite) if a command that should be quick runs for more than `seconds`."""

    def handler(signum, frame):
        raise _TooSlow(f"the command ran for more than {seconds} s")

    old = signal.signal(signal.SIGALRM, handler)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run_cli(argv: list[str], *, timeout: int = 30) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``smarthand ARGV``; an exception escaping `main` fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with _watchdog(timeout), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse usage errors
            code = exc.code
    return code, out.getvalue(), err.getvalue()


#: Errors a run may end with that are about the run, not a key (they name the time and the quantity instead).
RUNTIME_ERRORS = (r"the simulation diverged at t = \S+ s: \w+ = .* is (non-finite|above)", r"the run stopped early: ")


def assert_refusal_contract(code: int, err: str, effective: Any, *, runtime_ok: bool = False) -> None:
    """Exit 0, or exit 2 (1 for a run that stopped early) with every stderr line a one-line error naming a key."""
    assert "Traceback" not in err
    if code == 0:
        return
    assert code in ((1, 2) if runtime_ok else (2,)), f"exit code {code}; stderr:\n{err}"
    lines = err.strip().splitlines()
    assert lines, f"exit code {code} without a message"
    for line in lines:
        assert line.startswith(PREFIX), f"not a one-line error: {line!r}"
        body = line[len(PREFIX) :]
        if runtime_ok and any(re.match(rx, body) for rx in RUNTIME_ERRORS):
            continue
        key = body.split(": ", 1)[0]
        path = _parse_key(key)
        assert path is not None and _exists(effective, path), f"{line!r} names no key of the scenario"


def _only_config_left(directory: Path, config: Path) -> None:
    left = sorted(p.name for p in directory.iterdir())
    assert left == [config.name], f"a refused run left {left}"


# --- random mutations ------------------------------------------------------------------------------------

#: The values the command line must survive in place of any key: the special ones most often.
SPECIAL_VALUES = st.sampled_from(
    [NAN, INF, -INF, 0, 0.0, -0.0, -1, -1.0, 1e300, -1e300, 1e-300, 5e-324, 10**400, 2**63, True, False]
    + ["", "x", "analytic", [], [[]], {}, {"x": 1}, [1.0, 2.0, 3.0], [NAN, NAN], [[0, 90], [90, 0]]]
)
BAD_VALUES = st.one_of(
    SPECIAL_VALUES,
    SPECIAL_VALUES,
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.text(alphabet="abcxyz_-. ", max_size=6),
    st.lists(st.floats(-10, 10), max_size=4),
)

#: Values of the wrong kind only (no magnitudes): what a run may be given without becoming a long valid run.
INVALID_VALUES = st.one_of(
    st.sampled_from([NAN, INF, -INF, True, False, "", "x", "pid", [], [[]], {}, {"x": 1}, [NAN, NAN]]),
    st.text(alphabet="abcxyz_-. ", max_size=6),
)

KINDS = ("bad_value", "negate", "zero", "huge", "tiny", "scale", "delete", "append", "misspell", "add_key", "swap")
#: Kinds whose outcome is a value of the wrong kind or a structural change, never a slow but valid run.
INVALID_KINDS = ("bad_value", "delete", "append", "misspell", "add_key", "swap")


def _typo(draw, key: str, taken) -> str:
    i = draw(st.integers(0, max(len(key) - 2, 0)))
    how = draw(st.sampled_from(["drop", "double", "swap", "plural", "upper"]))
    typo = {
        "drop": key[:i] + key[i + 1 :],
        "double": key[: i + 1] + key[i:],
        "swap": key[:i] + key[i + 1 : i + 2] + key[i : i + 1] + key[i + 2 :],
        "plural": key + "s",
        "upper": key.upper(),
    }[how]
    while not typo or typo == key or typo in taken:
        typo += "x"
    return typo


@dataclass(repr=False)
class Mutant:
    """A mutated scenario mapping and what was done to it (the repr Hypothesis prints for a failure)."""

    mapping: dict
    changes: list[str] = field(default_factory=list)
    touched: list[Path_] = field(default_factory=list)

    def sparse(self) -> dict:
        """Only the touched keys (whole lists), as a user's partial file would hold them."""
        out: dict = {}
        for path in self.touched:
            head = _head(path)
            if not head or not _exists(self.mapping, head):
                continue
            node = out
            for p in head[:-1]:
                node = node.setdefault(p, {})
            node[head[-1]] = copy.deepcopy(_get(self.mapping, head))
        return out

    def __repr__(self) -> str:
        return "Mutant(" + "; ".join(self.changes) + ")"


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@st.composite
def mutants(
    draw, base: dict = DEFAULT, kinds: tuple[str, ...] = KINDS, values=BAD_VALUES, max_changes: int = 3
) -> Mutant:
    m = Mutant(copy.deepcopy(base))
    for _ in range(draw(st.integers(1, max_changes))):
        # a key first (each equally likely, not weighted by the size of its matrix), then maybe one of its elements
        positions = [p for p, _ in _positions(m.mapping) if p]
        heads = sorted({_head(p) for p in positions}, key=_dotted)
        head = draw(st.sampled_from(heads))
        path = draw(st.sampled_from([p for p in positions if _head(p) == head]))
        value = _get(m.mapping, path)
        kind = draw(st.sampled_from(kinds))
        where = _dotted(path)
        arithmetic = _is_number(value) and not (isinstance(value, int) and abs(value) > 2**1000)  # 10**400 overflows
        if kind in ("negate", "zero", "huge", "tiny", "scale") and not arithmetic:
            kind = "bad_value"
        if kind == "swap" and not (isinstance(value, list) and len(value) >= 2):
            kind = "bad_value"
        if kind == "append" and not isinstance(value, list):
            kind = "bad_value"
        if kind == "misspell" and not isinstance(path[-1], str):
            kind = "delete"
        if kind == "bad_value":
            new = draw(values)
            _set(m.mapping, path, new)
            m.changes.append(f"{where} = {new!r}")
        elif kind == "negate":
            new = -value if value else -1
            _set(m.mapping, path, new)
            m.changes.append(f"{where} = {new!r} (negated)")
        elif kind == "zero":
            _set(m.mapping, path, 0.0 * value)
            m.changes.append(f"{where} = 0")
        elif kind in ("huge", "tiny", "scale"):
            factor = {"huge": [1e300, -1e300, 1e18], "tiny": [1e-300, 5e-324], "scale": [1e3, 1e6, -1.0, 1e-6]}[kind]
            new = value * draw(st.sampled_from(factor)) if value else draw(st.sampled_from(factor))
            _set(m.mapping, path, new)
            m.changes.append(f"{where} = {new!r} ({kind})")
        elif kind == "delete":
            del _get(m.mapping, path[:-1])[path[-1]]
            m.changes.append(f"deleted {where}")
        elif kind == "append":
            value.append(copy.deepcopy(value[-1]) if value else 0.0)
            m.changes.append(f"{where} += one more entry")
        elif kind == "swap":
            value.reverse()
            m.changes.append(f"{where} reversed")
        elif kind == "misspell":
            parent = _get(m.mapping, path[:-1])
            typo = _typo(draw, path[-1], parent)
            parent[typo] = parent.pop(path[-1])
            path = (*path[:-1], typo)
            m.changes.append(f"renamed {where} -> {_dotted(path)}")
        elif kind == "add_key":
            table = path if isinstance(value, dict) else path[:-1]
            parent = _get(m.mapping, table)
            if not isinstance(parent, dict):
                continue
            key = _typo(draw, str(path[-1]), parent)
            parent[key] = draw(values)
            path = (*table, key)
            m.changes.append(f"added {_dotted(path)} = {parent[key]!r}")
        m.touched.append(path)
    return m


@settings(
    derandomize=True, deadline=None, max_examples=300, suppress_health_check=[HealthCheck.too_slow], database=None
)
@given(mutant=mutants(), sparse=st.booleans())
def test_random_mutations_run_or_are_refused_naming_a_key(mutant, sparse):
    # `equations` loads the file, validates it whole and checks every target and path against the workspace
    data = mutant.sparse() if sparse else mutant.mapping
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "scenario.toml"
        cfg.write_text(toml_dumps(data), encoding="utf-8")
        code, _, err = run_cli(["equations", "--finger", "thumb", "--config", str(cfg)])
        assert_refusal_contract(code, err, _union(DEFAULT, data))
        _only_config_left(Path(tmp), cfg)


#: A short, loosely integrated run, so that every accepted mutant simulates in a fraction of a second.
QUICK = copy.deepcopy(DEFAULT)
QUICK["simulation"].update(tf=0.2, dt_out=0.05, rtol=1e-6, atol=1e-8)


@settings(derandomize=True, deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow], database=None)
@given(mutant=mutants(QUICK, kinds=INVALID_KINDS, values=INVALID_VALUES, max_changes=2))
def test_random_mutations_of_a_simulation_never_leave_output_when_refused(mutant):
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "scenario.toml"
        cfg.write_text(toml_dumps(mutant.mapping), encoding="utf-8")
        out = Path(tmp) / "run.csv"
        argv = ["simulate", "--finger", "thumb", "--controller", "pid", "--config", str(cfg), "--out", str(out)]
        code, _, err = run_cli(argv)
        assert_refusal_contract(code, err, _union(DEFAULT, mutant.mapping), runtime_ok=True)
        if code == 2:
            _only_config_left(Path(tmp), cfg)
        else:
            assert out.exists()


# --- the crashes the random mutations found, one regression each ---------------------------------------

CRASHERS = {
    # huge but finite horizon: the cubic's time matrix overflows (tf**3)
    "tf = 1e200": ("equations", "[simulation]\ntf = 1e200\n"),
    # a short horizon late in time: the cubic's time matrix is singular in floating point
    "t0 = 1e10, tf = t0 + 1": ("equations", "[simulation]\nt0 = 1e10\ntf = 10000000001.0\n"),
    # a TOML integer beyond the float range
    "mass = 10**400": ("equations", f"[fingers.thumb]\nmasses = [{10**400}, 0.031]\n"),
    "tf = 10**400": ("equations", f"[simulation]\ntf = {10**400}\n"),
    # links of extreme (positive, finite) lengths: the Newton reachability check overflows or is singular
    "lengths = 1e300": ("equations", "[fingers.thumb]\nlengths = [1e300, 1e300]\ncom = [1.0, 1.0]\n"),
    "lengths = 1e-300": ("equations", "[fingers.thumb]\nlengths = [1e-300, 1e-300]\ncom = [0.0, 0.0]\n"),
    # a positive output step so small that the output grid cannot be allocated
    "dt_out = 1e-300": ("simulate", "[simulation]\ntf = 0.2\ndt_out = 1e-300\n"),
    # an absolute tolerance the integrator fails on before the first output sample
    "atol = 1e-200": ("simulate", "[simulation]\ntf = 0.2\natol = 1e-200\n"),
}


@pytest.mark.parametrize("case", sorted(CRASHERS))
def test_extreme_but_well_typed_values_do_not_crash(tmp_path, case):
    command, text = CRASHERS[case]
    cfg = tmp_path / "scenario.toml"
    cfg.write_text(text, encoding="utf-8")
    if command == "equations":
        argv = ["equations", "--finger", "thumb"]
    else:
        argv = ["simulate", "--finger", "thumb", "--controller", "pid", "--out", str(tmp_path / "run.csv")]
    code, _, err = run_cli([*argv, "--config", str(cfg)])
    assert_refusal_contract(code, err, _union(DEFAULT, tomllib.loads(text)), runtime_ok=command == "simulate")


# --- every leaf against every kind of bad value (library: scenario_from_dict + check_reachability) ------

#: Leaves that must be > 0 and >= 0 (fnmatch patterns on the dotted key path).
POSITIVE = [
    "mujoco.timestep",
    "mujoco.impratio",
    "mujoco.pad_radius",
    "mujoco.link_radius",
    "mujoco.friction",
    "mujoco.torsional_friction",
    "simulation.dt_out",
    "simulation.rtol",
    "simulation.atol",
    "fingers.*.lengths[[]*[]]",
    "fingers.*.masses[[]*[]]",
    "fingers.*.inertias[[]*[]]",
    "figures.object_side",
    "figures.object_mass",
    "figures.object_friction",
    "ik.anfis.n_train",
    "ik.anfis.epochs",
    "ik.anfis.n_mfs[[]*[]]",
    "ik.ga.popsize",
    "ik.ga.maxiter",
    "controllers.pid_ga.popsize",
    "controllers.pid_ga.maxiter",
    "controllers.pid_ga.k?[[]*[]]",
]
NONNEGATIVE = [
    "mujoco.margin",
    "mujoco.noslip_iterations",
    "simulation.gravity",
    "controllers.pid.k?",
    "controllers.pd.k?",
    "controllers.pid_torque.*.k?[[]*[]]",
    "controllers.pid_ga.seed",
    "fingers.*.com[[]*[]]",
    "ik.*.seed",
    "conditions.model.*",  # > -1
    "conditions.sensor.*",
    "conditions.disturbance.amplitude",
    "conditions.disturbance.frequency",
    "conditions.control.*",
]
#: Leaves where inf means "no limit": every other bad number is refused, and 0 and -1 too.
UNLIMITED = ["conditions.actuator.*"]
NOT_A_NUMBER = [NAN, INF, -INF, "x", True, {}, []]
NOT_A_LIST = ["x", 0.5, {}, []]
NOT_A_NAME = ["bogus", 3, NAN, [], {}, True]
NOT_A_BOOL = ["yes", 1, NAN, [], {}]


def _leaf_cases() -> dict[str, list[Any]]:
    cases: dict[str, list[Any]] = {}
    for path, value in _positions(DEFAULT):
        if not path or isinstance(value, dict):
            continue
        key = _dotted(path)
        first = all(p == 0 for p in path if isinstance(p, int))  # one element per list keeps the count small
        if isinstance(value, bool):
            cases[key] = NOT_A_BOOL
        elif _is_number(value) and first:
            bad = list(NOT_A_NUMBER)
            if any(fnmatch.fnmatchcase(key, pat) for pat in UNLIMITED):
                bad = [b for b in bad if b is not INF] + [0, -1]
            elif any(fnmatch.fnmatchcase(key, pat) for pat in POSITIVE):
                bad += [0, -1]
            elif any(fnmatch.fnmatchcase(key, pat) for pat in NONNEGATIVE):
                bad += [-1]
            cases[key] = bad
        elif isinstance(value, list) and first:
            cases[key] = NOT_A_LIST
        elif isinstance(value, str):
            cases[key] = NOT_A_NAME
    return cases


LEAF_CASES = _leaf_cases()


def _load(data: dict) -> None:
    """What the command line does before any work; 21 points per path (not 201) keep 800 cases quick."""
    check_reachability(scenario_from_dict(data), samples=21)


@pytest.mark.parametrize("key", sorted(LEAF_CASES))
def test_every_leaf_refuses_every_bad_value_naming_it(key):
    path = _parse_key(key)
    silent, unnamed = [], []
    for bad in LEAF_CASES[key]:
        data = copy.deepcopy(DEFAULT)
        _set(data, path, bad)
        try:
            _load(data)
        except ScenarioError as exc:
            named = [_parse_key(e.split(": ", 1)[0]) for e in exc.errors]
            if not any(p is not None and path[: len(p)] == p for p in named):
                unnamed.append((bad, exc.errors))
        else:
            silent.append(bad)
    assert not silent, f"{key}: accepted {silent!r} without a word"
    assert not unnamed, f"{key}: refused without naming it: {unnamed!r}"


#: Well-typed extremes: a leaf may accept them (a mass of 1e300 kg is a number) but must never crash.
EXTREMES = [1e300, -1e300, 1e-300]  # (an integer beyond the float range: CRASHERS)
NUMERIC_POSITIONS = sorted(k for k, bad in LEAF_CASES.items() if bad is not NOT_A_LIST and NAN in bad)


@pytest.mark.parametrize("key", NUMERIC_POSITIONS)
def test_every_numeric_leaf_survives_extreme_values(key):
    path = _parse_key(key)
    crashed = []
    for value in EXTREMES:
        data = copy.deepcopy(DEFAULT)
        _set(data, path, value)
        try:
            _load(data)
        except ScenarioError as exc:
            assert all(_exists(_union(DEFAULT, data), _parse_key(e.split(": ", 1)[0]) or ("?",)) for e in exc.errors)
        except Exception as exc:  # anything else is a traceback on the command line
            crashed.append(f"{value!r}: {type(exc).__name__}: {exc}")
    assert not crashed, f"{key}: " + "; ".join(crashed)


# --- several problems at once: all reported together, one line each ------------------------------------

_NEG_F6 = np.diag([1.0, -1.0, 1.0, 1.0, 1.0, 1.0]).tolist()
CATALOGUE: list[tuple[Path_, Any, str]] = [
    (("schema_version",), 2, "schema_version"),
    (("simulation", "gravity"), -1.0, "simulation.gravity"),
    (("simulation", "rtol"), NAN, "simulation.rtol"),
    (("simulation", "tff"), 1.0, "simulation.tff"),
    (("fingers", "thumb", "masses"), [-0.043, 0.031], "fingers.thumb.masses[0]"),
    (("fingers", "thumb", "joint_limits_deg"), [[90, 0], [-80, 0]], "fingers.thumb.joint_limits_deg[0]"),
    (("fingers", "index", "inertias"), [9.375e-6, 3.333e-6, 0.0], "fingers.index.inertias[2]"),
    (("fingers", "index", "masess"), [0.045, 0.025, 0.017], "fingers.index.masess"),
    (("controllers", "pid", "kd"), "x", "controllers.pid.kd"),
    (("controllers", "lqr", "thumb", "R"), [[0.0, 0.0], [0.0, 1.0]], "controllers.lqr.thumb.R"),
    (("controllers", "lqr", "index", "F"), _NEG_F6, "controllers.lqr.index.F"),
    (("figures", "object_side"), 0.0, "figures.object_side"),
    (("ik", "anfis", "seed"), -1, "ik.anfis.seed"),
]


def _sparse(items) -> dict:
    data: dict = {}
    for path, value, _ in items:
        node = data
        for p in path[:-1]:
            node = node.setdefault(p, {})
        node[path[-1]] = copy.deepcopy(value)
    return data


@settings(derandomize=True, deadline=None, max_examples=60, database=None)
@given(st.lists(st.sampled_from(range(len(CATALOGUE))), min_size=2, max_size=len(CATALOGUE), unique=True))
def test_several_problems_are_all_reported_together(picks):
    items = [CATALOGUE[i] for i in picks]
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(_sparse(items))
    keys = [e.split(": ", 1)[0] for e in info.value.errors]
    assert sorted(keys) == sorted(k for _, _, k in items), info.value.errors


def test_a_bad_finger_does_not_hide_the_errors_of_its_own_lqr_weights():
    # the finger's size is known from `lengths`: its R can be checked even though a mass is wrong
    items = [CATALOGUE[4], CATALOGUE[9]]  # fingers.thumb.masses[0], controllers.lqr.thumb.R
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(_sparse(items))
    keys = sorted(e.split(": ", 1)[0] for e in info.value.errors)
    assert keys == ["controllers.lqr.thumb.R", "fingers.thumb.masses[0]"], info.value.errors


def test_a_bad_value_does_not_hide_an_unreachable_target_of_another_finger(tmp_path):
    cfg = tmp_path / "two.toml"
    cfg.write_text("[fingers.thumb]\nmasses = [-0.043, 0.031]\n[fingers.index.trajectory]\nend = [0.2, 0.0]\n")
    code, _, err = run_cli(["equations", "--finger", "thumb", "--config", str(cfg)])
    assert code == 2
    keys = sorted(line[len(PREFIX) :].split(": ", 1)[0] for line in err.strip().splitlines())
    assert keys == ["fingers.index.trajectory.end", "fingers.thumb.masses[0]"], err
