"""Outputs are never lost or half-written, are never mixed with an earlier run, and record what produced them.

Oracles: the file system after the fact. An interrupted command (Ctrl-C simulated in-process at every stage of
`reproduce`, and a real SIGINT to a subprocess) must exit with 130 and "interrupted", leave no output and no
temporary (``.partial``) file, and leave an existing output directory exactly as it was; ``--force`` replaces a
directory smarthand wrote, whole, and nothing else (a directory holding someone's file, a pipe, a link, the current
directory: refused before any work); an output that appears while the command runs is never replaced, the results
are kept beside it under a name the error gives; SIGTERM and SIGHUP clean up as Ctrl-C does; provenance is compared
with what is installed.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import signal
import socket
import stat
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

import matplotlib.figure
import numpy as np
import pytest

import smarthand
import smarthand.cli.atomic as atomic
import smarthand.cli.reproduce as reproduce
from smarthand.analysis.tables import Table
from smarthand.cli.main import main
from smarthand.cli.output import (
    MARKER,
    OutputExistsError,
    OutputRefusedError,
    atomic_directory,
    atomic_file,
    refuse_existing,
    scenario_record,
    sidecar,
    table_csv,
    table_markdown,
)
from smarthand.models import load_scenario

#: A short, loosely integrated study: every stage of `reproduce` runs, in a few seconds.
QUICK = "[simulation]\ntf = 1.0\ndt_out = 0.05\nrtol = 1e-6\natol = 1e-9\n"
EXPECTED_FILES = {
    "fig4_workspace.png",
    "fig5_pid_thumb.png",
    "fig6_pid_index.png",
    "fig7_lqr_thumb.png",
    "fig8_lqr_index.png",
    "fig9_anfis_lqr_thumb.png",
    "fig10_anfis_lqr_index.png",
    "metrics.json",
    "metrics.md",
    "report.html",
    "runs",
    MARKER,  # what smarthand wrote there: --force replaces the directory only if nothing else is in it
}


def _tree(root: Path) -> dict[str, bytes]:
    """Every file below `root`, by relative path, with its bytes."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    return tmp_path_factory.mktemp("outputs")


@pytest.fixture(scope="module")
def quick_config(workdir):
    cfg = workdir / "quick.toml"
    cfg.write_text(QUICK, encoding="utf-8")
    return cfg


@pytest.fixture(scope="module")
def real_run(workdir, quick_config):
    """One real `reproduce` (no stubs); its StudyResult is kept for the stubbed runs below."""
    kept = {}
    original = reproduce.run_study

    def spy(*args, **kwargs):
        kept["study"] = original(*args, **kwargs)
        return kept["study"]

    out = workdir / "real"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(reproduce, "run_study", spy)
        o, e = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
            code = main(["reproduce", "--config", str(quick_config), "--out", str(out)])
    assert code == 0, e.getvalue()
    return {"out": out, "stdout": o.getvalue(), "stderr": e.getvalue(), "study": kept["study"]}


@pytest.fixture
def fast(monkeypatch, real_run):
    """`reproduce` without the simulations and the drawing: the kept study, one-inch empty figures."""

    def run_study(scenario, *, ik=None, progress=None, **kwargs):
        study = real_run["study"]
        for key, res in study.runs.items():
            if progress is not None:
                progress(key, res)
        return study

    import smarthand.plotting.figures as figures

    monkeypatch.setattr(reproduce, "run_study", run_study)
    monkeypatch.setattr(figures, "plot_tracking", lambda *a, **k: matplotlib.figure.Figure(figsize=(1, 1)))
    monkeypatch.setattr(figures, "plot_workspace", lambda *a, **k: matplotlib.figure.Figure(figsize=(1, 1)))
    return run_study


# --- what a complete run writes, and what it records ---------------------------------------------------


def test_a_complete_run_writes_every_file(real_run):
    out = real_run["out"]
    assert {p.name for p in out.iterdir()} == EXPECTED_FILES
    for csv in (out / "runs").iterdir():
        rows = csv.read_text().splitlines()
        data = np.array([[float(v) for v in r.split(",")] for r in rows[1:]])
        assert np.all(np.isfinite(data)) and data[-1, 0] == 1.0  # complete: the last sample is tf
    assert not [p.name for p in out.parent.iterdir() if ".partial" in p.name or ".old" in p.name]


