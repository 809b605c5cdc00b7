"""``smarthand export c``: a controller written as C99 with its record, all three files or none, never over data."""

import contextlib
import io
import json
import re

import pytest

from smarthand.cli.main import main
from smarthand.export.c_code import export_c
from smarthand.models import default_scenario


def _run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["export", "c", *argv])
    return code, out.getvalue(), err.getvalue()


def test_the_files_are_the_librarys_text_with_a_record(tmp_path):
    out = tmp_path / "fw"
    code, stdout, err = _run("--finger", "index", "--controller", "lqr", "--gain-tol", "1e-6", "--out", str(out))
    assert (code, err) == (0, "")
    ex = export_c(default_scenario(), "index", "lqr", gain_tol=1e-6)
    assert sorted(p.name for p in out.iterdir()) == ["smarthand_index.c", "smarthand_index.h", "smarthand_index.json"]
    assert (out / "smarthand_index.h").read_text() == ex.header
    assert (out / "smarthand_index.c").read_text() == ex.source
    record = json.loads((out / "smarthand_index.json").read_text())
    assert record["gain_table"]["nodes"] == ex.table_nodes and record["gain_table"]["bytes"] == ex.table_bytes
    assert record["operations_per_step"]["flops"] == ex.operations.flops
    assert record["precision"] == "float64" and record["scenario"] is not None
    assert stdout == (
        f"lqr/index (3 joints, float64): smarthand_index.h and smarthand_index.c to {out}; "
        f"{ex.operations.flops} flops and 6 sin/cos per step, gain table {ex.table_nodes} nodes "
        f"({ex.table_bytes} bytes)\n"
    )


def test_a_config_file_sets_the_model_and_float32_is_float_throughout(tmp_path):
    cfg = tmp_path / "my.toml"
    cfg.write_text("[controllers.pd]\nkp = 400.0\nkd = 40.0\n")
    code, _, err = _run("--finger", "thumb", "--controller", "pd", "--config", str(cfg), "--precision", "float32",
                        "--out", str(tmp_path / "o"))  # fmt: skip
    assert (code, err) == (0, "")
    text = (tmp_path / "o" / "smarthand_thumb.c").read_text()
    assert "{400.0f, 0.0f, 40.0f, 0.0f}" in text and "double" not in text


def test_the_realistic_preset_is_exported_with_its_model(tmp_path):
    # the realistic hand is in a cup-grasp orientation, gravity 0 in the flexion plane: its model says so
    code, _, err = _run("--finger", "index", "--controller", "lqr_inf", "--preset", "realistic",
                        "--out", str(tmp_path))  # fmt: skip
    assert (code, err) == (0, "")
    from smarthand.simulation import validated_scenario

    ex = export_c(validated_scenario(None, preset="realistic"), "index", "lqr_inf")
    assert (tmp_path / "smarthand_index.c").read_text() == ex.source
    assert "gravity 0 m/s^2" in ex.header and "gravity 9.81 m/s^2" in export_c(default_scenario(), "index", "pd").header


def test_existing_files_are_refused_and_replaced_with_force(tmp_path):
    out = tmp_path / "o"
    assert _run("--finger", "thumb", "--controller", "pd", "--out", str(out))[0] == 0
    before = (out / "smarthand_thumb.c").read_text()
    code, _, err = _run("--finger", "thumb", "--controller", "pid", "--out", str(out))
    assert code == 2 and err == (
        f"smarthand: error: output file '{out / 'smarthand_thumb.h'}' already exists; pass --force to replace it\n"
    )
    assert (out / "smarthand_thumb.c").read_text() == before
    assert _run("--finger", "thumb", "--controller", "pid", "--out", str(out), "--force")[0] == 0
    assert "KI" in (out / "smarthand_thumb.c").read_text()


