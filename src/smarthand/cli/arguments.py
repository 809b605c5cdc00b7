"""From the parsed command line to the library's inputs: the scenario of ``--config`` and ``--preset``, a finger.

Also the command line's language: a library message names a parameter (`` `dt` ``), the command line's
names the option that set it (``--dt``) — `in_cli_language` translates one into the other.
"""

from __future__ import annotations

import argparse
import functools
import re
from collections.abc import Callable, Sequence

from smarthand._validation import SmarthandError
from smarthand.models.scenario import Scenario, ScenarioError
from smarthand.simulation import validated_scenario

__all__ = ["check_finger", "check_ik", "in_cli_language", "scenario_from_args"]

#: A backquoted Python name in a library message: `` `dt_out` ``.
_PARAMETER = re.compile(r"`([A-Za-z_]\w*)`")
#: Entries of a parsed command line that are not options.
_NOT_OPTIONS = frozenset({"func", "command", "config_command", "study_command"})


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The command's scenario: ``--config`` merged over ``--preset``, validated before any work.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line: ``config`` and, where the command has it, ``preset`` (else the paper's).

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        Every problem of the file at once.
    SmarthandError
        For a ``--config`` that names no file (the empty string).
    """
    if args.config is not None and not args.config.strip():
        raise SmarthandError(f"--config must name a scenario TOML file, got {args.config!r}")
    presets = {"preset": args.preset} if "preset" in vars(args) else {}
    return validated_scenario(args.config, **presets)


def check_finger(scenario: Scenario, finger: str) -> None:
    """Refuse a ``--finger`` the scenario does not have.

    Parameters
    ----------
    scenario : Scenario
    finger : str
        The ``--finger`` given.
    """
    if finger not in scenario.fingers:
        raise SmarthandError(f"--finger must be one of {sorted(scenario.fingers)}, got {finger!r}")


def check_ik(scenario: Scenario, fingers: Sequence[str], method: str | None) -> None:
    """Refuse, before any work, an ``--ik`` that a finger's model cannot take (analytic IK on three links).

    Each method but ``anfis`` (which trains, and whose options the scenario validates) is built for every
    finger, as the runs will build it.

    Parameters
    ----------
    scenario : Scenario
    fingers : sequence of str
        Keys of ``scenario.fingers``: the fingers the command runs with `method`.
    method : str, optional
        The ``--ik`` given (None: each finger's own, checked with the scenario).
    """
    if method is None:
        return
    if method == "anfis":
        spatial = [name for name in fingers if scenario.fingers[name].spatial]
        if spatial:
            raise SmarthandError(
                f"--ik anfis is not available on a hand's fingers yet ({spatial[0]!r} is a spatial chain); use newton, "
                "analytic or ga"
            )
        return
    from smarthand.kinematics.finger_ik import make_finger_ik_solver

    for name in fingers:
        try:
            make_finger_ik_solver(method, scenario.fingers[name].finger)
        except SmarthandError as exc:
            raise SmarthandError(f"--ik {method} cannot solve finger {name!r}: {exc}") from None


def in_cli_language(
    command: Callable[[argparse.Namespace], int], **aliases: str
) -> Callable[[argparse.Namespace], int]:
    """`command`, its error messages naming the command line's options instead of the library's parameters.

    A library message names the parameter it checked: ``"`dt` must be a positive number [s], got 0.0"``.
    Raised through a command, every backquoted name that is one of the command's options (``dt_out``
    becomes ``--dt-out``) or one of `aliases` is replaced by the option: ``"--dt must be a positive
    number [s], got 0.0"``; so in each line of a `ScenarioError` (scenario keys, not backquoted, stay).
    The library's messages themselves are unchanged.

    Parameters
    ----------
    command : callable
        ``command(args) -> int``, a command's function.
    **aliases : str
        Library parameters that are set by an option of another name, e.g. ``path="--model"``.

    Returns
    -------
    callable
        ``command`` with its messages translated; it keeps its name, module and docstring.
    """

    @functools.wraps(command)
    def run(args: argparse.Namespace) -> int:
        try:
            return command(args)
        except SmarthandError as exc:
            options = {name: "--" + name.replace("_", "-") for name in vars(args) if name not in _NOT_OPTIONS}
            options.update(aliases)

            def translate(text: str) -> str:
                return _PARAMETER.sub(lambda m: options.get(m.group(1), m.group(0)), text)

            if isinstance(exc, ScenarioError):
                exc.errors = [translate(line) for line in exc.errors]
                exc.args = ("; ".join(exc.errors),)
            elif len(exc.args) == 1 and isinstance(exc.args[0], str):
                exc.args = (translate(exc.args[0]),)
            raise

    return run
