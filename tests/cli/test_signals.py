"""SIGTERM and SIGHUP end a command as Ctrl-C does: temporary outputs removed, one line, exit 128 + the signal.

Oracles: the signal handlers in place before and after, the exception a signal raises, and for real commands the
exit code, standard error and the file system after the fact. Real signals are sent to the test process only inside
`handled_signals` (or `uninterrupted`), with a guard handler around each test so that a failure cannot end the test
session; to running commands they are sent as to any process (a subprocess of ``python -m smarthand``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smarthand.cli.atomic import atomic_directory
from smarthand.cli.main import main
from smarthand.cli.signals import Interrupted, handled_signals, interruption, uninterrupted

SIGNALS = {"SIGTERM": (signal.SIGTERM, 143, "terminated (SIGTERM)"), "SIGHUP": (signal.SIGHUP, 129, "hung up (SIGHUP)")}
SHORT = "[simulation]\ntf = 0.5\ndt_out = 0.05\n"


class ReachedTheTestProcess(Exception):
    """A signal got past the code under test to the guard handler."""


@pytest.fixture(autouse=True)
def guard():
    """While a test runs, SIGTERM and SIGHUP raise here rather than end the test session."""

    def handler(signum, frame):
        raise ReachedTheTestProcess(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGHUP)}
    yield handler
    for sig, h in previous.items():
        signal.signal(sig, h)


# --- the handlers ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["SIGINT", *SIGNALS])
def test_each_signal_raises_an_interruption_inside_and_is_restored_after(guard, name):
    sig = getattr(signal, name)
    before = signal.getsignal(sig)
    with pytest.raises(Interrupted) as exc:
        with handled_signals():
            os.kill(os.getpid(), sig)
            time.sleep(1)  # the handler runs at once; never reached
    assert exc.value.signum == sig and isinstance(exc.value, KeyboardInterrupt)
    assert signal.getsignal(sig) is before


def test_an_ignored_signal_stays_ignored():
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup; the guard restores it after
    with handled_signals():
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        os.kill(os.getpid(), signal.SIGHUP)
    assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN


@pytest.mark.parametrize("name", ["SIGINT", *SIGNALS])
def test_a_signal_during_the_renames_is_delivered_after_them(name):
    sig = getattr(signal, name)
    done = []
    with pytest.raises(Interrupted) as exc:
        with handled_signals():
            with uninterrupted():
                os.kill(os.getpid(), sig)
                time.sleep(0.05)
                done.append("renamed")
    assert done == ["renamed"] and exc.value.signum == sig


class _SignalledWhileFinalized:
    """Sends a signal from its finalizer: the handler's `Interrupted` is raised inside ``__del__``."""

    def __init__(self, sig: int) -> None:
        self.sig = sig

    def __del__(self) -> None:
        os.kill(os.getpid(), self.sig)
        time.sleep(0.05)  # the handler runs here, inside the finalizer


@pytest.mark.parametrize("name", ["SIGINT", *SIGNALS])
def test_an_interruption_lost_in_a_finalizer_is_raised_again_silently(name, capsys):
    # Python swallows an exception raised in __del__ ("Exception ignored in ..."): seen under load as a
    # reproduce that went on to completion after Ctrl-C, with a traceback on stderr
    sig = getattr(signal, name)
    went_on = []
    with pytest.raises(Interrupted) as exc:
        with handled_signals():
            obj = _SignalledWhileFinalized(sig)
            del obj
            went_on.append("the command went on")
    assert went_on == ["the command went on"] and exc.value.signum == sig
    assert capsys.readouterr().err == ""  # no "Exception ignored" report


def test_an_interruption_lost_in_a_finalizer_stops_the_commit():
    committed = []
    with pytest.raises(Interrupted):
        with handled_signals():
            obj = _SignalledWhileFinalized(signal.SIGINT)
            del obj
            with uninterrupted():
                committed.append("renamed")
    assert committed == []


def test_a_lost_interruption_then_an_error_still_removes_the_partial_output(tmp_path):
    # the cleanup of the error must run although an interruption is pending (it holds signals too)
    with pytest.raises(Interrupted):
        with handled_signals():
            with atomic_directory(tmp_path / "out"):
                obj = _SignalledWhileFinalized(signal.SIGINT)
                del obj
                raise OSError("disk full")
    assert list(tmp_path.iterdir()) == []


def test_an_interruption_that_code_caught_stops_the_commit():
    committed = []
    with pytest.raises(Interrupted):
        with handled_signals():
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(1)
            except KeyboardInterrupt:
                pass  # e.g. an optional import's fallback
            with uninterrupted():
                committed.append("renamed")
    assert committed == []


def test_a_nested_block_keeps_the_outer_blocks_lost_interruption():
    committed = []
    with pytest.raises(Interrupted):
        with handled_signals():
            obj = _SignalledWhileFinalized(signal.SIGINT)
            del obj
            with handled_signals():
                pass
            with uninterrupted():
                committed.append("renamed")
    assert committed == []


