"""Scenario files: the packaged presets, reading a TOML file, and merging it over a preset.

A preset (`PRESETS`) is a mapping merged over the paper's scenario; a user's file is merged over the
preset (`load_scenario`); the result is built and checked by
`smarthand.models.scenario_validation.scenario_from_dict`.
"""

from __future__ import annotations

import os
import stat
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from smarthand import _limits
from smarthand.models.scenario import Scenario, ScenarioError
from smarthand.models.scenario_validation import scenario_from_dict

__all__ = ["PRESETS", "default_scenario", "default_scenario_text", "load_scenario", "preset_mapping"]


#: Packaged scenario presets: the paper's (the default), and the paper's on a realistic hand.
PRESETS = ("paper", "realistic")


def _packaged_text(name: str) -> str:
    return resources.files("smarthand.models").joinpath(f"data/{name}.toml").read_text(encoding="utf-8")


def default_scenario_text() -> str:
    """The default (paper) scenario file, as TOML text with comments."""
    return _packaged_text("paper")


def preset_mapping(name: str) -> dict[str, Any]:
    """The mapping a preset merges over the paper's scenario (``{}`` for ``"paper"``).

    ``"realistic"`` (``data/realistic.toml``) keeps the paper's fingers and motion and sets
    realistic conditions: encoder noise, a 0.015 N m torque limit, a rate limit, and control sampled at 1 kHz
    with a 1 ms delay.

    Parameters
    ----------
    name : {"paper", "realistic"}
        One of `PRESETS`.

    Raises
    ------
    ScenarioError
        If `name` is not a preset.
    """
    if name not in PRESETS:
        raise ScenarioError([f"preset: must be one of {list(PRESETS)}, got {name!r}"])
    if name == "paper":
        return {}
    return tomllib.loads(_packaged_text(name))


def _overlay(base: dict, top: dict) -> dict:
    out = dict(base)
    for key, value in top.items():
        out[key] = _overlay(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _read_bounded(path: Path) -> bytes:
    """The bytes of `path`, at most `smarthand._limits.MAX_SCENARIO_BYTES` of them, whatever the file is.

    A regular file is refused by its size; anything else (a FIFO, a device, a file still growing) is read up
    to one byte past the limit, so that an endless one is cut off.
    """
    limit = _limits.MAX_SCENARIO_BYTES
    with open(path, "rb") as fh:
        info = os.fstat(fh.fileno())
        size = info.st_size if stat.S_ISREG(info.st_mode) else 0
        data = fh.read(limit + 1) if size <= limit else b""
    if size > limit or len(data) > limit:
        got = f"{size} bytes" if size > limit else "more"
        raise ScenarioError(
            [f"scenario file {str(path)!r} must hold at most {limit} bytes (the limit MAX_SCENARIO_BYTES), got {got}"]
        )
    return data


def load_scenario(path: str | Path | None = None, *, preset: str = "paper") -> Scenario:
    """Read a TOML scenario file and merge it over a preset (default: the paper's scenario).

    Parameters
    ----------
    path : str or Path, optional
        The file; None: the preset alone.
    preset : {"paper", "realistic"}
        See `preset_mapping`.

    Raises
    ------
    ScenarioError
        If the file cannot be read or parsed, or any value is invalid.

    Examples
    --------
    >>> from smarthand.models import load_scenario
    >>> load_scenario(None, preset="realistic").conditions.actuator.torque_limit
    0.015
    """
    data = preset_mapping(preset)
    if path is None:
        return scenario_from_dict(data)
    path = Path(path)
    try:
        text = _read_bounded(path).decode("utf-8")
    except OSError as exc:
        raise ScenarioError([f"cannot read scenario file {str(path)!r}: {exc.strerror}"]) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            [f"scenario file {str(path)!r} is not UTF-8 text: {exc.reason} at byte {exc.start}"]
        ) from None
    try:
        user = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"scenario file {str(path)!r} is not valid TOML: {exc}"]) from None
    return scenario_from_dict(_overlay(data, user))


def default_scenario() -> Scenario:
    """The paper's scenario (Table 1, section 4).

    Examples
    --------
    >>> from smarthand.models import default_scenario
    >>> sc = default_scenario()
    >>> sc.fingers["index"].finger.n_joints, sc.tf
    (3, 20.0)
    >>> sc == default_scenario()  # scenarios compare (and hash) by value
    True
    """
    return scenario_from_dict({})
