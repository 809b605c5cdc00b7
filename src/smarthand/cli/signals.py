"""Signals as the command line treats them: Ctrl-C, SIGTERM and SIGHUP all end a command the same clean way.

`handled_signals` wraps a whole command (in `smarthand.cli.main.main`): each of SIGINT, SIGTERM and SIGHUP
raises `Interrupted`, a `KeyboardInterrupt`, so that every cleanup that runs for Ctrl-C (the temporary
outputs removed by `smarthand.cli.atomic`) runs for the other two as well; `interruption` gives the one line
and the exit code (128 + the signal's number: 130, 143, 129). `uninterrupted` holds the three over a few
renames, so that outputs appear all together or not at all.

An exception raised by a signal handler is lost when the signal lands inside a finalizer (a ``__del__``, a
weakref callback): Python reports it as "Exception ignored in ..." and goes on; inside an extension module's
initialisation it becomes an ImportError; code may catch it. So the handler also records the signal; within
`handled_signals` such a lost `Interrupted` is not printed, and it is raised again before any output is
committed (`uninterrupted`, unless an exception is already unwinding: its cleanup runs), in place of any
other exception, and when the command would otherwise return. The handlers are swapped with the signals
blocked (POSIX), so one arriving meanwhile reaches the handler in place after the swap.

Only the standard library: the console script imports this before anything heavy, so that a signal during
the imports of NumPy and Numba is handled like any other.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = ["HANDLED_SIGNALS", "Interrupted", "handled_signals", "interruption", "raise_pending", "uninterrupted"]

#: The signals that end a command cleanly (SIGHUP where the platform has it).
HANDLED_SIGNALS: tuple[int, ...] = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)

_WHAT = {"SIGINT": "interrupted", "SIGTERM": "terminated (SIGTERM)", "SIGHUP": "hung up (SIGHUP)"}


class Interrupted(KeyboardInterrupt):
    """A command ended by a signal; a `KeyboardInterrupt`, so it unwinds exactly as Ctrl-C does.

    Parameters
    ----------
    signum : int
        The signal's number.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


#: Signals received under the innermost `handled_signals`; its block has not ended by their `Interrupted` yet.
_pending: list[int] = []


def _raise(signum: int, frame: object) -> None:
    _pending.append(signum)
    raise Interrupted(signum)


def _quiet_lost_interruptions(previous):
    def hook(unraisable) -> None:
        if not isinstance(unraisable.exc_value, Interrupted):  # a lost one stays in _pending: raised again later
            previous(unraisable)

    return hook


def raise_pending() -> None:
    """Raise `Interrupted` for a signal received whose exception was lost (a finalizer, code that caught it).

    Nothing while an exception is unwinding (the interruption itself, or whatever it caused, with its
    cleanup still to run), nor when no signal was received.
    """
    if _pending and sys.exc_info()[1] is None:
        raise Interrupted(_pending[0])


@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    # POSIX: a signal arriving while the handlers are swapped waits, and reaches the handler in place after
    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None:
        yield
        return
    old = mask(signal.SIG_BLOCK, HANDLED_SIGNALS)
    try:
        yield
    finally:
        mask(signal.SIG_SETMASK, old)


def _on_main_thread() -> bool:
    # Python runs signal handlers in the main thread only, and only the main thread may install them
    return threading.current_thread() is threading.main_thread()


@contextlib.contextmanager
def handled_signals() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise `Interrupted`; the previous handlers come back after.

    A signal the parent process set to be ignored (``nohup``, a background job of a script) stays ignored.
    Outside the main thread this does nothing.
    """
    if not _on_main_thread():
        yield
        return
    previous: dict[int, object] = {}
    hook = sys.unraisablehook
    outer = _pending[:]  # a nested block keeps the outer one's signals
    _pending.clear()
    try:
        with _signals_blocked():
            sys.unraisablehook = _quiet_lost_interruptions(hook)
            for sig in HANDLED_SIGNALS:
                if signal.getsignal(sig) is not signal.SIG_IGN:
                    previous[sig] = signal.signal(sig, _raise)
        try:
            yield
        except KeyboardInterrupt:
            raise  # it arrived
        except BaseException:
            # raised inside an extension module's initialisation, `Interrupted` comes out as an ImportError
            # ("initialization failed"), and so on: whatever a signal caused is that signal
            if _pending:
                raise Interrupted(_pending[0]) from None
            raise
        if _pending:  # swallowed on the way (in a finalizer, or by code that caught it) yet never raised here
            raise Interrupted(_pending[0])
    finally:
        with _signals_blocked():
            for sig, handler in previous.items():
                signal.signal(sig, signal.SIG_DFL if handler is None else handler)
            sys.unraisablehook = hook
            _pending[:] = outer


def interruption(exc: KeyboardInterrupt) -> tuple[str, int]:
    """The line to print and the exit code for a command ended by `exc`.

    Parameters
    ----------
    exc : KeyboardInterrupt
        An `Interrupted` (its signal) or a plain `KeyboardInterrupt` (Ctrl-C).

    Returns
    -------
    line : str
        ``"smarthand: interrupted; no partial output was kept"``, or ``terminated (SIGTERM)``, ``hung up (SIGHUP)``.
    code : int
        128 + the signal's number: 130 (SIGINT), 143 (SIGTERM), 129 (SIGHUP).
    """
    signum = getattr(exc, "signum", signal.SIGINT)
    what = _WHAT.get(signal.Signals(signum).name, f"ended by signal {signum}")
    return f"smarthand: {what}; no partial output was kept", 128 + int(signum)


@contextlib.contextmanager
def uninterrupted() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP over a few renames, so that outputs appear all together or not at all.

    A signal that arrives inside the block is recorded (Python runs handlers in the main thread, whichever
    thread the signal hits) and delivered again, to the handler in place before the block, once the block is
    done: under `handled_signals` it then raises `Interrupted`. Outside the main thread this does nothing.
    """
    if not _on_main_thread():
        yield
        return
    raise_pending()  # a signal received whose exception was lost: commit nothing
    held: list[int] = []
    previous: dict[int, object] = {}
    try:
        for sig in HANDLED_SIGNALS:
            if signal.getsignal(sig) is not signal.SIG_IGN:
                previous[sig] = signal.signal(sig, lambda signum, frame: held.append(signum))
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
        if held:
            signal.raise_signal(held[0])
