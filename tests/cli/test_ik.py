"""``smarthand ik``: solutions of the targets, unreachable ones flagged, bad target files refused."""

import os

import numpy as np
import pytest

from smarthand.cli.main import main
from smarthand.kinematics import forward_kinematics
from smarthand.models import paper_index


def _targets(tmp_path, rows):
    path = tmp_path / "targets.csv"
    path.write_text("x,y\n" + "".join(f"{x!r},{y!r}\n" for x, y in rows))
    return path


@pytest.mark.parametrize("method", ["newton", "anfis", "ga"])
def test_ik_writes_solutions_and_flags_unreachable(tmp_path, capsys, method):
    tin = _targets(tmp_path, [(0.065, 0.080), (0.010, 0.060), (0.2, 0.0)])
    out = tmp_path / "out.csv"
    assert main(["ik", "--finger", "index", "--method", method, "--targets", str(tin), "--out", str(out)]) == 0
    header, *rows = out.read_text().splitlines()
    assert header == "x,y,q_1,q_2,q_3,position_error_m,reachable"
    cells = [r.split(",") for r in rows]
    assert [c[-1] for c in cells] == ["true", "true", "false"]
    q = np.array([[float(v) for v in c[2:5]] for c in cells])
    p = forward_kinematics(paper_index(), q[:2])
    np.testing.assert_allclose(p, [[0.065, 0.080], [0.010, 0.060]], atol=1e-4 if method == "anfis" else 1e-9)
    np.testing.assert_allclose(q[:, 2], 0.7 * q[:, 1], rtol=1e-12)
    assert "1 target(s) not reached" in capsys.readouterr().err


def test_ik_bad_targets_file(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,z\n1,2\n")
    assert (
        main(
            ["ik", "--finger", "thumb", "--method", "analytic", "--targets", str(bad), "--out", str(tmp_path / "o.csv")]
        )
        == 2
    )
    assert "must have the header 'x,y' (metres), got 'x,z'" in capsys.readouterr().err
    bad.write_text("x,y\n1,oops\n")
    assert (
        main(
            ["ik", "--finger", "thumb", "--method", "analytic", "--targets", str(bad), "--out", str(tmp_path / "o.csv")]
        )
        == 2
    )
    assert "line 2: expected two numbers 'x,y', got '1,oops'" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()


def test_analytic_ik_on_index_is_refused(tmp_path, capsys):
    tin = _targets(tmp_path, [(0.065, 0.080)])
    assert (
        main(
            ["ik", "--finger", "index", "--method", "analytic", "--targets", str(tin), "--out", str(tmp_path / "o.csv")]
        )
        == 2
    )
    assert "analytic inverse kinematics needs a two-link finger without coupling" in capsys.readouterr().err


def _ik_argv(targets, out):
    return ["ik", "--finger", "index", "--method", "newton", "--targets", str(targets), "--out", str(out)]


def test_a_csv_saved_by_a_spreadsheet_is_read_as_the_plain_one(tmp_path, capsys):
    plain = _targets(tmp_path, [(0.065, 0.080), (0.010, 0.060)])
    sheet = tmp_path / "sheet.csv"  # UTF-8 with a byte-order mark, quoted cells, CRLF line ends, a blank last row
    sheet.write_bytes('\ufeff"x","y"\r\n"0.065","0.08"\r\n0.01,"0.06"\r\n,\r\n'.encode())
    assert main(_ik_argv(plain, tmp_path / "plain.csv")) == 0
    assert main(_ik_argv(sheet, tmp_path / "sheet_out.csv")) == 0, capsys.readouterr().err
    assert (tmp_path / "sheet_out.csv").read_text() == (tmp_path / "plain.csv").read_text()


def test_targets_that_are_not_a_small_regular_file_are_refused_before_reading(tmp_path, monkeypatch, capsys):
    import subprocess
    import sys

    from smarthand import _limits

    out = tmp_path / "o.csv"
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)  # reading it would wait for a writer forever: a subprocess, so that a regression fails
    proc = subprocess.run(
        [sys.executable, "-m", "smarthand", *_ik_argv(fifo, out)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2 and proc.stderr.strip() == (
        f"smarthand: error: --targets {str(fifo)!r} must be a regular file (a CSV with the header 'x,y')"
    )
    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:  # sparse: no disk used
        fh.truncate(_limits.MAX_TARGETS_BYTES + 1)
    assert main(_ik_argv(big, out)) == 2
    assert f"holds {_limits.MAX_TARGETS_BYTES + 1} bytes, more than the" in capsys.readouterr().err
    monkeypatch.setattr(_limits, "MAX_IK_TARGETS", 2)
    assert main(_ik_argv(_targets(tmp_path, [(0.065, 0.080)] * 3), out)) == 2
    assert "holds more than the 2 targets allowed (the limit MAX_IK_TARGETS)" in capsys.readouterr().err
    monkeypatch.setattr(_limits, "MAX_GA_TARGETS", 1)
    argv = ["ik", "--finger", "index", "--method", "ga", "--targets", str(_targets(tmp_path, [(0.065, 0.08)] * 2))]
    assert main([*argv, "--out", str(out)]) == 2
    assert "solves at most 1 targets at once (the limit MAX_GA_TARGETS" in capsys.readouterr().err
    assert not out.exists()
