"""``smarthand export urdf``: a hand preset written as URDF with its record, never over data, round-tripping exactly."""

import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from smarthand.cli.main import build_parser, main
from smarthand.models.hand_presets import HAND_PRESETS, load_hand_preset
from smarthand.models.urdf import hand_to_urdf

#: Revolute joints of each preset's hand (issue 13: the paper's 2 + 3, CDC 2009's 14, the anatomical 20).
JOINTS = {"paper": 5, "five-finger": 14, "anatomical": 20}

try:
    import urdf_parser_py  # noqa: F401

    _PARSER = True
except ImportError:
    _PARSER = False
needs_parser = pytest.mark.skipif(
    not _PARSER,
    reason="reading URDF needs urdf_parser_py (pip install 'smarthand[urdf]')",
)


def _export(tmp_path, *flags: str) -> tuple[int, str, str]:
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["export", "urdf", *flags])
    return code, out.getvalue(), err.getvalue()


def _coupled(hand) -> int:
    """Joints that follow another under the hand's couplings q = S theta: rows of S beyond its columns."""
    return sum(f.coupling_matrix.shape[0] - f.coupling_matrix.shape[1] for f in hand.fingers)


@pytest.mark.parametrize("preset", HAND_PRESETS)
def test_each_preset_is_written_with_its_joints_limits_inertials_and_mimic_couplings(tmp_path, preset):
    hand = load_hand_preset(preset).hand
    out = tmp_path / "hand.urdf"
    code, stdout, err = _export(tmp_path, "--preset", preset, "--out", str(out))
    assert (code, err) == (0, "")
    n_mimic = _coupled(hand)
    assert stdout == (
        f"{preset}: {len(hand.fingers)} fingers, {JOINTS[preset]} revolute joints (mimic joints: {n_mimic}), "
        f"palm link 'palm', to {out}\n"
    )
    text = out.read_text(encoding="utf-8")
    assert text == hand_to_urdf(hand)  # the library's writer, unchanged by the command
    robot = ET.fromstring(text)  # counted here with the standard library; read back below with the URDF parser
    revolute = [j for j in robot.iter("joint") if j.get("type") == "revolute"]
    assert len(revolute) == JOINTS[preset] == sum(f.n_joints for f in hand.fingers)
    assert all(j.find("limit") is not None for j in revolute)
    moving = {j.find("child").get("link") for j in revolute}
    assert all(lk.find("inertial") is not None for lk in robot.iter("link") if lk.get("name") in moving)
    mimics = [j.find("mimic") for j in revolute if j.find("mimic") is not None]
    assert len(mimics) == n_mimic > 0  # every preset couples: the index's q3 = 0.7 q2, the DIPs to the PIPs
    expected = {}
    for finger in hand.fingers:
        S = finger.coupling_matrix
        drivers = [
            next(i for i in range(S.shape[0]) if S[i, c] == 1.0 and (S[i] != 0).sum() == 1) for c in range(S.shape[1])
        ]
        for i, joint in enumerate(finger.joints):
            if i not in drivers:
                c = int((S[i] != 0).argmax())
                expected[joint.name] = (finger.joints[drivers[c]].name, float(S[i, c]))
    written = {
        j.get("name"): (j.find("mimic").get("joint"), float(j.find("mimic").get("multiplier")))
        for j in revolute
        if j.find("mimic") is not None
    }
    assert written == expected
    record = json.loads((tmp_path / "hand.urdf.json").read_text())
    assert record["hand_preset"] == preset and record["palm_link"] == "palm" and record["format"] == "urdf"
    assert (record["joints"], record["mimic_joints"]) == (JOINTS[preset], n_mimic)
    assert list(record["fingers"]) == list(hand.finger_names)
    assert record["arguments"]["preset"] == preset and record["smarthand_version"]
    assert "scenario" not in record  # a hand preset is not a scenario


