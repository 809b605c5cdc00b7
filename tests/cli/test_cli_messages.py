"""Messages of the command line, matched on what it prints and on the exception its command raises.

Each case runs ``smarthand`` in-process (`smarthand.cli.main.main`) in a directory of prepared input files and
must exit with 2, print exactly one ``smarthand: error:`` line and no traceback, and write or change nothing.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from smarthand import SmarthandError
from smarthand.cli.main import build_parser, main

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
        # a runaway torque from the first sample: the thumb starts at 1e6 rad/s (kp = 1e9, used before, is now
        # refused before the run: the 1 ms RK4 step cannot follow its -50 +- 31623j 1/s poles)
        "kp.toml": "[simulation]\ntf = 0.2\n[fingers.thumb]\ninitial_dq = [1e6, 0.0]\n",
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


# --- failures found by the message audit, each provoked for real ---------------------------------------

#: An ANFIS the hybrid rule cannot train: 100 membership functions on a raw coordinate, fed 600 samples (the fewest
#: for their 300 consequents, smarthand._limits.MIN_SAMPLES_PER_CONSEQUENT), and the steps that follow make the
#: training errors grow (0.0964 -> 0.1002 rad and 0.165 -> 0.545 rad).
UNTRAINABLE_ANFIS = '[ik.anfis]\nn_mfs = [100, 1]\nn_train = 600\ninputs = "cartesian"\nepochs = 20\n'


def test_failed_anfis_training_writes_nothing(tmp_path, capsys):
    cfg = tmp_path / "untrainable.toml"
    cfg.write_text(UNTRAINABLE_ANFIS, encoding="utf-8")
    out = tmp_path / "m.npz"
    assert main(["train-anfis", "--finger", "thumb", "--config", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1] == (
        "smarthand: error: ANFIS training failed: training error grew over the epochs for network(s) [0, 1]; "
        "nothing was written"
    ), err
    assert list(tmp_path.iterdir()) == [cfg]
    args = build_parser().parse_args(["train-anfis", "--finger", "thumb", "--config", str(cfg), "--out", str(out)])
    with pytest.raises(SmarthandError, match=r"ANFIS training failed: .*; nothing was written"):
        args.func(args)


def test_anfis_option_refused_by_the_network(monkeypatch, tmp_path, capsys):
    # the scenario refuses every option ANFISIK does not take, before the command runs: the TypeError that this
    # branch of `train-anfis` reports cannot be provoked through a scenario file, so the network is made to raise it
    from smarthand.kinematics.ik import anfis

    def refuse(self, finger, **kw):
        raise TypeError("ANFISIK() got an unexpected keyword argument 'n_train'")

    monkeypatch.setattr(anfis.ANFISIK, "__init__", refuse)
    assert main(["train-anfis", "--finger", "thumb", "--out", str(tmp_path / "m.npz")]) == 2
    assert "smarthand: error: ik.anfis: ANFISIK() got an unexpected keyword argument" in capsys.readouterr().err
    args = build_parser().parse_args(["train-anfis", "--finger", "thumb", "--out", str(tmp_path / "m.npz")])
    with pytest.raises(SmarthandError, match=r"ik\.anfis: ANFISIK\(\) got an unexpected keyword argument 'n_train'"):
        args.func(args)


def test_a_span_too_short_for_the_cubic_is_refused_naming_tf(tmp_path, capsys):
    # found by the random mutations: tf = 2e-299 s makes eq. 5 singular; the refusal names simulation.tf
    cfg = tmp_path / "tiny.toml"
    cfg.write_text("[simulation]\ntf = 2e-299\n")
    out = str(tmp_path / "x.csv")
    assert main(["simulate", "--finger", "thumb", "--controller", "pid", "--config", str(cfg), "--out", out]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[-1].startswith("smarthand: error: simulation.tf: the time matrix T of eq. 5 is singular")
    assert list(tmp_path.iterdir()) == [cfg]
