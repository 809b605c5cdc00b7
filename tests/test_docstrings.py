"""Every public function and method documents exactly its parameters; the main entry points show an example.

In the spirit of python-control's ``docstrings_test.py``. The public API is the names in each (sub)package's
``__all__`` and the public callables defined in each public module (no part of its dotted name starting with
``_``), with the public methods their classes define. For each, the numpydoc ``Parameters`` section (read with
`numpydoc.docscrape`) must name exactly the parameters of the signature: none missing, none extra. ``self`` and
``cls`` are not documented; ``*args`` and ``**kwargs`` are left out on both sides; a line documenting several
names (``t0, tf : float``) counts for each. A class with its own ``__init__`` documents the constructor's
parameters in the class docstring (dataclasses document their fields as ``Attributes`` and are not checked).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import warnings
from pathlib import Path

import pytest
from numpydoc.docscrape import NumpyDocString

import smarthand

SRC = Path(smarthand.__file__).resolve().parent

#: Entry points a user starts from: their docstrings carry an ``Examples`` section.
ENTRY_POINTS = (
    "smarthand.simulation.simulate_compiled",
    "smarthand.simulation.simulate_scenario",
    "smarthand.simulation.simulate_batch",
    "smarthand.kinematics.inverse_kinematics",
    "smarthand.models.load_scenario",
    "smarthand.models.default_scenario",
    "smarthand.control.solve_differential_riccati",
    "smarthand.analysis.tracking_metrics",
    "smarthand.analysis.robustness.robustness_study",
)


def _module_names() -> list[str]:
    names = []
    for path in sorted(SRC.rglob("*.py")):
        parts = ("smarthand", *path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts[-1] != "__main__":  # it runs the command line when imported
            names.append(".".join(parts))
    return names


def _is_public(dotted: str) -> bool:
    return not any(part.startswith("_") for part in dotted.split("."))


def _own_callables(module) -> dict[str, object]:
    """Public functions and classes defined in `module` itself (not imported into it)."""
    out = {}
    for name, obj in vars(module).items():
        if name.startswith("_") or not callable(obj):
            continue
        if getattr(obj, "__module__", None) == module.__name__:
            out[name] = obj
    return out


def _key(obj) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def public_api() -> dict[str, tuple[object, object | None]]:
    """Every public function, class and method: ``key -> (object, owning class or None)``, by defining module."""
    found: dict[str, tuple[object, object | None]] = {}
    for module_name in _module_names():
        module = importlib.import_module(module_name)
        objects = {}
        if hasattr(module, "__all__") and _is_public(module_name):
            objects.update({n: getattr(module, n) for n in module.__all__ if callable(getattr(module, n))})
        if _is_public(module_name):
            objects.update(_own_callables(module))
        for obj in objects.values():
            if not hasattr(obj, "__qualname__") or not str(getattr(obj, "__module__", "")).startswith("smarthand"):
                continue
            found[_key(obj)] = (obj, None)
            if inspect.isclass(obj):
                for name, member in vars(obj).items():
                    if name.startswith("_"):
                        continue
                    function = member.__func__ if isinstance(member, (staticmethod, classmethod)) else member
                    if inspect.isfunction(function):
                        found[f"{_key(obj)}.{name}"] = (member, obj)
    return dict(sorted(found.items()))


def _signature_names(obj, owner) -> tuple[list[str], str]:
    """The parameters to document and the docstring holding them."""
    if inspect.isclass(obj):
        function, doc = obj.__init__, inspect.getdoc(obj)
    else:
        function = obj.__func__ if isinstance(obj, (staticmethod, classmethod)) else obj
        doc = inspect.getdoc(function)
    try:
        params = list(inspect.signature(function).parameters.values())
    except (TypeError, ValueError):  # no introspectable signature
        params = []
    bound = inspect.isclass(obj) or (owner is not None and not isinstance(obj, staticmethod))
    if bound and params and params[0].kind in (params[0].POSITIONAL_ONLY, params[0].POSITIONAL_OR_KEYWORD):
        params = params[1:]  # self or cls
    names = [p.name for p in params if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    return names, doc or ""


def _documented(doc: str) -> list[str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unknown section names are not this test's business
        parsed = NumpyDocString(doc)
    names = []
    for param in parsed["Parameters"]:
        names += [n.strip() for n in param.name.split(",") if n.strip() and not n.strip().startswith("*")]
    return names


def parameter_problem(obj, owner) -> str | None:
    """What is wrong with the ``Parameters`` section of `obj` (a function, class or method), or None."""
    if inspect.isclass(obj) and (dataclasses.is_dataclass(obj) or "__init__" not in vars(obj)):
        return None
    names, doc = _signature_names(obj, owner)
    if not names and "Parameters\n---" not in doc:
        return None
    try:
        documented = _documented(doc)
    except Exception as exc:  # numpydoc refuses the docstring
        return f"unreadable docstring: {type(exc).__name__}: {exc}"
    missing = [n for n in names if n not in documented]
    extra = [n for n in documented if n not in names and n.isidentifier()]
    prose = [n for n in documented if not n.isidentifier()]  # a paragraph that belongs in Notes, say
    repeated = sorted({n for n in documented if documented.count(n) > 1})
    found = {"missing": missing, "extra": extra, "repeated": repeated, "text read as names": prose}
    return "; ".join(f"{what} {items}" for what, items in found.items() if items) or None


API = public_api()


def _entry_point(dotted: str):
    module, name = dotted.rsplit(".", 1)
    return getattr(importlib.import_module(module), name)


def test_the_api_is_found():
    # the collection is what the tests below check: it must hold the package's main functions, classes and methods
    assert len(API) > 100
    for public in ("smarthand.control.solve_differential_riccati", "smarthand.kinematics.inverse_kinematics"):
        assert _key(_entry_point(public)) in API, public
    assert _key(smarthand.Finger) in API
    assert any(owner is not None for _, owner in API.values())  # methods too


@pytest.mark.parametrize("key", sorted(API))
def test_parameters_are_documented(key):
    obj, owner = API[key]
    problem = parameter_problem(obj, owner)
    assert problem is None, f"{key}: {problem}"


@pytest.mark.parametrize("dotted", [_key(_entry_point(d)) for d in ENTRY_POINTS])
def test_entry_points_have_examples(dotted):
    obj = next(_entry_point(d) for d in ENTRY_POINTS if _key(_entry_point(d)) == dotted)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        examples = NumpyDocString(inspect.getdoc(obj) or "")["Examples"]
    assert any(line.strip() for line in examples), f"{dotted} has no Examples section"


def test_the_checker_counts_each_name_and_sees_what_is_missing_or_extra():
    def good(t0, tf, *args, q=None, **kwargs):
        """Doc.

        Parameters
        ----------
        t0, tf : float
            Times [s].
        q : ndarray, shape (n,)
        *args, **kwargs
            Passed on.
        """

    def bad(t0, tf, rng=None):
        """Doc.

        Parameters
        ----------
        t0 : float
        seed : int
        """

    class Solver:
        """A solver.

        Parameters
        ----------
        finger : Finger
        """

        def __init__(self, finger, *, tol=1e-9):
            pass

        def solve(self, targets):
            """Solve.

            Parameters
            ----------
            targets : array_like
            """

        @classmethod
        def load(cls, path):
            """No sections."""

    assert parameter_problem(good, None) is None
    assert parameter_problem(bad, None) == "missing ['tf', 'rng']; extra ['seed']"
    assert parameter_problem(Solver, None) == "missing ['tol']"
    assert parameter_problem(vars(Solver)["solve"], Solver) is None
    assert parameter_problem(vars(Solver)["load"], Solver) == "missing ['path']"