def test_metrics_json_records_what_produced_it(real_run, quick_config):
    data = json.loads((real_run["out"] / "metrics.json").read_text())
    assert data["smarthand_version"] == smarthand.__version__
    for dist in ("numpy", "scipy", "sympy", "matplotlib"):
        assert data["dependencies"][dist] == version(dist)
    # the full scenario as merged over the default, not only the user's file
    assert data["scenario"] == json.loads(json.dumps(scenario_record(load_scenario(quick_config).raw)))
    assert data["scenario"]["conditions"]["actuator"]["torque_limit"] == "inf"  # as TOML writes it, not null
    assert data["scenario"]["simulation"]["tf"] == 1.0 and data["scenario"]["fingers"]["index"]["masses"]
    # the seed of the one random routine of the study (the ANFIS training set of the hybrid runs)
    assert data["scenario"]["ik"]["anfis"]["seed"] == 0
    assert str(quick_config) in json.dumps(data), "the command line (its --config) is not recorded"


def test_the_indefinite_q_is_said_and_recorded(real_run):
    assert "smarthand: warning: LQR weight Q of finger 'index' is indefinite" in real_run["stderr"]
    data = json.loads((real_run["out"] / "metrics.json").read_text())
    q = data["checks"]["weights"]["index"]["Q"]
    assert q["definiteness"] == "indefinite" and q["min_eigenvalue"] == pytest.approx(-1.226, abs=1e-3)
    assert data["checks"]["weights"]["thumb"]["Q"]["definiteness"] == "positive definite"
    assert data["checks"]["riccati"]["index"]["P_positive_semidefinite"] is False
    assert data["checks"]["riccati"]["thumb"]["P_positive_semidefinite"] is True
    assert any("indefinite" in w and "'index'" in w for w in data["warnings"])
    assert "indefinite" in (real_run["out"] / "metrics.md").read_text()


def test_outputs_get_the_permissions_of_any_new_file(real_run, tmp_path):
    # an atomic write must not make results private: compare with a file and a directory made the usual way
    (tmp_path / "plain.txt").write_text("x")
    (tmp_path / "plain").mkdir()
    want_file = stat.S_IMODE((tmp_path / "plain.txt").stat().st_mode)
    want_dir = stat.S_IMODE((tmp_path / "plain").stat().st_mode)
    out = real_run["out"]
    paths = [out, *out.iterdir(), *(out / "runs").iterdir()]
    wrong = {
        p.name: oct(stat.S_IMODE(p.stat().st_mode))
        for p in paths
        if stat.S_IMODE(p.stat().st_mode) != (want_dir if p.is_dir() else want_file)
    }
    assert not wrong, f"expected {oct(want_file)} for files and {oct(want_dir)} for directories, got {wrong}"


