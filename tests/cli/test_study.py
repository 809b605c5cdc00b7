"""``smarthand study robustness`` and ``smarthand study sweep``: what they write, and clean refusals."""

import csv
import json
import re
import sys

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.cli.main import build_parser, main


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def short_config(tmp_path, extra=""):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 1.0\n" + extra)
    return str(cfg)


def test_robustness_writes_tables_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "study"
    code = main(
        ["study", "robustness", "--n", "3", "--controllers", "pid,lqr_inf", "--duration", "1", "--duration", "0.5"]
        + ["--config", short_config(tmp_path), "--out", str(out), "--seed", "4"]
    )
    assert code == 0
    captured = capsys.readouterr()
    assert "robustness" in captured.err and "24/24" in captured.err  # the progress bar (with its ETA) on stderr
    names = {p.name for p in out.iterdir()}
    assert names == {
        "results.csv",
        "summary.csv",
        "summary.md",
        "study.json",
        "report.html",
        "box_1s.png",
        "box_0.5s.png",
        "worst_1s.png",
        "worst_0.5s.png",
        ".smarthand-output.json",  # what smarthand wrote there, for --force
    }
    rows = read_csv(out / "results.csv")
    assert len(rows) == 2 * 2 * 3 * 5  # durations x controllers x runs x joints (2 + 3)
    assert {r["controller"] for r in rows} == {"pid", "lqr_inf"} and all(r["success"] == "true" for r in rows)
    assert all(0.8 <= float(r["mass_factor"]) <= 1.2 for r in rows)
    summary = read_csv(out / "summary.csv")
    assert len(summary) == 2 * 2 * 2 and all(s["failed"] == "0" for s in summary)
    record = json.loads((out / "study.json").read_text())
    assert record["n_simulations"] == 24 and record["arguments"]["seed"] == 4 and len(record["noise_seeds"]) == 3
    assert "| duration_s | controller | finger |" in captured.out


