"""Scenario files: the packaged presets, reading a TOML file, and merging it over a preset.

A preset (`PRESETS`) is a mapping merged over the paper's scenario; a user's file is merged over the
preset (`load_scenario`); the result is built and checked by `scenario_from_mapping`, which reads a
``[hand]`` table (a hand preset, optionally its geometry from a URDF file, an orientation) and passes the hand
to `smarthand.models.scenario_validation.scenario_from_dict`.
"""

from __future__ import annotations

import dataclasses
import os
import stat
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.models.hand_presets import HAND_PRESETS, HandPreset, load_hand_preset
from smarthand.models.scenario import Scenario, ScenarioError
from smarthand.models.scenario_validation import scenario_from_dict
from smarthand.models.spatial import ORIENTATIONS

__all__ = [
    "PRESETS",
    "default_scenario",
    "default_scenario_text",
    "load_scenario",
    "preset_mapping",
    "preset_text",
    "scenario_from_mapping",
]


#: Packaged scenario presets: the paper's (the default), the paper's on a realistic hand, and the motions of
#: the five-finger and anatomical hands (`smarthand.models.hand_presets`).
PRESETS = ("paper", "realistic", "five-finger", "anatomical")

#: The packaged file (``data/<file>.toml``) of each preset but the paper's.
_PRESET_FILES = {"realistic": "realistic", "five-finger": "scenario_five_finger", "anatomical": "scenario_anatomical"}


def _packaged_text(name: str) -> str:
    return resources.files("smarthand.models").joinpath(f"data/{name}.toml").read_text(encoding="utf-8")


def default_scenario_text() -> str:
    """The default (paper) scenario file, as TOML text with comments."""
    return _packaged_text("paper")


def preset_text(name: str) -> str:
    """The packaged TOML file of preset `name` (but ``"paper"``, whose file is `default_scenario_text`), with comments.

    Parameters
    ----------
    name : {"realistic", "five-finger", "anatomical"}
    """
    if name not in _PRESET_FILES:
        raise ScenarioError([f"preset: must be one of {sorted(_PRESET_FILES)}, got {name!r}"])
    return _packaged_text(_PRESET_FILES[name])


