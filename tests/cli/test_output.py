"""Outputs are never lost or half-written, are never mixed with an earlier run, and record what produced them.

Oracles: the file system after the fact. An interrupted command (Ctrl-C simulated in-process at every stage of
`reproduce`, and a real SIGINT to a subprocess) must exit with 130 and "interrupted", leave no output and no
temporary (``.partial``) file, and leave an existing output directory exactly as it was; ``--force`` replaces a
directory whole; provenance is compared with what is installed.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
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
import smarthand.cli.output as output
import smarthand.cli.reproduce as reproduce
from smarthand.analysis.tables import Table
from smarthand.cli.main import main
from smarthand.cli.output import (
    OutputExistsError,
    atomic_directory,
    atomic_file,
    refuse_existing,
    scenario_record,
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
    "runs",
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


def _existing(directory: Path) -> dict[str, bytes]:
    (directory / "runs").mkdir(parents=True)
    (directory / "metrics.json").write_text('{"an": "earlier run"}')
    (directory / "runs" / "old.csv").write_text("t\n0\n")
    (directory / "notes.txt").write_text("mine")
    return _tree(directory)


def test_an_existing_directory_is_refused_and_untouched(tmp_path, quick_config, capsys):
    out = tmp_path / "res"
    before = _existing(out)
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

    monkeypatch.setattr(output.os, "fdopen", fdopen)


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


def _ctrl_c_while_renaming(monkeypatch, prefix):
    """A real SIGINT arrives as the first temporary named `prefix`... is renamed into place."""
    original = os.replace
    sent = []

    def replace(src, dst, *args, **kw):
        if not sent and Path(src).name.startswith(prefix):
            sent.append(src)
            os.kill(os.getpid(), signal.SIGINT)
        return original(src, dst, *args, **kw)

    monkeypatch.setattr(output.os, "replace", replace)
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