def test_robustness_of_the_tuned_pid_draws_its_worst_run(tmp_path, capsys):
    # pid_ga is tuned before the runs; its worst run is run again on the tuned scenario for the figure
    ga = "[controllers.pid_ga]\npopsize = 4\nmaxiter = 2\n"
    out = tmp_path / "study"
    args = ["study", "robustness", "--n", "2", "--controllers", "pid_ga", "--fingers", "thumb"]
    assert main(args + ["--config", short_config(tmp_path, ga), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "tuning pid_ga for thumb, 1 s motion (differential evolution) ..." in captured.out
    assert {"worst_1s.png", "box_1s.png"} <= {p.name for p in out.iterdir()}
    record = json.loads((out / "study.json").read_text())
    assert set(record["pid_ga_gains"]["1"]["thumb"]) == {"kp", "ki", "kd"}
    assert {r["controller"] for r in read_csv(out / "results.csv")} == {"pid_ga"}


def test_robustness_parquet_reads_back_as_the_csv(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet", reason="needs pyarrow: pip install 'smarthand[parquet]'")

    args = ["study", "robustness", "--n", "2", "--controllers", "pd", "--fingers", "thumb"]
    args += ["--config", short_config(tmp_path)]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    assert main(args + ["--out", str(tmp_path / "b"), "--format", "parquet"]) == 0
    rows = read_csv(tmp_path / "a" / "results.csv")
    table = pq.read_table(tmp_path / "b" / "results.parquet").to_pydict()
    assert len(table["rms_error_rad"]) == len(rows) == 4
    np.testing.assert_array_equal(table["rms_error_rad"], [float(r["rms_error_rad"]) for r in rows])
    assert table["controller"] == ["pd"] * 4


def test_sweep_writes_heatmaps_and_the_best_point(tmp_path, capsys):
    out = tmp_path / "sweep"
    code = main(
        ["study", "sweep", "--controller", "pid", "--x", "kp=10:1000:3", "--y", "kd=lin:10:30:2"]
        + ["--config", short_config(tmp_path), "--fingers", "thumb", "--out", str(out)]
    )
    assert code == 0
    assert {p.name for p in out.iterdir()} == {
        "results.csv",
        "summary.csv",
        "summary.md",
        "study.json",
        "report.html",
        "heatmap_thumb.png",
        ".smarthand-output.json",  # what smarthand wrote there, for --force
    }
    rows = read_csv(out / "results.csv")
    assert sorted({float(r["kp"]) for r in rows}) == pytest.approx([10.0, 100.0, 1000.0])
    assert sorted({float(r["kd"]) for r in rows}) == [10.0, 30.0]
    best = read_csv(out / "summary.csv")[0]
    grid = np.array(json.loads((out / "study.json").read_text())["cost_grids"]["thumb"])
    assert float(best["ise_rad2_s"]) == pytest.approx(np.min(grid), rel=1e-12)


BAD = [
    (["robustness", "--n", "0"], r"--n must be an integer >= 1, got 0"),
    (["robustness", "--n", "2", "--mass", "1.5"], r"--mass must be a relative half-width in \[0, 1\), got 1.5"),
    (["robustness", "--n", "2", "--controllers", "pid,foo"], r"--controllers must name controllers of .*got 'foo'"),
    (
        ["robustness", "--n", "2", "--fingers", "pinky"],
        r"--fingers must name fingers of \['index', 'thumb'\], got 'pinky'",
    ),
    (["robustness", "--n", "2", "--duration", "-1"], r"--duration must be a number of seconds in \(0, 1e4\], got -1.0"),
    (["robustness", "--n", "2", "--dt", "0"], r"--dt must be a positive number of seconds, got 0.0"),
    (["robustness", "--n", "2", "--chunk-size", "0"], r"--chunk-size must be an integer >= 1, got 0"),
    (["robustness", "--n", "2", "--seed", "-1"], r"--seed must be a non-negative integer, got -1"),
    (["robustness", "--n", "2", "--controllers", " , "], r"--controllers must be a comma-separated list, got ' , '"),
    (["sweep", "--controller", "pid", "--x", "kp", "--y", "kd=1"], r"--x must be PARAM=LOW:HIGH:COUNT or PARAM=V1,V2"),
    (["sweep", "--controller", "pid", "--x", "kp=1,-2", "--y", "kd=1"], r"--x values must be positive numbers"),
    (["sweep", "--controller", "pid", "--x", "kp=1:10", "--y", "kd=1,2"], r"--x must be PARAM=LOW:HIGH:COUNT"),
    (["sweep", "--controller", "pid", "--x", "kp=0:10:3", "--y", "kd=1,2"], r"with 0 < LOW <= HIGH, got 'kp=0:10:3'"),
    (["sweep", "--controller", "pid", "--x", "q_scale=1,2", "--y", "kd=1"], r"--x parameter of pid must be one of"),
    (["sweep", "--controller", "pid", "--x", "kp=1,2", "--y", "kp=3"], r"--x and --y must sweep two different"),
    (
        ["sweep", "--controller", "lqr", "--x", "kp=1,2", "--y", "kd=3"],
        r"--x parameter of lqr must be one of \['q_scale'",
    ),
    (
        ["sweep", "--controller", "pid_ga", "--x", "kp=1", "--y", "kd=3"],
        r"--controller must be one of \['lqr', 'lqr_inf'",
    ),
]


@pytest.mark.parametrize(("args", "match"), BAD, ids=[m[:40] for _, m in BAD])
def test_bad_study_arguments_are_one_line_errors(tmp_path, capsys, args, match):
    out = tmp_path / "out"
    code = main(["study", *args, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and re.search(match, lines[0]), err
    assert "Traceback" not in err and not out.exists()
    # the same message from the command's function itself
    parsed = build_parser().parse_args(["study", *args, "--out", str(out)])
    with pytest.raises(SmarthandError, match=match):
        parsed.func(parsed)


@pytest.mark.parametrize(
    ("option", "module", "match"),
    [
        (["--format", "parquet"], "pyarrow", r"--format parquet needs pyarrow: pip install 'smarthand\[parquet\]'"),
        (["--scheduler", "tcp://h:1"], "distributed", r"--scheduler needs Dask's distributed: pip install"),
    ],
)
def test_a_missing_optional_dependency_is_named_with_its_install_hint(tmp_path, monkeypatch, option, module, match):
    monkeypatch.setitem(sys.modules, module, None)  # as if it were not installed
    parsed = build_parser().parse_args(["study", "robustness", "--n", "1", "--out", str(tmp_path / "o"), *option])
    with pytest.raises(SmarthandError, match=match):
        parsed.func(parsed)


def test_existing_output_is_refused_before_any_work(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    code = main(["study", "robustness", "--n", "100000", "--out", str(out)])
    assert code == 2
    assert "already exists; pass --force to replace it" in capsys.readouterr().err


def test_unreachable_scheduler_is_a_clean_error(tmp_path, capsys):
    pytest.importorskip("distributed", reason="needs Dask's distributed: pip install 'smarthand[dask]'")
    out = tmp_path / "out"
    args = ["study", "robustness", "--n", "1", "--controllers", "pd", "--fingers", "thumb"]
    args += ["--config", short_config(tmp_path), "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--scheduler 'tcp://127.0.0.1:9': cannot connect to a Dask scheduler" in err and not out.exists()
    from smarthand.analysis.batches import run_batches

    with pytest.raises(SmarthandError, match=r"`scheduler` 'tcp://127\.0\.0\.1:9': cannot connect to a Dask scheduler"):
        run_batches([], dt=1e-3, scheduler="tcp://127.0.0.1:9")


# --- sizes that exhaust the machine, and studies whose runs all fail (issue 11) --------------------------------------


@pytest.mark.parametrize(
    ("args", "match"),
    [
        # drew 1e9 plants and ended in an ArrayMemoryError traceback (7.45 GiB for the noise seeds alone)
        (
            ["robustness", "--n", "1000000000"],
            r"^smarthand: error: --n 1000000000 \(4 controllers x 2 fingers x 1 durations\) gives 8000000000 runs, "
            r"more than the 1000000 allowed \(the limit MAX_RUNS\)$",
        ),
        (
            ["robustness", "--n", "100000"],
            r"gives 800000 runs and 2000000 table rows, .*\(the limit MAX_STUDY_BYTES\)$",
        ),
        (
            ["sweep", "--controller", "pid", "--x", "kp=1:100:100000000", "--y", "kd=1,2"],
            r"^smarthand: error: --x must have at most 1000 values \(the limit MAX_AXIS_POINTS\), got 100000000$",
        ),
        (
            ["sweep", "--controller", "pid", "--x", "kp=1:100:1000", "--y", "kd=1:100:1000"],
            r"--x x --y = 1000 x 1000 points x 2 fingers gives 2000000 runs, more than the 1000000 allowed",
        ),
    ],
)
def test_studies_too_large_are_refused_under_a_memory_limit(tmp_path, args, match):
    from limited import assert_refused, run_limited

    proc = run_limited(["study", *args, "--out", str(tmp_path / "out")], cwd=tmp_path, timeout=60)
    assert_refused(proc, match)
    assert list(tmp_path.iterdir()) == []


def test_a_step_too_long_for_the_controller_is_refused_naming_the_flag(tmp_path, capsys):
    args = ["study", "robustness", "--n", "2", "--controllers", "pid_torque", "--fingers", "index", "--dt", "0.01"]
    assert main([*args, "--config", short_config(tmp_path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "smarthand: error: --dt: the RK4 step 0.01 s is too long for controller 'pid_torque' on finger 'index'"
    )
    assert not (tmp_path / "out").exists()


def test_a_study_in_which_every_run_fails_exits_1_and_says_why(tmp_path, capsys):
    # a disturbance no actuator can hold (1e4 N m): every run diverges; the results are still written
    out = tmp_path / "study"
    cfg = short_config(tmp_path, "[conditions.disturbance]\nconstant = 10000.0\n")
    code = main(["study", "robustness", "--n", "2", "--controllers", "pid,lqr", "--config", cfg, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    lines = [line for line in err.splitlines() if line.startswith(("smarthand:", "  "))]  # not the progress bar
    assert lines[0] == "smarthand: error: every run failed: 8 of 8 runs, by reason:"
    assert [line.split(":")[0] for line in lines[1:]] == ["  pid/thumb", "  pid/index", "  lqr/thumb", "  lqr/index"]
    assert all(": 2 runs: the simulation diverged at t = " in line for line in lines[1:])
    assert {"results.csv", "study.json"} <= {p.name for p in out.iterdir()}
    assert json.loads((out / "study.json").read_text())["failed_simulations"] == 8


def test_a_sweeps_failed_points_are_printed_with_their_reasons(tmp_path, capsys):
    out = tmp_path / "sweep"
    cfg = short_config(tmp_path, "[conditions.control]\nrate = 100.0\n")
    args = ["study", "sweep", "--controller", "pid", "--x", "kp=100", "--y", "kd=30,300", "--fingers", "thumb"]
    assert main([*args, "--config", cfg, "--out", str(out)]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith(("smarthand:", "  "))]
    assert err[0] == "smarthand: warning: some runs failed: 1 of 2 points, by reason:"
    assert err[1].startswith("  thumb: 1 points: conditions.control.rate: 100 Hz is too slow for controller 'pid'")
    assert read_csv(out / "summary.csv")[0]["failed_points"] == "1"
