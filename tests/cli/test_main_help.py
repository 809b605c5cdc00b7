"""The command line's help (`smarthand.cli.main.build_parser`): plain text that says what each command does."""

import re

import pytest

from smarthand.cli.main import build_parser, main


def _help(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--help"])
    assert exit_.value.code == 0
    return capsys.readouterr().out


def test_help_is_plain_text_and_matches_what_the_commands_write(capsys):
    top = _help(capsys)
    assert "``" not in top and "`" not in top  # no raw reST: the help is printed as is
    assert "Design, simulate and compare controllers for a smart prosthetic hand." in top
    assert "figures 4-10" in top and "4-8" not in top  # reproduce writes fig4 ... fig10
    reproduce = _help(capsys, "reproduce")
    assert "figures 4-10" in reproduce and "`" not in reproduce
    simulate = _help(capsys, "simulate")
    controller = re.search(r"--controller \{[^}]+\}\n(.*?)\n  --", simulate, re.S).group(1)
    assert "lqr_inf" in controller and "pid_ga" in controller  # the choices are explained


def test_every_command_and_option_has_help():
    def walk(parser, name):
        for action in parser._actions:
            if hasattr(action, "choices") and isinstance(action.choices, dict):  # the sub-commands
                for sub_name, sub in action.choices.items():
                    walk(sub, f"{name} {sub_name}")
            elif action.option_strings:
                assert action.help, f"{name} {action.option_strings[-1]} has no help"
        assert parser.description, f"{name} has no description"

    walk(build_parser(), "smarthand")
