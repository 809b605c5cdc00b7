"""``smarthand config show``: the default scenario (the paper's Table 1), or a preset's, as TOML to start from."""

from __future__ import annotations

import argparse
import sys

from smarthand.models.scenario_files import default_scenario_text, preset_text

__all__ = ["cmd_config_show"]


def cmd_config_show(args: argparse.Namespace) -> int:
    """Print the default scenario as TOML, or with ``--preset`` the preset's file (merged over it by every command).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``config show`` command line.

    Returns
    -------
    int
        The exit code, 0.
    """
    preset = getattr(args, "preset", "paper")
    sys.stdout.write(default_scenario_text() if preset == "paper" else preset_text(preset))
    return 0
