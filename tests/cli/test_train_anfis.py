"""``smarthand train-anfis``: a trained model that ``smarthand ik --model`` then uses."""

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