@needs_parser
@pytest.mark.parametrize("preset", HAND_PRESETS)
def test_the_written_file_parses_and_reads_back_as_the_same_hand(tmp_path, preset):
    from urdf_parser_py.urdf import URDF

    from smarthand.models.urdf import hand_from_urdf

    out = tmp_path / "hand.urdf"
    assert _export(tmp_path, "--preset", preset, "--out", str(out))[0] == 0
    text = out.read_text(encoding="utf-8")
    robot = URDF.from_xml_string(text)
    revolute = [j for j in robot.joints if j.type == "revolute"]
    hand = load_hand_preset(preset).hand
    assert len(revolute) == JOINTS[preset]
    assert sum(j.mimic is not None for j in revolute) == _coupled(hand)
    record = json.loads((tmp_path / "hand.urdf.json").read_text())
    # URDF has no orientation or gravity: the record carries them for the round trip
    back = hand_from_urdf(text, palm_link=record["palm_link"], orientation=record["orientation"], g=record["g"])
    assert back == hand


def test_the_default_preset_is_the_papers(tmp_path):
    out = tmp_path / "hand.urdf"
    assert _export(tmp_path, "--out", str(out))[0] == 0
    assert out.read_text(encoding="utf-8") == hand_to_urdf(load_hand_preset("paper").hand)


def test_an_existing_output_is_refused_and_force_replaces_it(tmp_path):
    out, record = tmp_path / "hand.urdf", tmp_path / "hand.urdf.json"
    out.write_text("an earlier hand")
    code, stdout, err = _export(tmp_path, "--preset", "anatomical", "--out", str(out))
    assert (code, stdout) == (2, "")
    assert err == f"smarthand: error: output file {str(out)!r} already exists; pass --force to replace it\n"
    assert out.read_text() == "an earlier hand" and sorted(p.name for p in tmp_path.iterdir()) == ["hand.urdf"]

    out.unlink()
    record.write_text("an earlier record")  # the record alone in the way refuses the pair too
    code, _, err = _export(tmp_path, "--preset", "anatomical", "--out", str(out))
    assert (
        code == 2
        and err == f"smarthand: error: output file {str(record)!r} already exists; pass --force to replace it\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hand.urdf.json"]

    out.write_text("an earlier hand")
    code, _, err = _export(tmp_path, "--preset", "anatomical", "--out", str(out), "--force")
    assert (code, err) == (0, "")
    assert out.read_text(encoding="utf-8") == hand_to_urdf(load_hand_preset("anatomical").hand)
    assert json.loads(record.read_text())["hand_preset"] == "anatomical"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hand.urdf", "hand.urdf.json"]  # no partials left


def test_force_never_replaces_what_smarthand_did_not_write(tmp_path):
    (tmp_path / "target.urdf").write_text("precious")
    (tmp_path / "hand.urdf").symlink_to(tmp_path / "target.urdf")
    code, _, err = _export(tmp_path, "--out", str(tmp_path / "hand.urdf"), "--force")
    assert code == 2 and err.count("\n") == 1 and "is a symbolic link" in err and "even with --force" in err
    assert (tmp_path / "target.urdf").read_text() == "precious" and (tmp_path / "hand.urdf").is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hand.urdf", "target.urdf"]


