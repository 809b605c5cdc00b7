"""``smarthand ik``: solutions of the targets, unreachable ones flagged, bad target files refused."""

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
