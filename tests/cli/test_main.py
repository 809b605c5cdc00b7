"""The command line's dispatch: a bad scenario, whatever the command, is one line per problem and no traceback.

Nor is there one for an empty ``--out`` or for a signal at any moment of a command's start: the entry point imports
nothing heavy before `main` has installed its signal handling (checked in a fresh interpreter, and by signals sent
to real subprocesses at several moments of their first second).
"""

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import smarthand
import smarthand.cli.main as cli_main
from smarthand import SmarthandError
from smarthand.cli.main import build_parser, main

BAD_CONFIGS = {
    "negative mass": (
        "[fingers.thumb]\nmasses = [-0.043, 0.031]\n",
        r"fingers\.thumb\.masses\[0\]: must be > 0, got -0\.043",
    ),
    "unknown key": ("[simulation]\ntff = 3.0\n", r"simulation\.tff: unknown key; did you mean 'tf'\?"),
    "tf <= t0": ("[simulation]\ntf = 0.0\n", r"simulation\.tf: must be greater than simulation\.t0 = 0\.0, got 0\.0"),
    "unreachable target": (
        "[fingers.index.trajectory]\nend = [0.2, 0.0]\n",
        r"fingers\.index\.trajectory\.end: target \[0\.2, 0\.0\] m is outside the joint-limited",
    ),
    "not TOML": ("[simulation\n", r"is not valid TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_is_refused_cleanly(tmp_path, capsys, case):
    text, match = BAD_CONFIGS[case]
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    code = main(["reproduce", "--config", str(cfg), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("smarthand: error: ")
    assert re.search(match, lines[0]), lines[0]
    assert "Traceback" not in err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.toml"]  # no partial output left beside it


def test_bad_config_no_traceback_in_subprocess(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[fingers.thumb]\nmasses = [-1.0, 0.031]\n")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "smarthand",
            "simulate",
            "--finger",
            "thumb",
            "--controller",
            "pid",
            "--config",
            str(cfg),
            "--out",
            str(tmp_path / "x.csv"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == "smarthand: error: fingers.thumb.masses[0]: must be > 0, got -1.0"
    assert not (tmp_path / "x.csv").exists()


def test_every_command_runs_its_own_function():
    parser = build_parser()
    for argv, module in (
        (["reproduce"], "reproduce"),
        (["simulate", "--finger", "thumb", "--controller", "pid", "--out", "x.csv"], "simulate"),
        (["equations", "--finger", "thumb"], "equations"),
        (["ik", "--finger", "thumb", "--method", "newton", "--targets", "t.csv", "--out", "x.csv"], "ik"),
        (["train-anfis", "--finger", "thumb"], "train_anfis"),
        (["ik-benchmark"], "ik_benchmark"),
        (["config", "show"], "config"),
        (["study", "robustness", "--n", "1", "--out", "o"], "study"),
        (["study", "sweep", "--controller", "pid", "--x", "kp=1", "--y", "kd=1", "--out", "o"], "study"),
    ):
        assert parser.parse_args(argv).func.__module__ == f"smarthand.cli.{module}", argv


def test_version_and_operating_system_errors(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"smarthand {smarthand.__version__}"
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    out = blocker / "run.csv"  # below a file: the operating system refuses
    assert main(["simulate", "--finger", "thumb", "--controller", "pid", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("smarthand: error: ") and "Traceback" not in err and str(blocker) in err


# --- no traceback, whatever the arguments or the moment of a Ctrl-C ----------------------------------------

EMPTY_OUT = {
    "reproduce": ["reproduce"],
    "simulate": ["simulate", "--finger", "thumb", "--controller", "pid"],
    "ik": ["ik", "--finger", "thumb", "--method", "newton", "--targets", "t.csv"],
    "train-anfis": ["train-anfis", "--finger", "thumb"],
    "ik-benchmark": ["ik-benchmark", "--n-targets", "1"],
    "study robustness": ["study", "robustness", "--n", "1"],
    "study sweep": ["study", "sweep", "--controller", "pid", "--x", "kp=1", "--y", "kd=1"],
    "export urdf": ["export", "urdf"],
}


@pytest.mark.parametrize("command", list(EMPTY_OUT))
def test_an_empty_out_is_one_line_naming_the_flag(tmp_path, monkeypatch, capsys, command):
    # `--out ''` was a ValueError traceback (simulate, ik, train-anfis), "'.' already exists" (reproduce), or
    # silently the default file (train-anfis) or no file at all (ik-benchmark)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.csv").write_text("x,y\n0.05,0.05\n")
    assert main([*EMPTY_OUT[command], "--out", ""]) == 2
    assert capsys.readouterr().err == "smarthand: error: --out must name a file or directory, got ''\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


def test_an_empty_out_is_refused_before_the_command_runs():
    args = build_parser().parse_args(["simulate", "--finger", "thumb", "--controller", "pid", "--out", ""])
    with pytest.raises(SmarthandError, match=r"^--out must name a file or directory, got ''$"):
        cli_main._check_out(args)


def test_the_package_names_load_on_first_use():
    assert smarthand.paper_thumb().name == "thumb" and "Finger" in dir(smarthand)
    with pytest.raises(AttributeError, match=r"^module 'smarthand' has no attribute 'nope'$"):
        smarthand.nope  # noqa: B018


def test_importing_the_entry_point_imports_nothing_heavy():
    # the console script imports `smarthand.cli.main` before `main` runs: a Ctrl-C during heavy imports there
    # could not be handled. The library comes in inside `main`, under its signal handling.
    code = "import sys, smarthand.cli.main; print(sorted({m.split('.')[0] for m in sys.modules}))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    heavy = {"numpy", "scipy", "sympy", "numba", "matplotlib", "tqdm"} & set(eval(proc.stdout))
    assert not heavy, f"importing the entry point imports {sorted(heavy)}"


def _startup_seconds() -> float:
    """How long this machine takes now to start a bare interpreter (with the virtualenv's site packages)."""
    start = time.monotonic()
    subprocess.run([sys.executable, "-c", "pass"], check=True)
    return time.monotonic() - start


ENTRY_POINTS = {
    "python -m smarthand": [sys.executable, "-m", "smarthand"],
    "smarthand": [str(Path(sys.executable).with_name("smarthand"))],
}


@pytest.mark.parametrize(
    ("entry", "sig"),
    [("smarthand", signal.SIGINT), ("python -m smarthand", signal.SIGINT), ("smarthand", signal.SIGTERM)],
    ids=["smarthand-SIGINT", "python -m smarthand-SIGINT", "smarthand-SIGTERM"],
)
def test_a_signal_in_the_first_second_is_one_line_and_no_traceback(tmp_path, entry, sig):
    # a SIGINT in the first 0.8 s (the imports of NumPy, Numba, ...) was a KeyboardInterrupt traceback. Before
    # the interpreter has started (its own `site` imports, a few ms) Python itself reports it: not tested.
    argv = ENTRY_POINTS[entry]
    if not Path(argv[0]).exists():
        pytest.skip(f"no {argv[0]}")
    floor = 3 * _startup_seconds()
    code, what = (130, "interrupted") if sig == signal.SIGINT else (143, "terminated (SIGTERM)")
    for delay in (0.0, 0.1, 0.2, 0.35, 0.5, 0.8):
        proc = subprocess.Popen(
            [*argv, "reproduce", "--out", "res"],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        time.sleep(floor + delay)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == code and "Traceback" not in err, (delay, proc.returncode, err)
        assert err.splitlines()[-1] == f"smarthand: {what}; no partial output was kept", (delay, err)
        assert list(tmp_path.iterdir()) == [], delay
