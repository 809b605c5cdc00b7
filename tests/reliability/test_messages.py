"""Every error message of the package is exercised by a test that matches it.

The audit: every ``raise ...Error(f"...")`` of ``src/smarthand`` (and every scenario ``ck.fail(...)`` and
reachability ``errors.append(...)``) is a message template. Most are matched by ``pytest.raises(match=...)``
in the tests beside the code; this module triggers the rest — through the library for the library's messages,
through ``smarthand`` in-process for the command line's — with the same kind of match. Run this file as a
script (``python tests/reliability/test_messages.py``) to list the templates no test matches.
"""

from __future__ import annotations

import ast
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import smarthand
from smarthand import SmarthandError, paper_index, paper_thumb
from smarthand.cli.main import build_parser, main
from smarthand.cli.output import OutputExistsError, atomic_directory, atomic_file
from smarthand.control import make_controller
from smarthand.kinematics import SingularConfigurationError, joint_accelerations, joint_reference, joint_velocities
from smarthand.models import ScenarioError, default_scenario, scenario_from_dict
from smarthand.simulation import check_reachability, scenario_ik_solver, scenario_reference, simulate
from smarthand.trajectory import cubic_coefficients, cubic_trajectory

SRC = Path(smarthand.__file__).parent

# --- the audit: message templates from the source --------------------------------------------------------