def test_an_unknown_preset_is_one_line_listing_the_presets(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.run(
        [sys.executable, "-m", "smarthand", "export", "urdf", "--preset", "six-finger", "--out", "hand.urdf"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert (proc.returncode, proc.stdout) == (2, "")
    assert proc.stderr == (
        "smarthand: error: --preset must be one of ['paper', 'five-finger', 'anatomical'], got 'six-finger'\n"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("out", "line"),
    [
        ("", "--out must name a file or directory, got ''"),
        (".", "--out '.' names no file; expected a file name such as run.csv"),
    ],
)
def test_an_out_that_names_no_file_is_one_line(tmp_path, monkeypatch, out, line):
    monkeypatch.chdir(tmp_path)
    assert _export(tmp_path, "--out", out) == (2, "", f"smarthand: error: {line}\n")
    assert list(tmp_path.iterdir()) == []


def test_an_out_below_a_file_is_an_operating_system_error(tmp_path):
    (tmp_path / "file").write_text("not a directory")
    code, _, err = _export(tmp_path, "--out", str(tmp_path / "file" / "hand.urdf"))
    assert code == 1 and err.startswith("smarthand: error: ") and err.count("\n") == 1 and "Traceback" not in err


def test_nothing_is_half_written_when_the_commit_fails_or_is_interrupted(tmp_path, monkeypatch):
    import smarthand.cli.atomic as atomic

    def full(*_args, **_kwargs):
        raise OSError(28, "No space left on device", "hand.urdf.json")

    monkeypatch.setattr(atomic, "_commit", full)
    code, stdout, err = _export(tmp_path, "--out", str(tmp_path / "hand.urdf"))
    assert (code, stdout, err) == (1, "", "smarthand: error: No space left on device: hand.urdf.json\n")
    assert list(tmp_path.iterdir()) == []  # neither file, nor a temporary one

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic, "_commit", interrupted)
    code, stdout, _ = _export(tmp_path, "--out", str(tmp_path / "hand.urdf"))
    assert code == 130 and stdout == "" and list(tmp_path.iterdir()) == []


def test_a_hand_the_writer_refuses_writes_nothing(tmp_path, monkeypatch):
    import smarthand.models.urdf as urdf
    from smarthand._validation import SmarthandError

    def refuse(hand):
        raise SmarthandError("coupling of finger 'index' cannot be written as URDF mimic joints: ...")

    monkeypatch.setattr(urdf, "hand_to_urdf", refuse)
    code, stdout, err = _export(tmp_path, "--out", str(tmp_path / "hand.urdf"))
    assert (code, stdout) == (2, "") and err.startswith("smarthand: error: coupling of finger 'index'")
    assert list(tmp_path.iterdir()) == []


def test_export_is_a_group_whose_help_is_plain_text(capsys):
    assert build_parser().parse_args(["export", "urdf", "--out", "h.urdf"]).func.__module__ == "smarthand.cli.export"
    pages = {}
    for argv in ([], ["export"], ["export", "urdf"]):
        with pytest.raises(SystemExit) as exit_:
            main([*argv, "--help"])
        assert exit_.value.code == 0
        pages[" ".join(argv)] = capsys.readouterr().out
    assert all("`" not in page for page in pages.values())  # no raw reST
    assert "export      write a hand for other tools: urdf" in pages[""]
    assert "urdf      write a hand preset as URDF" in pages["export"]
    urdf_page = " ".join(pages["export urdf"].split())
    assert "--preset {paper,five-finger,anatomical}" in urdf_page and "default" in urdf_page
    assert "--config CONFIG" in urdf_page and "its [hand] table, or a planar scenario's fingers" in urdf_page
    with pytest.raises(SystemExit) as exit_:
        main(["export"])  # a group: the format is required
    assert exit_.value.code == 2


def test_export_urdf_takes_the_hand_of_a_scenario_file(tmp_path):
    # oracles: the hand preset turned as the file says; a planar scenario's fingers with the file's change
    from smarthand.models.hand_presets import load_hand_preset
    from smarthand.models.urdf import hand_from_urdf

    config = tmp_path / "hand.toml"
    config.write_text('[hand]\npreset = "five-finger"\norientation = "palm_down"\n')
    out = tmp_path / "hand.urdf"
    assert main(["export", "urdf", "--preset", "five-finger", "--config", str(config), "--out", str(out)]) == 0
    record = json.loads((tmp_path / "hand.urdf.json").read_text())
    assert record["orientation"] == [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
    assert hand_from_urdf(out.read_text(), "palm").fingers == load_hand_preset("five-finger").hand.fingers
    planar = tmp_path / "planar.toml"
    planar.write_text("[fingers.index]\nmasses = [0.05, 0.025, 0.017]\n")
    out2 = tmp_path / "paper.urdf"
    assert main(["export", "urdf", "--config", str(planar), "--out", str(out2)]) == 0
    index = hand_from_urdf(out2.read_text(), "palm").finger("index")
    assert index.links[0].mass == 0.05 and index.links[1].mass == 0.025
