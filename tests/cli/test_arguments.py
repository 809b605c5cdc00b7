"""From the command line to the library's inputs: one scenario loader for every command, ``--preset`` honoured."""

import argparse
import re

import pytest

from smarthand import SmarthandError
from smarthand.cli.arguments import check_finger, in_cli_language, scenario_from_args
from smarthand.models import load_scenario


def test_the_scenario_is_config_over_preset_where_the_command_has_a_preset(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 1.5\n")
    realistic = scenario_from_args(argparse.Namespace(config=str(cfg), preset="realistic"))
    assert realistic == load_scenario(cfg, preset="realistic") and realistic.tf == 1.5
    assert (
        realistic.conditions.actuator.torque_limit
        == load_scenario(None, preset="realistic").conditions.actuator.torque_limit
    )
    # a command without --preset runs the paper's scenario under its --config
    paper = scenario_from_args(argparse.Namespace(config=str(cfg)))
    assert paper == load_scenario(cfg) and paper != realistic
    assert scenario_from_args(argparse.Namespace(config=None)) == load_scenario(None)


def test_a_finger_the_scenario_lacks_is_refused():
    scenario = load_scenario(None)
    check_finger(scenario, "thumb")
    with pytest.raises(SmarthandError, match=r"--finger must be one of \['index', 'thumb'\], got 'pinky'"):
        check_finger(scenario, "pinky")


# --- the command line's language: flags, not Python parameters -------------------------------------------


def test_library_parameters_are_named_by_the_flags_that_set_them():
    from smarthand.models import ScenarioError

    def command(args):
        raise SmarthandError(args.message)

    args = argparse.Namespace(dt=0.0, dt_out=1.0, scheduler="nan", message="", func=None, command="x")
    run = in_cli_language(command, path="--model")
    assert run.__name__ == "command" and run.__module__ == __name__
    for message, expected in [
        ("`dt` must be a positive number [s], got 0.0", "--dt must be a positive number [s], got 0.0"),
        ("`dt_out` must give at most 1e+07 samples, not `dt`", "--dt-out must give at most 1e+07 samples, not --dt"),
        ("`path` '' is not a file", "--model '' is not a file"),
        (
            "`scheduler` 'nan': cannot connect to a Dask scheduler",
            "--scheduler 'nan': cannot connect to a Dask scheduler",
        ),
        (
            "`tf` must be finite; `func` and `command` are not options",
            "`tf` must be finite; `func` and `command` are not options",
        ),
    ]:
        args.message = message
        with pytest.raises(SmarthandError) as raised:
            run(args)
        assert str(raised.value) == expected

    # a scenario's lines name its keys, which stay; the library's parameters in them become flags
    def scenario_command(args):
        raise ScenarioError(["simulation.dt_out: must be > 0, got `tf`", "`dt`: the RK4 step 0.001 s is too long"])

    with pytest.raises(ScenarioError) as raised:
        in_cli_language(scenario_command)(args)
    expected = ["simulation.dt_out: must be > 0, got `tf`", "--dt: the RK4 step 0.001 s is too long"]
    assert raised.value.errors == expected and str(raised.value) == "; ".join(expected)


#: A bad value of a flag, and the message that must name the flag (not the library's parameter).
BAD_FLAGS = {
    "reproduce --dt 0": (["reproduce", "--dt", "0", "--out", "o"], r"--dt must be a positive number \[s\], got 0\.0"),
    "reproduce --dt nan": (
        ["reproduce", "--dt", "nan", "--out", "o"],
        r"--dt must be a positive number \[s\], got nan",
    ),
    "reproduce --dt 1e-308": (
        ["reproduce", "--dt", "1e-308", "--out", "o"],
        r"--dt must give at most 2e\+06 RK4 steps over \[t0, tf\]: at least 1e-05 s, got 1e-308",
    ),
    "simulate --dt -1": (
        ["simulate", "--finger", "thumb", "--controller", "pid", "--dt", "-1", "--out", "o.csv"],
        r"--dt must be a positive number \[s\], got -1\.0",
    ),
    "simulate --dt-out 1e-308": (
        ["simulate", "--finger", "thumb", "--controller", "pid", "--dt-out", "1e-308", "--out", "o.csv"],
        r"--dt-out must give at most 2e\+06 RK4 steps over \[t0, tf\] = \[0, 20\] s: at least 1e-05 s, got 1e-308",
    ),
    "simulate --engine scipy --dt-out 1e-9": (
        ["simulate", "--finger", "thumb", "--controller", "pid", "--engine", "scipy", "--dt-out", "1e-9"]
        + ["--out", "o.csv"],
        r"--dt-out must be > 0 and give at most 1e\+07 samples \[s\], got 1e-09",
    ),
    "reproduce --ik analytic": (
        ["reproduce", "--ik", "analytic", "--out", "o"],
        r"--ik analytic cannot solve finger 'index': analytic inverse kinematics needs a two-link finger",
    ),
    "simulate --ik analytic": (
        ["simulate", "--finger", "index", "--controller", "pid", "--ik", "analytic", "--out", "o.csv"],
        r"--ik analytic cannot solve finger 'index': analytic inverse kinematics needs a two-link finger",
    ),
    "ik --model ''": (
        ["ik", "--finger", "thumb", "--method", "anfis", "--model", "", "--targets", "t.csv", "--out", "o.csv"],
        r"--model '' is not a file",
    ),
    "ik --targets ''": (
        ["ik", "--finger", "thumb", "--method", "newton", "--targets", "", "--out", "o.csv"],
        r"--targets '': cannot read it: No such file or directory",
    ),
    "--config ''": (["equations", "--finger", "thumb", "--config", ""], r"--config must name a scenario TOML file"),
    "ik-benchmark --seed -1": (["ik-benchmark", "--seed", "-1"], r"--seed must be a non-negative integer, got -1"),
    "ik-benchmark --ga-targets 0": (
        ["ik-benchmark", "--ga-targets", "0"],
        r"--ga-targets must be in \[1, 1000\] \(the limit MAX_GA_TARGETS\), got 0",
    ),
    "ik-benchmark --n-targets 1e30": (
        ["ik-benchmark", "--n-targets", str(10**30)],
        r"--n-targets must be at most 100000 \(the limit MAX_IK_TARGETS\), got 1000000000000000000000000000000",
    ),
}


@pytest.mark.parametrize("case", list(BAD_FLAGS))
def test_a_bad_flag_value_is_refused_naming_the_flag(tmp_path, monkeypatch, capsys, case):
    from smarthand.cli.main import build_parser, main

    monkeypatch.chdir(tmp_path)
    (tmp_path / "t.csv").write_text("x,y\n0.04,0.06\n")
    argv, match = BAD_FLAGS[case]
    assert main(argv) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("smarthand: error: ")]
    assert len(errors) == 1 and "Traceback" not in err, err
    assert re.search(match, errors[0]) and "`" not in errors[0], errors[0]
    args = build_parser().parse_args(argv)
    with pytest.raises(SmarthandError, match=match):
        args.func(args)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]  # nothing written
