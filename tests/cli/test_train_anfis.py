"""``smarthand train-anfis``: a trained model that ``smarthand ik --model`` then uses."""

import io
import sys
import time

from smarthand.cli.main import main


def _targets(tmp_path, rows):
    path = tmp_path / "targets.csv"
    path.write_text("x,y\n" + "".join(f"{x!r},{y!r}\n" for x, y in rows))
    return path


def test_train_anfis_then_use_the_model(tmp_path, capsys):
    model = tmp_path / "index.npz"
    assert main(["train-anfis", "--finger", "index", "--out", str(model)]) == 0
    assert "saved to" in capsys.readouterr().out
    tin = _targets(tmp_path, [(0.065, 0.080)])
    out = tmp_path / "o.csv"
    assert (
        main(
            [
                "ik",
                "--finger",
                "index",
                "--method",
                "anfis",
                "--model",
                str(model),
                "--targets",
                str(tin),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert out.read_text().splitlines()[1].endswith(",true")
    # a model of the index finger is refused for the thumb
    assert (
        main(
            [
                "ik",
                "--finger",
                "thumb",
                "--method",
                "anfis",
                "--model",
                str(model),
                "--targets",
                str(tin),
                "--out",
                str(tmp_path / "o2.csv"),
            ]
        )
        == 2
    )
    assert "was trained for finger 'index'" in capsys.readouterr().err
    # and an existing file is not overwritten without --force
    assert main(["train-anfis", "--finger", "index", "--out", str(model)]) == 2
    assert "already exists; pass --force" in capsys.readouterr().err


class _Terminal(io.StringIO):
    """A stderr that says it is a terminal, recording what a progress bar draws."""

    def isatty(self) -> bool:
        return True


def test_progress_is_quiet_in_a_pipe_and_rate_limited_on_a_terminal(tmp_path, capsys, monkeypatch):
    from smarthand.cli.train_anfis import PROGRESS_INTERVAL

    # piped (as pytest captures it): the final line only, no bar
    assert main(["train-anfis", "--finger", "thumb", "--out", str(tmp_path / "piped.npz")]) == 0
    captured = capsys.readouterr()
    assert "training ANFIS" not in captured.err and "\r" not in captured.err and "saved to" in captured.out
    # on a terminal: redrawn at most every PROGRESS_INTERVAL seconds, not once per epoch (100 for the thumb)
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    start = time.perf_counter()
    assert main(["train-anfis", "--finger", "thumb", "--out", str(tmp_path / "tty.npz")]) == 0
    elapsed = time.perf_counter() - start
    draws = terminal.getvalue().count("\r")
    assert "training ANFIS (thumb)" in terminal.getvalue() and "100/100" in terminal.getvalue()
    assert 1 <= draws <= elapsed / PROGRESS_INTERVAL + 3, (draws, elapsed)