def preset_mapping(name: str) -> dict[str, Any]:
    """The mapping a preset merges over the paper's scenario (``{}`` for ``"paper"``).

    ``"realistic"`` (``data/realistic.toml``) keeps the paper's fingers and motion and sets
    realistic conditions: encoder noise, a 0.015 N m torque limit, a rate limit, and control sampled at 1 kHz
    with a 1 ms delay. ``"five-finger"`` and ``"anatomical"`` (``data/scenario_*.toml``) put the paper's study
    on those hands: a ``[hand]`` table and each finger's motion.

    Parameters
    ----------
    name : {"paper", "realistic", "five-finger", "anatomical"}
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
    return tomllib.loads(preset_text(name))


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


def _urdf_file(urdf: str, directory: Path | None) -> Path:
    """Where a ``hand.urdf`` is: as given if absolute, else relative to `directory` (the scenario file's)."""
    return Path(urdf) if directory is None or Path(urdf).is_absolute() else Path(directory) / urdf


def _hand(table: Any, directory: Path | None) -> HandPreset:
    """The hand preset of a ``[hand]`` table, with its geometry from ``urdf`` and its ``orientation`` if given."""
    if not isinstance(table, dict):
        raise ScenarioError([f"hand: must be a table, got {table!r}"])
    allowed = ("preset", "urdf", "palm", "orientation")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ScenarioError([f"hand.{unknown[0]}: unknown key; expected one of {list(allowed)}"])
    name = table.get("preset")
    if name not in HAND_PRESETS:
        raise ScenarioError([f"hand.preset: must be one of {list(HAND_PRESETS)}, got {name!r}"])
    preset = load_hand_preset(name)
    hand = preset.hand
    urdf, palm, orientation = table.get("urdf", ""), table.get("palm", hand.palm.name), table.get("orientation", "")
    for key, value in (("urdf", urdf), ("palm", palm), ("orientation", orientation)):
        if not isinstance(value, str):
            raise ScenarioError([f"hand.{key}: must be a string, got {value!r}"])
    if orientation and orientation not in ORIENTATIONS:
        raise ScenarioError([f"hand.orientation: must be one of {sorted(ORIENTATIONS)} or '', got {orientation!r}"])
    if not urdf and palm != hand.palm.name:
        raise ScenarioError([f"hand.palm: names the palm link of hand.urdf; preset {name!r} has {hand.palm.name!r}"])
    if urdf:
        from smarthand.models.urdf import hand_from_urdf

        try:
            text = _read_bounded(_urdf_file(urdf, directory)).decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError([f"hand.urdf: cannot read {urdf!r}: {getattr(exc, 'strerror', exc)}"]) from None
        try:
            hand = hand_from_urdf(text, palm, orientation=hand.orientation, g=hand.g)
        except SmarthandError as exc:  # a palm the URDF lacks is hand.palm's fault, anything else hand.urdf's
            message = str(exc)
            key = "palm" if message.startswith("`palm_link`") else "urdf"
            raise ScenarioError([f"hand.{key}: {message.replace('`palm_link` ', 'link ', 1)}"]) from None
        shape = [(f.name, f.n_joints) for f in hand.fingers]
        wanted = [(f.name, f.n_joints) for f in preset.hand.fingers]
        if shape != wanted:
            raise ScenarioError(
                [
                    f"hand.urdf: the hand at link {palm!r} has fingers (name, joints) {shape}; preset {name!r} "
                    f"needs {wanted}"
                ]
            )
    if orientation:
        hand = dataclasses.replace(hand, orientation=orientation)
    try:
        return HandPreset(preset.name, hand, preset.fingers)
    except SmarthandError as exc:  # the preset's postures outside the URDF's limits, say
        raise ScenarioError([f"hand.{'urdf' if urdf else 'orientation'}: {exc}"]) from None


def scenario_from_mapping(data: dict[str, Any], *, directory: str | Path | None = None) -> Scenario:
    """Build a validated `Scenario` from a mapping merged over the paper's, with its hand if it has a ``[hand]``.

    A ``[hand]`` table names a hand preset (``preset``, one of `smarthand.models.hand_presets.HAND_PRESETS`); its
    fingers, their limits and LQR weights are the preset's. ``urdf`` (a file, relative to `directory`) replaces
    the geometry and inertia by the URDF's hand rooted at the link ``palm``, which must have the preset's fingers
    and joints; ``orientation`` (a name of `smarthand.models.spatial.ORIENTATIONS`) turns the hand in the world.
    Each finger's ``trajectory`` (3D, in the finger's base frame) and ``controllers.pid_torque`` gains must be
    given (the packaged presets do).

    Parameters
    ----------
    data : dict
        A (partial) scenario mapping, as read from TOML.
    directory : path, optional
        Where a relative ``hand.urdf`` is found (the scenario file's directory); default the working directory.

    Raises
    ------
    ScenarioError
        Naming every invalid key.
    """
    if isinstance(data, dict) and "hand" in data:
        hand = _hand(data["hand"], None if directory is None else Path(directory))
        table = data["hand"]
        if table.get("urdf"):  # recorded where it was found, so that the scenario's record rebuilds it anywhere
            resolved = str(_urdf_file(table["urdf"], None if directory is None else Path(directory)).resolve())
            data = {**data, "hand": {**table, "urdf": resolved}}
        return scenario_from_dict(data, hand=hand)
    return scenario_from_dict(data)


def load_scenario(path: str | Path | None = None, *, preset: str = "paper") -> Scenario:
    """Read a TOML scenario file and merge it over a preset (default: the paper's scenario).

    Parameters
    ----------
    path : str or Path, optional
        The file; None: the preset alone.
    preset : {"paper", "realistic", "five-finger", "anatomical"}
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
        return scenario_from_mapping(data)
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
    return scenario_from_mapping(_overlay(data, user), directory=path.parent)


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