def test_different_command_lines_leave_different_records(fast, tmp_path, quick_config, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert _run(["reproduce", "--config", quick_config, "--out", a], capsys)[0] == 0
    assert _run(["reproduce", "--config", quick_config, "--out", b, "--ik", "newton"], capsys)[0] == 0
    skip = {"runs", "checks", "warnings"}
    rec_a = {k: v for k, v in json.loads((a / "metrics.json").read_text()).items() if k not in skip}
    rec_b = {k: v for k, v in json.loads((b / "metrics.json").read_text()).items() if k not in skip}
    rec_b = json.loads(json.dumps(rec_b).replace(str(b), str(a)))  # the output path differs, of course
    assert rec_a != rec_b, "`--ik newton` is not recorded: the two runs claim the same provenance"


def test_simulate_records_what_produced_it(tmp_path, capsys):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 0.2\nrtol = 1e-6\natol = 1e-8\n")
    out = tmp_path / "run.csv"
    argv = ["simulate", "--finger", "thumb", "--controller", "pid", "--config", cfg, "--out", out]
    assert _run(argv, capsys)[0] == 0
    records = [p for p in tmp_path.iterdir() if p.name not in ("short.toml", "run.csv")]
    text = "".join(p.read_text() for p in records)
    assert smarthand.__version__ in text and '"scenario"' in text and version("numpy") in text, records
    assert str(cfg) in text  # the command line


def test_train_anfis_records_what_produced_it(tmp_path, capsys):
    out = tmp_path / "thumb.npz"
    assert _run(["train-anfis", "--finger", "thumb", "--out", out], capsys)[0] == 0
    sidecars = [p.read_text() for p in tmp_path.iterdir() if p.suffix == ".json"]
    with np.load(out, allow_pickle=False) as npz:
        metadata = str(npz["metadata"])
    text = metadata + "".join(sidecars)
    missing = [what for what in (smarthand.__version__, '"seed"', version("numpy")) if what not in text]
    assert not missing, f"the trained model does not record {missing}"


# --- existing outputs ------------------------------------------------------------------------------------


def _existing(directory: Path, *, by_smarthand: bool = True) -> dict[str, bytes]:
    """An earlier output in `directory` (written by smarthand, so that --force may replace it, or by hand)."""
    with atomic_directory(directory) if by_smarthand else contextlib.nullcontext(directory) as where:
        (where / "runs").mkdir(parents=True)
        (where / "metrics.json").write_text('{"an": "earlier run"}')
        (where / "runs" / "old.csv").write_text("t\n0\n")
        (where / "notes.txt").write_text("an earlier run's notes" if by_smarthand else "mine")
    return _tree(directory)


def test_an_existing_directory_is_refused_and_untouched(tmp_path, quick_config, capsys):
    out = tmp_path / "res"
    before = _existing(out, by_smarthand=False)
    code, _, err = _run(["reproduce", "--config", quick_config, "--out", out], capsys)
    assert code == 2
    errors = [line for line in err.splitlines() if not line.startswith("smarthand: warning: ")]
    assert errors == [f"smarthand: error: output directory {str(out)!r} already exists; pass --force to replace it"]
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_force_replaces_the_directory_whole(fast, tmp_path, quick_config, capsys):
    out = tmp_path / "res"
    _existing(out)
    code, _, err = _run(["reproduce", "--config", quick_config, "--out", out, "--force"], capsys)
    assert code == 0, err
    assert {p.name for p in out.iterdir()} == EXPECTED_FILES  # notes.txt and the old metrics are gone
    assert json.loads((out / "metrics.json").read_text())["scenario"]["simulation"]["tf"] == 1.0
    assert not (out / "runs" / "old.csv").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no .partial or .old directory left


def test_existing_outputs_are_refused_by_the_writers(tmp_path):
    f = tmp_path / "x.csv"
    f.write_text("keep")
    with pytest.raises(OutputExistsError, match=r"output file '.*x\.csv' already exists; pass --force to replace it"):
        atomic_file(f, "new", force=False)
    assert f.read_text() == "keep"
    with pytest.raises(OutputExistsError, match=r"output directory '.*' already exists; pass --force to replace it"):
        with atomic_directory(tmp_path):
            pass


def test_existing_outputs_are_refused_before_any_work_naming_the_first(tmp_path):
    new, old = tmp_path / "new.csv", tmp_path / "old.csv"
    old.write_text("keep")
    refuse_existing([new, old], force=True)  # --force: nothing to refuse
    with pytest.raises(OutputExistsError, match=r"output file '.*old\.csv' already exists; pass --force"):
        refuse_existing([new, old], force=False)
    refuse_existing([new], force=False)


# --- --force replaces only what smarthand wrote, and says so before any work -----------------------------


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if a command starts its work (a study, a simulation, a training)."""
    import smarthand.kinematics.ik.anfis as anfis
    import smarthand.simulation as simulation

    def work(*args, **kwargs):
        pytest.fail("the command started its work before refusing its output")

    monkeypatch.setattr(reproduce, "run_study", work)
    monkeypatch.setattr(simulation, "simulate_compiled", work)
    monkeypatch.setattr(anfis.ANFISIK, "__init__", work)


def _someones_directory(out: Path) -> None:
    out.mkdir()
    (out / "notes.txt").write_text("mine")


def _smarthands_with_a_file_added(out: Path) -> None:
    _existing(out)
    (out / "runs" / "mine.txt").write_text("mine")


FORCE_REFUSED = {
    "a directory of someone's": (
        "res",
        _someones_directory,
        r"output directory 'res' was not written by smarthand alone: it holds 'notes\.txt', which smarthand did not "
        r"write; --force replaces only smarthand's own outputs: choose another --out",
    ),
    "smarthand's directory with someone's file added": (
        "res",
        _smarthands_with_a_file_added,
        r"output directory 'res' was not written by smarthand alone: it holds 'runs/mine\.txt'",
    ),
    ".": (".", None, r"output directory '\.' is the current directory; smarthand never replaces it, even with --force"),
    "..": ("..", None, r"output directory '\.\.' holds the current directory; smarthand never replaces it"),
    "/": ("/", None, r"output directory '/' holds the current directory; smarthand never replaces it"),
    "~": ("home", None, r"output directory 'home' is the home directory; smarthand never replaces it"),
    "a named pipe": ("pipe", os.mkfifo, r"output 'pipe' is a named pipe \(FIFO\); smarthand replaces only files"),
    "a symbolic link": ("link", lambda p: p.symlink_to("/"), r"output 'link' is a symbolic link; smarthand replaces"),
}


@pytest.mark.parametrize("case", list(FORCE_REFUSED))
def test_force_refuses_what_smarthand_did_not_write_before_any_work(
    fast, no_work, monkeypatch, tmp_path, quick_config, capsys, case
):
    # `reproduce --out . --force` computed everything, then failed with "Device or resource busy" and left ..old-*
    # directories; `--out ~/somedir --force` deleted every file of somedir
    out, make, match = FORCE_REFUSED[case]
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    (work / "home").mkdir()
    monkeypatch.setenv("HOME", str(work / "home"))
    if make is not None:
        make(work / out)
    before = {p.name: p.lstat() for p in work.iterdir()}
    code, _, err = _run(["reproduce", "--config", quick_config, "--out", out, "--force"], capsys)
    errors = [line for line in err.splitlines() if not line.startswith("smarthand: warning: ")]
    assert code == 2 and len(errors) == 1 and re.fullmatch("smarthand: error: " + match + ".*", errors[0]), err
    after = {p.name: p.lstat() for p in work.iterdir()}
    assert after.keys() == before.keys() and all(after[k].st_ino == before[k].st_ino for k in after)
    if make is _someones_directory:
        assert (work / "res" / "notes.txt").read_text() == "mine"


SPECIAL_FILES = {
    "a named pipe": (os.mkfifo, "a named pipe (FIFO)"),
    "a socket": (lambda p: socket.socket(socket.AF_UNIX).bind(str(p)), "a socket"),
    "a symbolic link to a file": (lambda p: p.symlink_to(p.with_name("target.csv")), "a symbolic link"),
}
FILE_COMMANDS = {
    "simulate": ["simulate", "--finger", "thumb", "--controller", "pid"],
    "train-anfis": ["train-anfis", "--finger", "thumb"],
    "ik": ["ik", "--finger", "thumb", "--method", "newton", "--targets", "targets.csv"],
    "export urdf": ["export", "urdf", "--preset", "paper"],
}


@pytest.mark.parametrize("command", list(FILE_COMMANDS))
@pytest.mark.parametrize("case", list(SPECIAL_FILES))
def test_force_never_writes_over_a_special_file(no_work, monkeypatch, tmp_path, capsys, command, case):
    # as root, `simulate --out /dev/null --force` turned /dev/null into a regular file; a FIFO stands in for it here
    monkeypatch.chdir(tmp_path)
    (tmp_path / "targets.csv").write_text("x,y\n0.05,0.05\n")
    (tmp_path / "target.csv").write_text("precious")
    make, what = SPECIAL_FILES[case]
    make(tmp_path / "out")
    kind = stat.S_IFMT((tmp_path / "out").lstat().st_mode)
    code, _, err = _run([*FILE_COMMANDS[command], "--out", "out", "--force"], capsys)
    assert code == 2 and err == (
        f"smarthand: error: output 'out' is {what}; smarthand replaces only files and directories it wrote, "
        "even with --force: choose another --out\n"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "target.csv", "targets.csv"]  # no out.json
    assert stat.S_IFMT((tmp_path / "out").lstat().st_mode) == kind  # still a pipe, a socket, a link
    assert (tmp_path / "target.csv").read_text() == "precious"  # and what the link points to is untouched


@pytest.mark.parametrize("command", list(FILE_COMMANDS))
def test_a_pair_is_refused_whole_when_its_record_may_not_be_replaced(no_work, monkeypatch, tmp_path, capsys, command):
    # with side.csv.json a directory and --force, the CSV was written and its record was missing
    monkeypatch.chdir(tmp_path)
    (tmp_path / "targets.csv").write_text("x,y\n0.05,0.05\n")
    (tmp_path / "side.csv").write_text("an earlier run")
    (tmp_path / "side.csv.json").mkdir()
    (tmp_path / "side.csv.json" / "notes.txt").write_text("mine")
    code, _, err = _run([*FILE_COMMANDS[command], "--out", "side.csv", "--force"], capsys)
    assert code == 2 and err.startswith(
        "smarthand: error: output directory 'side.csv.json' was not written by smarthand alone: it holds 'notes.txt'"
    )
    assert (tmp_path / "side.csv").read_text() == "an earlier run"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["side.csv", "side.csv.json", "targets.csv"]


def test_a_record_needs_a_file_name():
    assert sidecar(Path("d/run.csv")) == Path("d/run.csv.json")
    for out in (".", "..", "/", ""):
        with pytest.raises(OutputRefusedError, match=r"^--out '(\.|\.\.|/)' names no file; expected a file name"):
            sidecar(Path(out))


@pytest.mark.parametrize("out", [".", "..", "/"])
@pytest.mark.parametrize("command", list(FILE_COMMANDS))
def test_an_out_that_names_no_file_is_refused(no_work, monkeypatch, tmp_path, capsys, command, out):
    # `simulate --out .` was a ValueError traceback: PosixPath('.') has an empty name
    monkeypatch.chdir(tmp_path)
    (tmp_path / "targets.csv").write_text("x,y\n0.05,0.05\n")
    code, _, err = _run([*FILE_COMMANDS[command], "--out", out, "--force"], capsys)
    assert code == 2 and err.startswith("smarthand: error: ") and err.count("\n") == 1, err
    assert err in (
        f"smarthand: error: --out {out!r} names no file; expected a file name such as run.csv\n",
        f"smarthand: error: output directory {out!r} holds the current directory; smarthand never replaces it, "
        "even with --force: choose another --out\n",
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["targets.csv"]


# --- an output that appears while the command runs is never replaced -------------------------------------


@pytest.mark.parametrize("force", [False, True], ids=["", "--force"])
def test_a_directory_made_during_the_run_is_kept_and_so_are_the_results(
    fast, monkeypatch, tmp_path, quick_config, capsys, force
):
    # `reproduce --out race & sleep 2.5; mkdir race; echo x > race/precious.txt` exited 0, precious.txt gone
    out = tmp_path / "race"

    def run_study(scenario, **kwargs):
        out.mkdir()
        (out / "precious.txt").write_text("x")
        return fast(scenario, **kwargs)

    monkeypatch.setattr(reproduce, "run_study", run_study)
    code, stdout, err = _run(["reproduce", "--config", quick_config, "--out", out] + ["--force"] * force, capsys)
    errors = [line for line in err.splitlines() if not line.startswith("smarthand: warning: ")]
    assert code == 1 and len(errors) == 1, err
    assert errors[0].startswith(f"smarthand: error: output {'directory ' * force}{str(out)!r} ")
    assert errors[0].endswith(f"; nothing was replaced, this run's results are in {str(out) + '.1'!r}")
    assert _tree(out) == {"precious.txt": b"x"}
    assert {p.name for p in (tmp_path / "race.1").iterdir()} == EXPECTED_FILES
    assert sorted(p.name for p in tmp_path.iterdir()) == ["race", "race.1"]  # no .partial, no .old


def test_a_record_made_during_the_run_keeps_the_pair_elsewhere(monkeypatch, tmp_path, capsys):
    import smarthand.simulation as simulation

    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 0.2\nrtol = 1e-6\natol = 1e-8\n")
    out = tmp_path / "run.csv"
    original = simulation.simulate_compiled

    def simulate(*args, **kwargs):
        (tmp_path / "run.csv.json").write_text("someone's")
        return original(*args, **kwargs)

    monkeypatch.setattr(simulation, "simulate_compiled", simulate)
    argv = ["simulate", "--finger", "thumb", "--controller", "pid", "--config", cfg, "--out", out]
    code, stdout, err = _run(argv, capsys)
    assert code == 1 and err.startswith(f"smarthand: error: output {str(out) + '.json'!r} appeared while this"), err
    assert err.rstrip().endswith(
        f"results are in {str(tmp_path / 'run.1.csv')!r} and {str(tmp_path / 'run.1.csv.json')!r}"
    )
    assert (tmp_path / "run.csv.json").read_text() == "someone's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.1.csv", "run.1.csv.json", "run.csv.json", "short.toml"]
    assert json.loads((tmp_path / "run.1.csv.json").read_text())["smarthand_version"]


def test_a_partial_directory_of_an_ended_process_is_removed_by_the_next_run(fast, tmp_path, quick_config, capsys):
    # `timeout -s KILL 5 smarthand reproduce --out t` leaves .t.partial-* (no handler can run on SIGKILL)
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    stale = tmp_path / f".res.partial-{atomic._host()}-{proc.pid}-abcd1234"
    (stale / "runs").mkdir(parents=True)
    (stale / "runs" / "pid_thumb.csv").write_text("")
    assert _run(["reproduce", "--config", quick_config, "--out", tmp_path / "res"], capsys)[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


# --- tables as text --------------------------------------------------------------------------------------


def test_tables_as_csv_read_back_bit_for_bit_and_as_markdown():
    x = np.array([0.1, 1 / 3, np.nan, np.inf])
    t = Table(
        {
            "x": x,
            "ok": np.array([True, False, True, True]),
            "label": np.array(["a", 'say "hi", twice', "c", "d"], dtype=object),
            "n": np.arange(4),
        }
    )
    lines = table_csv(t).splitlines()
    assert lines[0] == "x,ok,label,n" and lines[2] == '0.33333333333333331,false,"say ""hi"", twice",1'
    back = np.array([float(line.split(",")[0]) for line in lines[1:]])
    np.testing.assert_array_equal(back, x)  # NaN and inf included
    md = table_markdown(t, digits=2).splitlines()
    assert md[:2] == ["| x | ok | label | n |", "|---|---|---|---|"]
    assert md[3] == '| 0.33 | False | say "hi", twice | 1 |' and md[4].startswith("| n/a |")


# --- Ctrl-C at every stage of `reproduce`, in-process ---------------------------------------------------


def _interrupt_during_runs(monkeypatch):
    def run_study(scenario, *, progress=None, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(reproduce, "run_study", run_study)


def _interrupt_between_files(monkeypatch):
    calls = []
    original = reproduce.atomic_file

    def atomic_file(path, text, **kw):
        calls.append(path)
        if len(calls) == 3:
            raise KeyboardInterrupt
        original(path, text, **kw)

    monkeypatch.setattr(reproduce, "atomic_file", atomic_file)


def _interrupt_halfway_through_a_file(monkeypatch):
    calls = []
    original = os.fdopen

    class HalfWriter:
        def __init__(self, fh):
            self.fh = fh

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.fh.close()
            return False

        def write(self, text):
            self.fh.write(text[: len(text) // 2])
            self.fh.flush()
            raise KeyboardInterrupt

    def fdopen(fd, *args, **kw):
        calls.append(fd)
        fh = original(fd, *args, **kw)
        return HalfWriter(fh) if len(calls) == 2 else fh

    monkeypatch.setattr(atomic.os, "fdopen", fdopen)


def _interrupt_while_saving_a_figure(monkeypatch):
    calls = []
    original = matplotlib.figure.Figure.savefig

    def savefig(self, fname, *args, **kw):
        calls.append(fname)
        if len(calls) == 2:
            Path(fname).write_bytes(b"\x89PNG\r\n\x1a\n half a picture")
            raise KeyboardInterrupt
        return original(self, fname, *args, **kw)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)


def _ctrl_c_while_renaming(monkeypatch, prefix, sig=signal.SIGINT):
    """A real SIGINT (or `sig`) arrives as the first temporary named `prefix`... is renamed into place."""
    original = atomic.rename_noreplace
    sent = []

    def rename_noreplace(src, dst):
        if not sent and Path(src).name.startswith(prefix):
            sent.append(src)
            os.kill(os.getpid(), sig)
        return original(src, dst)

    monkeypatch.setattr(atomic, "rename_noreplace", rename_noreplace)
    return sent


STAGES = {
    "during the runs": _interrupt_during_runs,
    "between two files": _interrupt_between_files,
    "halfway through a file": _interrupt_halfway_through_a_file,
    "while saving a figure": _interrupt_while_saving_a_figure,
}


@pytest.mark.parametrize("existing", [False, True], ids=["new directory", "existing directory with --force"])
def test_ctrl_c_during_the_final_renames_is_held_until_they_are_done(
    fast, monkeypatch, tmp_path, quick_config, capsys, existing
):
    # Ctrl-C is held over the renames that swap the result in: the new run appears whole, then the
    # interrupt is delivered (exit 130); there is never a moment with no directory or a half one.
    out = tmp_path / "res"
    if existing:
        _existing(out)
    sent = _ctrl_c_while_renaming(monkeypatch, ".res.partial-")
    argv = ["reproduce", "--config", quick_config, "--out", out] + (["--force"] if existing else [])
    code, _, err = _run(argv, capsys)
    assert sent, "the rename was not reached"
    assert code == 130 and "interrupted" in err and "Traceback" not in err
    assert (out / "metrics.json").is_file() and (out / "runs").is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no .partial, no .old


@pytest.mark.parametrize("stage", list(STAGES))
@pytest.mark.parametrize("existing", [False, True], ids=["new directory", "existing directory with --force"])
def test_ctrl_c_leaves_nothing_behind(fast, monkeypatch, tmp_path, quick_config, capsys, stage, existing):
    out = tmp_path / "res"
    before = _existing(out) if existing else None
    STAGES[stage](monkeypatch)
    argv = ["reproduce", "--config", quick_config, "--out", out] + (["--force"] if existing else [])
    code, _, err = _run(argv, capsys)
    assert code == 130
    assert "interrupted" in err and "Traceback" not in err
    if existing:
        assert out.is_dir() and _tree(out) == before, "the earlier run's directory was lost or changed"
    else:
        assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == (["res"] if existing else [])  # no .partial, no .old


def test_ctrl_c_between_a_csv_and_its_record_keeps_both_or_neither(monkeypatch, tmp_path, capsys):
    cfg = tmp_path / "short.toml"
    cfg.write_text("[simulation]\ntf = 0.2\nrtol = 1e-6\natol = 1e-8\n")
    sent = _ctrl_c_while_renaming(monkeypatch, ".run.csv.partial-")  # as the CSV is renamed, before its record
    out = tmp_path / "run.csv"
    argv = ["simulate", "--finger", "thumb", "--controller", "pid", "--config", cfg, "--out", out]
    code, _, err = _run(argv, capsys)
    assert sent and code == 130 and "interrupted" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.csv.json", "short.toml"]
    assert json.loads((tmp_path / "run.csv.json").read_text())["smarthand_version"]


@pytest.fixture
def guard():
    """SIGTERM and SIGHUP raise in this test rather than end the test session, should they get past `main`."""

    def handler(signum, frame):
        raise AssertionError(f"{signal.Signals(signum).name} got past smarthand's handling")

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGHUP)}
    yield
    for sig, h in previous.items():
        signal.signal(sig, h)


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129)], ids=["SIGTERM", "SIGHUP"])
@pytest.mark.parametrize("stage", ["during the runs", "while saving a figure", "during the final renames"])
def test_sigterm_and_sighup_are_handled_as_ctrl_c(
    fast, guard, monkeypatch, tmp_path, quick_config, capsys, stage, sig, code
):
    # SIGTERM and SIGHUP left .t.partial-* directories with partial figures and 0-byte CSVs
    out = tmp_path / "res"
    before = _existing(out)
    if stage == "during the runs":
        monkeypatch.setattr(reproduce, "run_study", lambda *a, **k: os.kill(os.getpid(), sig) or time.sleep(5))
    elif stage == "while saving a figure":
        monkeypatch.setattr(matplotlib.figure.Figure, "savefig", lambda *a, **k: os.kill(os.getpid(), sig))
    else:
        sent = _ctrl_c_while_renaming(monkeypatch, ".res.partial-", sig)
    code_, _, err = _run(["reproduce", "--config", quick_config, "--out", out, "--force"], capsys)
    assert code_ == code and "Traceback" not in err
    what = "terminated (SIGTERM)" if sig == signal.SIGTERM else "hung up (SIGHUP)"
    assert err.splitlines()[-1] == f"smarthand: {what}; no partial output was kept"
    if stage == "during the final renames":  # held until the new run is in place, whole
        assert sent and {p.name for p in out.iterdir()} == EXPECTED_FILES
    else:
        assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]  # no .partial, no .old


# --- a real Ctrl-C (SIGINT) to a running `python -m smarthand reproduce` ---------------------------------


def _start(argv, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", "smarthand", *map(str, argv)],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "MPLBACKEND": "Agg"},
    )


def _interrupt_after_first_run(proc, timeout=30.0):
    """Wait for the first "ran ..." progress line (the run is inside its temporary directory), then SIGINT."""
    start = time.monotonic()
    seen = []
    for line in proc.stdout:
        seen.append(line)
        if line.lstrip().startswith("ran "):
            break
        assert time.monotonic() - start < timeout, seen
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=timeout)
    return "".join(seen) + out, err


def test_sigint_to_a_running_reproduce(tmp_path):
    # the paper's full 20 s study: long enough to be interrupted in the middle of its runs
    fresh = tmp_path / "fresh"
    fresh.mkdir()
    kept = tmp_path / "kept"
    kept.mkdir()
    before = _existing(kept / "res")
    procs = [_start(["reproduce", "--out", "res"], fresh), _start(["reproduce", "--out", "res", "--force"], kept)]
    results = [_interrupt_after_first_run(p) for p in procs]
    for proc, (out, err) in zip(procs, results):
        assert proc.returncode == 130, (out, err)
        assert "interrupted" in err and "Traceback" not in err, err
    assert list(fresh.iterdir()) == []  # no output directory, no .partial directory
    assert sorted(p.name for p in kept.iterdir()) == ["res"] and _tree(kept / "res") == before


def test_two_concurrent_runs_on_one_output_one_wins_the_other_keeps_its_results(tmp_path, quick_config):
    # both exited 0 and the later silently replaced the earlier
    procs = [_start(["reproduce", "--config", quick_config, "--out", "same"], tmp_path) for _ in range(2)]
    results = [p.communicate(timeout=120) for p in procs]
    codes = sorted(p.returncode for p in procs)
    assert codes == [0, 1], results
    ((_, loser_err),) = [r for p, r in zip(procs, results) if p.returncode == 1]
    assert "Traceback" not in loser_err
    assert loser_err.splitlines()[-1] == (
        "smarthand: error: output 'same' appeared while this command ran; nothing was replaced, this run's results "
        "are in 'same.1'"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["same", "same.1"]
    for out in (tmp_path / "same", tmp_path / "same.1"):
        assert {p.name for p in out.iterdir()} == EXPECTED_FILES
        assert json.loads((out / "metrics.json").read_text())["scenario"]["simulation"]["tf"] == 1.0
