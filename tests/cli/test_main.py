"""The command line's dispatch: a bad scenario, whatever the command, is one line per problem and no traceback."""

import re
import subprocess
import sys

import pytest

import smarthand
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
