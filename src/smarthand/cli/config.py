"""``smarthand config show``: the default scenario (the paper's Table 1) as a TOML file to start from."""

from __future__ import annotations

import argparse
import sys

from smarthand.models.scenario_files import default_scenario_text

__all__ = ["cmd_config_show"]


def cmd_config_show(args: argparse.Namespace) -> int:
    """Print the default scenario as TOML.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``config show`` command line (no options).

    Returns
    -------
    int
        The exit code, 0.
    """
    sys.stdout.write(default_scenario_text())
    return 0
