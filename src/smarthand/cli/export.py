"""``smarthand export``: a hand written for other tools; ``export urdf`` writes a hand preset as URDF.

``export urdf`` writes ``--out`` (the URDF of `smarthand.models.urdf.hand_to_urdf`) and ``<out>.json``, its
record, both or neither, as ``simulate`` writes its CSV (`smarthand.cli.output.write_with_sidecar`'s
machinery): nothing existing is replaced without ``--force``, and ``--force`` replaces only smarthand's own
outputs. The hand comes from a hand preset (``--preset``); a scenario file cannot carry a hand yet (its
``[hand]`` table is future work), so the command takes no ``--config``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from smarthand._validation import SmarthandError
from smarthand.cli.output import atomic_files, json_text, provenance, refuse_existing, sidecar

__all__ = ["cmd_export_urdf"]


def _mimic_joints(finger) -> int:
    """How many of `finger`'s joints follow another (URDF ``<mimic>``): joints minus independent coordinates."""
    n, k = finger.coupling_matrix.shape
    return n - k


def _record(hand, preset: str, args: argparse.Namespace) -> dict:
    """The record beside the URDF: what it holds, what URDF cannot (orientation, gravity), what produced it."""
    fingers = {f.name: {"joints": f.n_joints, "mimic_joints": _mimic_joints(f)} for f in hand.fingers}
    produced = provenance(None, args)  # a hand preset has no scenario and no seed
    return {
        "format": "urdf",
        "hand_preset": preset,
        "robot": hand.name,
        "palm_link": hand.palm.name,
        "orientation": hand.orientation,  # world <- hand; not part of URDF: pass it again to hand_from_urdf
        "g": hand.g,
        "joints": sum(f["joints"] for f in fingers.values()),
        "mimic_joints": sum(f["mimic_joints"] for f in fingers.values()),
        "fingers": fingers,
        **produced,
    }


def cmd_export_urdf(args: argparse.Namespace) -> int:
    """Write the hand of ``--preset`` as URDF to ``--out``, with its record ``<out>.json``.

    Links carry their inertials, revolute joints their limits, and each coupling q = S theta becomes
    ``<mimic>`` joints (`smarthand.models.urdf.hand_to_urdf`). The record holds the palm link, the hand's
    orientation and gravity (which URDF cannot), the joint counts, and what produced the file.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``export urdf`` command line: ``preset``, ``out``, ``force``.

    Returns
    -------
    int
        The exit code: 0.

    Raises
    ------
    SmarthandError
        An unknown ``--preset`` (one line listing the presets), or an ``--out`` that exists (without
        ``--force``) or may not be replaced; nothing is written.
    """
    from smarthand.models.hand_presets import HAND_PRESETS, load_hand_preset
    from smarthand.models.urdf import hand_to_urdf

    if args.preset not in HAND_PRESETS:
        raise SmarthandError(f"--preset must be one of {list(HAND_PRESETS)}, got {args.preset!r}")
    out = Path(args.out)
    refuse_existing([out, sidecar(out)], force=args.force)
    hand = load_hand_preset(args.preset).hand
    text = hand_to_urdf(hand)
    record = _record(hand, args.preset, args)
    # the pair was refused before the work: a file in the way now appeared meanwhile, and the pair is kept aside
    atomic_files({out: text, sidecar(out): json_text(record)}, force=bool(args.force), keep=True)
    print(
        f"{args.preset}: {len(hand.fingers)} fingers, {record['joints']} revolute joints "
        f"(mimic joints: {record['mimic_joints']}), palm link {hand.palm.name!r}, to {args.out}"
    )
    return 0