@pytest.mark.parametrize(
    ("argv", "line"),
    [
        (["--finger", "pinky", "--controller", "pd"], "--finger must be one of ['index', 'thumb'], got 'pinky'"),
        (["--finger", "thumb", "--controller", "pid_ga"],
         "--controller must be one of ['lqr', 'lqr_inf', 'pd', 'pid'], got 'pid_ga'"),
        (["--finger", "thumb", "--controller", "pd", "--precision", "half"],
         "--precision must be one of ['float64', 'float32'], got 'half'"),
        (["--finger", "thumb", "--controller", "pd", "--gain-tol", "1e-6"],
         "--gain-tol applies to --controller lqr only, got --controller pd"),
        (["--finger", "thumb", "--controller", "lqr", "--gain-tol", "0.5"],
         "--gain-tol must be a number in [1e-12, 1e-2], got 0.5"),
        (["--finger", "thumb", "--controller", "lqr", "--preset", "nope"],
         "--preset must be one of ['paper', 'realistic', 'five-finger', 'anatomical'], got 'nope'"),
        (["--finger", "pinky", "--controller", "lqr", "--preset", "five-finger"],
         "--finger must be one of ['thumb', 'index', 'middle', 'ring', 'little'] (hand preset five-finger), "
         "got 'pinky'"),
        (["--finger", "index", "--controller", "pd", "--preset", "anatomical", "--config", "x.toml"],
         "--config cannot be combined with the hand preset --preset anatomical: its controllers are the "
         "preset's own (pid, Q, R, F, with the paper's horizon and PD gains)"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_naming_the_option_and_nothing_is_written(tmp_path, argv, line):
    out = tmp_path / "o"
    code, stdout, err = _run(*argv, "--out", str(out))
    assert (code, stdout) == (2, "") and err == f"smarthand: error: {line}\n"
    assert not out.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["--finger", "pinky", "--controller", "pd"],
        ["--finger", "thumb", "--controller", "pid_ga"],
        ["--finger", "thumb", "--controller", "pd", "--precision", "half"],
        ["--finger", "thumb", "--controller", "pd", "--gain-tol", "1e-6"],
        ["--finger", "thumb", "--controller", "lqr", "--gain-tol", "0.5"],
        ["--finger", "thumb", "--controller", "lqr", "--preset", "nope"],
        ["--finger", "pinky", "--controller", "lqr", "--preset", "five-finger"],
        ["--finger", "index", "--controller", "pd", "--preset", "anatomical", "--config", "x.toml"],
    ],
)
def test_the_command_raises_the_line_it_prints(tmp_path, argv):
    # the same lines as above, raised by the command itself (what `main` prints after "smarthand: error: ")
    from smarthand._validation import SmarthandError
    from smarthand.cli.main import build_parser

    code, _, err = _run(*argv, "--out", str(tmp_path / "o"))
    line = err.removeprefix("smarthand: error: ").rstrip("\n")
    args = build_parser().parse_args(["export", "c", *argv, "--out", str(tmp_path / "o")])
    with pytest.raises(SmarthandError, match="^" + re.escape(line) + "$"):
        args.func(args)


def test_an_out_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = _run("--finger", "thumb", "--controller", "pd", "--out", str(f))
    assert code == 2 and err == f"smarthand: error: --out must be a directory, got the file {str(f)!r}\n"
    assert f.read_text() == "x"
    from smarthand._validation import SmarthandError
    from smarthand.cli.main import build_parser

    args = build_parser().parse_args(["export", "c", "--finger", "thumb", "--controller", "pd", "--out", str(f)])
    with pytest.raises(SmarthandError, match=r"^--out must be a directory, got the file "):
        args.func(args)


def test_a_spatial_finger_of_a_hand_preset_is_the_librarys_text(tmp_path):
    from smarthand.export.c_code import export_hand_c

    out = tmp_path / "o"
    code, stdout, err = _run("--finger", "middle", "--controller", "pid", "--preset", "five-finger", "--precision",
                             "float32", "--out", str(out))  # fmt: skip
    assert (code, err) == (0, "")
    ex = export_hand_c("five-finger", "middle", "pid", precision="float32")
    assert (out / "smarthand_middle.c").read_text() == ex.source
    record = json.loads((out / "smarthand_middle.json").read_text())
    assert record["model"] == "spatial, hand preset five-finger" and record["joints"] == 3
