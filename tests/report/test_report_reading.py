"""Reading an output directory: what reproduce and the studies wrote comes back as written, or a clear refusal.

Oracles: the files themselves (the CSVs' own ``e = q_des - q`` column, metrics.json's run list), the scenario
compared by value with the one the command ran, and the command line's file naming.
"""

import json
import shutil

import numpy as np
import pytest

from smarthand.cli.output import scenario_record
from smarthand.models import default_scenario, load_scenario
from smarthand.report import ReportInputError, read_output_directory, scenario_from_record
from smarthand.report.reading import read_run_csv, run_file_stem


def test_the_paper_study_reads_back_every_run(paper_dir):
    out = read_output_directory(paper_dir)
    record = json.loads((paper_dir / "metrics.json").read_text())
    assert out.kind == "reproduce" and out.name == "paper"
    assert list(out.runs) == list(record["runs"])  # every run, in the record's order
    for key, run in out.runs.items():
        assert (run.controller, run.finger) == tuple(key.rsplit("/", 1))
        n = 2 if run.finger == "thumb" else 3
        assert run.q.shape == run.q_des.shape == run.tau.shape == (2001, n)
        np.testing.assert_allclose(run.e, run.q_des - run.q, atol=1e-15)  # the CSV's own column
        assert run.t[0] == 0.0 and run.t[-1] == pytest.approx(20.0)


def test_the_scenario_is_rebuilt_equal_to_the_one_that_ran(paper_dir):
    out = read_output_directory(paper_dir)
    assert out.scenario_problem is None
    assert out.scenario == default_scenario()  # scenarios compare by value
    assert out.scenario.conditions.actuator.torque_limit == np.inf  # recorded as the string "inf"


def test_scenario_from_record_inverts_the_records_spelling_of_infinity():
    sc = load_scenario(None, preset="realistic")
    rebuilt = scenario_from_record({"scenario": scenario_record(sc.raw)})
    assert rebuilt == sc and rebuilt.conditions.actuator.rate_limit == sc.conditions.actuator.rate_limit


def test_a_record_without_a_scenario_is_reported_not_guessed(paper_dir, tmp_path):
    d = tmp_path / "d"
    shutil.copytree(paper_dir, d)
    record = json.loads((d / "metrics.json").read_text())
    record["scenario"]["simulation"]["tf"] = "soon"
    (d / "metrics.json").write_text(json.dumps(record))
    out = read_output_directory(d)
    assert out.scenario is None and "simulation.tf" in out.scenario_problem


@pytest.mark.parametrize(
    ("key", "stem"),
    [("pid/thumb", "pid_thumb"), ("anfis+lqr/index", "anfis_lqr_index"), ("lqr_inf/index", "lqr_inf_index")],
)
def test_run_files_are_named_as_reproduce_names_them(key, stem):
    # the one naming: reproduce writes runs/<run_file_stem(key)>.csv (tests/cli/test_reproduce.py lists them)
    assert run_file_stem(key) == stem


def test_studies_are_told_apart(sweep_dir, robustness_dir):
    sweep, rob = read_output_directory(sweep_dir), read_output_directory(robustness_dir)
    assert (sweep.kind, rob.kind) == ("sweep", "robustness")
    assert sweep.runs == {} and rob.runs == {}
    assert [row["finger"] for row in sweep.summary] == ["thumb"]
    assert set(rob.results["controller"]) == {"pid", "lqr"} and rob.results["rms_error_rad"].dtype == float
    assert sweep.scenario is not None and sweep.scenario.tf == pytest.approx(2.0)  # the time-scaled motion


def test_not_a_directory(tmp_path):
    with pytest.raises(ReportInputError, match=r"`directory` must be an output directory .* which does not exist"):
        read_output_directory(tmp_path / "missing")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ReportInputError, match="which is not a directory"):
        read_output_directory(tmp_path / "file")


def test_a_directory_without_a_record(tmp_path):
    with pytest.raises(
        ReportInputError, match=r"holding metrics.json, study.json or grasp.json\), got .*, which holds none of them"
    ):
        read_output_directory(tmp_path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("{", r"metrics.json must be JSON, got an error at line 1, column 2"),
        ("[1, 2]", r"metrics.json must hold a JSON object, got list"),
        ('{"runs": {}}', r"metrics.json must list the runs \(a non-empty 'runs' object\)"),
    ],
)
def test_a_record_that_is_not_smarthands(tmp_path, text, match):
    (tmp_path / "metrics.json").write_text(text)
    with pytest.raises(ReportInputError, match=match):
        read_output_directory(tmp_path)


def test_a_listed_run_without_its_csv(paper_dir, tmp_path):
    d = tmp_path / "d"
    shutil.copytree(paper_dir, d)
    (d / "runs" / "lqr_index.csv").unlink()
    with pytest.raises(ReportInputError, match=r"run 'lqr/index': expected its time series in runs/lqr_index.csv"):
        read_output_directory(d)


def test_a_csv_that_is_not_a_run(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("t,x\n0,1\n")
    with pytest.raises(ReportInputError, match=r"must have the header of a run, t,q_des_1..n"):
        read_run_csv(p, "pid/thumb")
    p.write_text("t,q_des_1,q_1,dq_1,e_1,tau_1\n0,1,2,3,4,x\n1,1,2,3,4,5\n")
    with pytest.raises(ReportInputError, match="must hold numbers only"):
        read_run_csv(p, "pid/thumb")
    p.write_text("t,q_des_1,q_1,dq_1,e_1,tau_1\n0,1,2,3,4,5\n")
    with pytest.raises(ReportInputError, match=r"at least 2 rows of 6 numbers, got shape \(1, 6\)"):
        read_run_csv(p, "pid/thumb")


def test_a_record_that_is_not_utf8(tmp_path):
    (tmp_path / "study.json").write_bytes(b'{"a": "\xff"}')
    with pytest.raises(ReportInputError, match=r"study.json must be UTF-8 JSON, got a byte it cannot decode at 7"):
        read_output_directory(tmp_path)