def test_an_exception_a_signal_turned_into_another_is_that_signal():
    # raised inside an extension module's initialisation, the interruption comes out as an ImportError
    with pytest.raises(Interrupted) as exc:
        with handled_signals():
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(1)
            except KeyboardInterrupt:
                raise ImportError("initialization failed") from None
    assert exc.value.signum == signal.SIGTERM
    with pytest.raises(ImportError), handled_signals():  # without a signal, an error stays itself
        raise ImportError("initialization failed")


def test_the_line_and_the_exit_code_of_each_signal():
    assert interruption(KeyboardInterrupt()) == ("smarthand: interrupted; no partial output was kept", 130)
    assert interruption(Interrupted(signal.SIGINT))[1] == 130
    for sig, code, what in SIGNALS.values():
        assert interruption(Interrupted(sig)) == (f"smarthand: {what}; no partial output was kept", code)


# --- commands ended by a signal, in this process ---------------------------------------------------------


@pytest.mark.parametrize("name", list(SIGNALS))
def test_a_study_ended_by_a_signal_leaves_nothing(tmp_path, monkeypatch, capsys, name):
    import smarthand.analysis.robustness as robustness

    sig, code, what = SIGNALS[name]

    def study(*args, **kwargs):
        os.kill(os.getpid(), sig)
        time.sleep(1)

    monkeypatch.setattr(robustness, "robustness_study", study)
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT)
    argv = ["study", "robustness", "--n", "2", "--controllers", "pd", "--fingers", "thumb", "--config", str(cfg)]
    assert main([*argv, "--out", str(tmp_path / "study")]) == code
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == f"smarthand: {what}; no partial output was kept" and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.toml"]


@pytest.mark.parametrize("name", list(SIGNALS))
def test_a_simulation_ended_by_a_signal_writes_neither_the_csv_nor_its_record(tmp_path, monkeypatch, capsys, name):
    import smarthand.simulation as simulation

    sig, code, what = SIGNALS[name]
    original = simulation.simulate_compiled

    def simulate(*args, **kwargs):
        res = original(*args, **kwargs)
        os.kill(os.getpid(), sig)
        return res

    monkeypatch.setattr(simulation, "simulate_compiled", simulate)
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT)
    argv = ["simulate", "--finger", "thumb", "--controller", "pid", "--config", str(cfg)]
    assert main([*argv, "--out", str(tmp_path / "run.csv")]) == code
    assert capsys.readouterr().err.splitlines()[-1] == f"smarthand: {what}; no partial output was kept"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short.toml"]


# --- a real signal to a running `python -m smarthand reproduce` -------------------------------------------


def _start(argv, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", "smarthand", *map(str, argv)],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "MPLBACKEND": "Agg"},
    )


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _earlier_output(directory: Path) -> dict[str, bytes]:
    with atomic_directory(directory) as tmp:
        (tmp / "runs").mkdir()
        (tmp / "metrics.json").write_text('{"an": "earlier run"}')
        (tmp / "runs" / "old.csv").write_text("t\n0\n")
    return _tree(directory)


@pytest.mark.parametrize("name", list(SIGNALS))
def test_a_signal_to_a_running_reproduce(tmp_path, name):
    sig, code, what = SIGNALS[name]
    fresh, kept = tmp_path / "fresh", tmp_path / "kept"
    fresh.mkdir()
    kept.mkdir()
    before = _earlier_output(kept / "res")
    procs = [_start(["reproduce", "--out", "res"], fresh), _start(["reproduce", "--out", "res", "--force"], kept)]
    for proc in procs:
        start = time.monotonic()
        for line in proc.stdout:  # the first run is done: the study is inside its temporary directory
            if line.lstrip().startswith("ran "):
                break
            assert time.monotonic() - start < 60
        assert proc.poll() is None, "the run ended before the signal"
        proc.send_signal(sig)
    for proc in procs:
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == code, (out, err)
        assert err.splitlines()[-1] == f"smarthand: {what}; no partial output was kept" and "Traceback" not in err
    assert list(fresh.iterdir()) == []  # no output directory, no .partial directory
    assert sorted(p.name for p in kept.iterdir()) == ["res"] and _tree(kept / "res") == before


def test_a_later_run_removes_what_a_killed_one_left(tmp_path):
    # SIGKILL cannot be handled: the temporary directory stays, and the next run beside it removes it
    proc = _start(["reproduce", "--out", "res"], tmp_path)
    start = time.monotonic()
    for line in proc.stdout:
        if line.lstrip().startswith("ran "):
            break
        assert time.monotonic() - start < 60
    proc.kill()
    proc.communicate(timeout=60)
    left = [p.name for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(".res.partial-") and f"-{proc.pid}-" in left[0]
    with atomic_directory(tmp_path / "res") as out:
        (out / "a").write_text("a")
    assert [p.name for p in tmp_path.iterdir()] == ["res"]
    assert Path(tmp_path / "res" / "a").read_text() == "a"
