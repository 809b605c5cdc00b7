"""Run the ``smarthand`` command in a subprocess whose address space is limited (``from limited import ...``).

Memory tests run this way, so that a request that does exhaust memory ends that subprocess with a
`MemoryError` (a traceback, exit 1) instead of taking the test machine down; a request refused as it should
be exits 2 with one ``smarthand: error:`` line, well within the limit (a refusal needs about 400 MB).
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys

#: Address space of the subprocess [bytes]: room for Python, NumPy, SciPy and SymPy, not for what was refused.
ADDRESS_SPACE = 2 * 2**30


def _limit(limit: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    return apply


def run_limited(args: list[str], *, cwd, timeout: float = 120.0, limit: int = ADDRESS_SPACE, stdin=None):
    """``python -m smarthand *args`` in `cwd` under an address-space limit; the `CompletedProcess` (text).

    Parameters
    ----------
    args : list of str
        The command line after ``smarthand``.
    cwd : path
        Working directory.
    timeout : float
        Seconds before the subprocess is killed (`subprocess.TimeoutExpired`).
    limit : int
        ``RLIMIT_AS`` of the subprocess [bytes].
    stdin : file, optional
        Its standard input (default: none).
    """
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "smarthand", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=_limit(limit),
        stdin=subprocess.DEVNULL if stdin is None else stdin,
    )


def python_limited(code: str, *, cwd, timeout: float = 120.0, limit: int = ADDRESS_SPACE):
    """``python -c code`` in `cwd` under an address-space limit; the `CompletedProcess` (text).

    For library calls that would allocate without bound if their checks regressed: the code prints what the
    test asserts on.
    """
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=_limit(limit),
        stdin=subprocess.DEVNULL,
    )


def refusals(calls: dict[str, str], *, cwd, setup: str = "", timeout: float = 120.0) -> dict[str, str]:
    """Run each of `calls` (name -> a Python expression) under an address-space limit; name -> its error message.

    Each expression must raise a `SmarthandError`; what else happens (it returns, or raises another
    exception, a `MemoryError` included) is reported as the message ``"<no refusal: ...>"``.
    """
    lines = [
        "import json",
        "from smarthand import SmarthandError",
        setup,
        "out = {}",
    ]
    for name, call in calls.items():
        lines += [
            "try:",
            f"    {call}",
            f"    out[{name!r}] = '<no refusal: returned>'",
            "except SmarthandError as exc:",
            f"    out[{name!r}] = str(exc)",
            "except BaseException as exc:",
            f"    out[{name!r}] = f'<no refusal: {{type(exc).__name__}}: {{exc}}>'",
        ]
    lines.append("print(json.dumps(out))")
    proc = python_limited("\n".join(lines), cwd=cwd, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    import json

    return json.loads(proc.stdout.strip().splitlines()[-1])


def assert_refused(proc, *patterns: str) -> str:
    """Assert exit 2, no traceback, and one ``smarthand: error:`` line containing every pattern; that line."""
    import re

    err = proc.stderr
    assert proc.returncode == 2, (proc.returncode, err[-2000:])
    assert "Traceback" not in err and "MemoryError" not in err, err[-2000:]
    lines = [line for line in err.splitlines() if line.startswith("smarthand: error:")]
    assert len(lines) == 1, err
    for p in patterns:
        assert re.search(p, lines[0]), (p, lines[0])
    return lines[0]