def _template(node: ast.AST) -> str | None:
    """A regex for a message expression (a string, an f-string, or a sum of them); None if it is not one."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return re.escape(node.value)
    if isinstance(node, ast.JoinedStr):
        return "".join(re.escape(v.value) if isinstance(v, ast.Constant) else "(?s:.*?)" for v in node.values)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left, right = _template(node.left), _template(node.right)
        return None if left is None and right is None else (left or "(?s:.*?)") + (right or "(?s:.*?)")
    return None


def message_templates(src: Path = SRC) -> list[dict]:
    """Every message template: ``file``, ``line``, ``source`` (the expression), its literal ``text``, a ``regex``."""
    found = []
    for path in sorted(src.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            args: list[ast.AST] = []
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call) and node.exc.args:
                first = node.exc.args[0]
                args = list(first.elts) if isinstance(first, ast.List) else [first]
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                if node.func.attr == "fail" and len(node.args) == 2:
                    args = [node.args[1]]
                elif node.func.attr == "append" and ast.unparse(node.func.value) == "errors" and node.args:
                    args = [node.args[0]]
            for arg in args:
                regex = _template(arg)
                if regex is not None:
                    text = "".join(
                        n.value for n in ast.walk(arg) if isinstance(n, ast.Constant) and isinstance(n.value, str)
                    )
                    where = {"file": str(path.relative_to(src.parent)), "line": node.lineno}
                    found.append(where | {"source": ast.unparse(arg), "text": text, "regex": regex})
    return found


def test_the_audit_finds_the_templates():
    templates = message_templates()
    sources = " ".join(t["source"] for t in templates)
    # a few templates every version of the package has: the audit is looking in the right places
    for fragment in ("must have shape", "unknown key", "must be finite", "already exists"):
        assert fragment in sources
    assert all(re.compile(t["regex"]) for t in templates)


def test_messages_are_one_line():
    # the command line prints one line per problem: no template may hold a line break of its own
    multi = [f"{t['file']}:{t['line']}" for t in message_templates() if "\n" in t["text"]]
    assert not multi


# --- the library's messages that the rest of the suite does not match ----------------------------------


@pytest.fixture(scope="module")
def paper():
    return default_scenario()


@pytest.fixture(scope="module")
def thumb_reference(paper):
    return scenario_reference(paper, "thumb")


def _diverging_riccati_scenario():
    # a strongly negative (opted-in) Q: the Riccati solution escapes to -infinity before t0
    q = (-100.0 * np.eye(4)).tolist()
    return scenario_from_dict(
        {"simulation": {"tf": 2.0}, "controllers": {"lqr": {"allow_indefinite_q": True, "thumb": {"Q": q}}}}
    )


def _cases(paper, thumb_reference):
    index, thumb = paper_index(), paper_thumb()
    q3 = np.array([0.3, 0.5, 0.35])
    bogus_ik = scenario_from_dict({"fingers": {"thumb": {"ik": "bogus"}}})
    analytic_index = scenario_from_dict({"fingers": {"index": {"ik": "analytic"}}})
    path = cubic_trajectory(0.0, (0.035, 0.06), (0, 0), 1.0, (0.0495, 0.06), (0, 0))
    pid = make_controller("pid", paper, "thumb")
    sim = dict(t0=0.0, tf=1.0, q0=[0, 0], dq0=[0, 0], g=9.81)
    return {
        "controller for an unknown finger": (
            lambda: make_controller("pid", paper, "middle"),
            SmarthandError,
            r"`finger` must be one of \['index', 'thumb'\], got 'middle'",
        ),
        "Riccati integration failure": (
            lambda: make_controller("lqr", _diverging_riccati_scenario(), "thumb"),
            SmarthandError,
            r"the Riccati equation of finger 'thumb' could not be integrated: Required step size",
        ),
        "joint rates: v of the wrong shape": (
            lambda: joint_velocities(index, q3, [0.1, 0.0, 0.0]),
            SmarthandError,
            r"`v` must have shape \(2,\) to match `q`, got \(3,\)",
        ),
        "joint accelerations: a of the wrong shape": (
            lambda: joint_accelerations(index, q3, np.zeros(3), np.zeros((4, 2))),
            SmarthandError,
            r"`a` must have shape \(2,\) to match `q`, got \(4, 2\)",
        ),
        "joint rates at a straight finger": (
            lambda: joint_velocities(thumb, [0.3, 0.0], [0.01, 0.0]),
            SingularConfigurationError,
            r"the Jacobian of finger 'thumb' is singular at q = \[0\.3, 0\.0\] rad \(singular-value ratio .* < 1e-08\)",
        ),
        "reference with one node": (
            lambda: joint_reference(thumb, path, method="analytic", grid=1),
            SmarthandError,
            r"`grid` must be an integer >= 2 \(nodes over \[t0, tf\]\), got 1",
        ),
        "reference with grid=True": (
            lambda: joint_reference(thumb, path, method="analytic", grid=True),
            SmarthandError,
            r"`grid` must be an integer >= 2 .*got True",
        ),
        "simulate with dt_out = 0": (
            lambda: simulate(thumb, pid, thumb_reference, **sim, dt_out=0.0),
            SmarthandError,
            r"`dt_out` must be > 0 and give at most 1e\+07 samples \[s\], got 0\.0",
        ),
        "simulate with dt_out = nan": (
            lambda: simulate(thumb, pid, thumb_reference, **sim, dt_out=math.nan),
            SmarthandError,
            r"`dt_out` must be > 0 and give at most 1e\+07 samples \[s\], got nan",
        ),
        "simulate with q0 of the wrong shape": (
            lambda: simulate(thumb, pid, thumb_reference, **{**sim, "q0": [0, 0, 0]}),
            SmarthandError,
            r"`q0` must have shape \(2,\), got \(3,\)",
        ),
        "unknown IK method passed as --ik": (
            lambda: scenario_ik_solver(paper, "thumb", "bogus"),
            ScenarioError,
            r"`method`: must be one of \['analytic', 'anfis', 'ga', 'newton'\], got 'bogus'",
        ),
        "unknown IK method in the scenario": (
            lambda: scenario_ik_solver(bogus_ik, "thumb"),
            ScenarioError,
            r"fingers\.thumb\.ik: must be one of \['analytic', 'anfis', 'ga', 'newton'\], got 'bogus'",
        ),
        "reachability: unknown IK method": (
            lambda: check_reachability(bogus_ik),
            ScenarioError,
            r"fingers\.thumb\.ik: must be one of \[.*\], got 'bogus'",
        ),
        "reachability: analytic IK for the index finger": (
            lambda: check_reachability(analytic_index),
            ScenarioError,
            r"fingers\.index\.ik: 'analytic' needs a two-link finger without coupling; use 'newton'",
        ),
        "cubic with a non-numeric time": (
            lambda: cubic_coefficients("a", [0.0], [0.0], 1.0, [1.0], [0.0]),
            SmarthandError,
            r"`t0` and `tf` must be numbers \[s\], got 'a' and 1\.0",
        ),
        "cubic with tf = t0": (
            lambda: cubic_coefficients(1.0, [0.0], [0.0], 1.0, [1.0], [0.0]),
            SmarthandError,
            r"`tf` must be a finite time greater than `t0` = 1\.0, got 1\.0",
        ),
        "unknown attribute of the anfis module": (
            lambda: smarthand.kinematics.ik.anfis.NoSuchThing,
            AttributeError,
            r"module 'smarthand\.kinematics\.ik\.anfis' has no attribute 'NoSuchThing'",
        ),
    }


LIBRARY_CASES = [
    "controller for an unknown finger",
    "Riccati integration failure",
    "joint rates: v of the wrong shape",
    "joint accelerations: a of the wrong shape",
    "joint rates at a straight finger",
    "reference with one node",
    "reference with grid=True",
    "simulate with dt_out = 0",
    "simulate with dt_out = nan",
    "simulate with q0 of the wrong shape",
    "unknown IK method passed as --ik",
    "unknown IK method in the scenario",
    "reachability: unknown IK method",
    "reachability: analytic IK for the index finger",
    "cubic with a non-numeric time",
    "cubic with tf = t0",
    "unknown attribute of the anfis module",
]


@pytest.mark.parametrize("case", LIBRARY_CASES)
def test_library_message(paper, thumb_reference, case):
    call, error, match = _cases(paper, thumb_reference)[case]
    with pytest.raises(error, match=match):
        call()


def test_existing_outputs_are_refused_by_the_writers(tmp_path):
    f = tmp_path / "x.csv"
    f.write_text("keep")
    with pytest.raises(OutputExistsError, match=r"output file '.*x\.csv' already exists; pass --force to replace it"):
        atomic_file(f, "new", force=False)
    assert f.read_text() == "keep"
    with pytest.raises(OutputExistsError, match=r"output directory '.*' already exists; pass --force to replace it"):
        with atomic_directory(tmp_path):
            pass


# --- the command line's messages -------------------------------------------------------------------------


def _files(tmp_path: Path) -> dict[str, Path]:
    files = {
        "targets.csv": "x,y\n0.04,0.06\n",
        "empty.csv": "x,y\n\n",
        "nan.csv": "x,y\nnan,0.05\n",
        "header.csv": "x,z\n1,2\n",
        "oops.csv": "x,y\n1,oops\n",
        "existing.csv": "an earlier result\n",
        "existing.npz": "an earlier model\n",
        "model.npz": "not used\n",
        "kp.toml": "[simulation]\ntf = 0.2\n[controllers.pid]\nkp = 1e9\n",
        "riccati.toml": (
            "[simulation]\ntf = 2.0\n[controllers.lqr]\nallow_indefinite_q = true\n[controllers.lqr.thumb]\n"
            "Q = [[-100.0, 0, 0, 0], [0, -100.0, 0, 0], [0, 0, -100.0, 0], [0, 0, 0, -100.0]]\n"
        ),
        "mf.toml": "[ik.anfis]\nmf = [[1]]\n",
        "popsize.toml": '[ik.ga]\npopsize = "twenty"\n',
        "epochs.toml": '[ik.anfis]\nepochs = "many"\n',
    }
    out = {}
    for name, text in files.items():
        out[name] = tmp_path / name
        out[name].write_text(text, encoding="utf-8")
    out["latin1.csv"] = tmp_path / "latin1.csv"
    out["latin1.csv"].write_bytes("x,y\n0,0 # r\xe9glage\n".encode("latin-1"))
    return out


def _ik(targets: str, *extra: str, method: str = "analytic") -> list[str]:
    return ["ik", "--finger", "thumb", "--method", method, "--targets", targets, "--out", "out.csv", *extra]


CLI_CASES = {
    "unknown finger": (
        ["equations", "--finger", "middle"],
        r"--finger must be one of \['index', 'thumb'\], got 'middle'",
    ),
    "--dt-out out of range": (
        ["simulate", "--finger", "thumb", "--controller", "pid", "--dt-out", "-1", "--out", "out.csv"],
        r"--dt-out must be in \(0, 20\] s, got -1\.0",
    ),
    "targets without rows": (_ik("empty.csv"), r"--targets 'empty\.csv' holds no target rows"),
    "targets not UTF-8": (_ik("latin1.csv"), r"--targets 'latin1\.csv' is not UTF-8 text"),
    "targets with NaN": (_ik("nan.csv"), r"--targets 'nan\.csv' line 2: coordinates must be finite, got nan, 0\.05"),
    "targets with a bad header": (_ik("header.csv"), r"--targets 'header\.csv' must have the header 'x,y' \(metres\)"),
    "targets with a bad number": (_ik("oops.csv"), r"line 2: expected two numbers 'x,y', got '1,oops'"),
    "--model without anfis": (
        _ik("targets.csv", "--model", "model.npz", method="newton"),
        r"--model goes with --method anfis, got --method 'newton'",
    ),
    "--n-targets < 1": (["ik-benchmark", "--n-targets", "0"], r"--n-targets must be >= 1, got 0"),
    "simulate over an existing file": (
        ["simulate", "--finger", "thumb", "--controller", "pid", "--out", "existing.csv"],
        r"output file 'existing\.csv' already exists; pass --force to replace it",
    ),
    "train-anfis over an existing file": (
        ["train-anfis", "--finger", "thumb", "--out", "existing.npz"],
        r"output file 'existing\.npz' already exists; pass --force to replace it",
    ),
    "runaway torque": (
        ["simulate", "--finger", "thumb", "--controller", "pid", "--config", "kp.toml", "--out", "out.csv"],
        r"the simulation diverged at t = 0 s: tau_1 = \S+ N m is above 1000 N m in magnitude",
    ),
    "Riccati integration failure": (
        [
            "simulate",
            "--finger",
            "thumb",
            "--controller",
            "lqr",
            "--config",
            "riccati.toml",
            "--out",
            "out.csv",
            "--engine",
            "scipy",
        ],
        r"the Riccati equation of finger 'thumb' could not be integrated: Required step size",
    ),
    "Riccati failure on the compiled route": (
        ["simulate", "--finger", "thumb", "--controller", "lqr", "--config", "riccati.toml", "--out", "out.csv"],
        r"the Riccati equation of finger 'thumb' could not be solved: dense output error estimate",
    ),
    "an ANFIS option the network refuses": (
        ["train-anfis", "--finger", "thumb", "--config", "mf.toml", "--out", "m.npz"],
        r"ik\.anfis\b.*: ",
    ),
    # the option's own key must be named (not `--ik`, which `ik` does not have), and no traceback
    "a GA option of the wrong type": (
        _ik("targets.csv", "--config", "popsize.toml", method="ga"),
        r"ik\.ga\.popsize\b",
    ),
    "an ANFIS option of the wrong type": (
        _ik("targets.csv", "--config", "epochs.toml", method="anfis"),
        r"ik\.anfis\.epochs\b",
    ),
}


@pytest.mark.parametrize("case", list(CLI_CASES))
def test_cli_message(tmp_path, monkeypatch, capsys, case):
    _files(tmp_path)
    monkeypatch.chdir(tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    argv, match = CLI_CASES[case]
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("smarthand: error: ")]  # (after any progress bar)
    assert len(errors) == 1, err
    assert re.search(match, errors[0]), errors[0]
    # the same message from the command's function itself (what `main` prints is the exception's text)
    args = build_parser().parse_args(argv)
    with pytest.raises(SmarthandError, match=match):
        args.func(args)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # nothing written, nothing changed


# --- the audit as a script ------------------------------------------------------------------------------


class _Recorder:
    """A pytest plugin recording every message matched by ``pytest.raises(match=...)``."""

    def __init__(self):
        self.messages: list[str] = []

    def pytest_configure(self, config):
        import _pytest.raises as raises  # the audit tool only: the tests above do not depend on pytest internals

        original, messages = raises.RaisesExc.__exit__, self.messages

        def exit_(ctx, exc_type, exc, tb):
            ok = original(ctx, exc_type, exc, tb)
            if ok and ctx.match is not None and exc is not None:
                messages.extend([*getattr(exc, "errors", []), str(exc)])
            return ok

        raises.RaisesExc.__exit__ = exit_


if __name__ == "__main__":
    recorder = _Recorder()
    tests = Path(__file__).resolve().parents[1]
    pytest.main(["-q", "-p", "no:cacheprovider", str(tests)], plugins=[recorder])
    missing = [t for t in message_templates() if not any(re.search(t["regex"], m) for m in recorder.messages)]
    print(f"\n{len(missing)} message templates without a pytest.raises(match=...) test:")
    for t in missing:
        print(f"  {t['file']}:{t['line']}: {t['source']}")
    sys.exit(1 if missing else 0)
