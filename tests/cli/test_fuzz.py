"""The command line under random arguments: whatever the flags and values, no traceback escapes.

Hypothesis builds argument lists for every command from the parser itself (its flags, their choices), over
a cheap valid command line of each: it replaces values, adds flags, drops required ones and inserts stray
tokens, with values from strings (unicode, empty), numbers (nan, inf, -0, 1e308, 5e-324, integers beyond
any limit) and prepared files (valid, invalid, missing, not UTF-8, a directory). Each example runs
in-process (`smarthand.cli.main.main`) in a fresh directory with outputs there. Most examples fail
validation at once; the valid ones run a 0.05 s horizon.

What must hold: the command returns 0, 1 or 2 (or argparse exits with 0 or 2); nothing else escapes;
stderr has no traceback; a failure says why on a ``smarthand: error:`` line (argparse's own:
``smarthand CMD: error:``) in the command line's language, never naming a Python parameter
(`` `dt` ``, `` `scheduler` ``).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from smarthand.cli.main import build_parser, main

#: A scenario whose runs are short: 0.05 s, a two-generation GA tuning, a 5-epoch ANFIS.
TINY = """\
[simulation]
tf = 0.05
[controllers.pid_ga]
popsize = 5
maxiter = 2
[ik.anfis]
epochs = 5
[ik.ga]
maxiter = 50
"""

FILES = {
    "tiny.toml": TINY,
    "bad.toml": "[fingers.thumb]\nmasses = [-1.0, 0.031]\n",
    "broken.toml": "[simulation\n",
    "targets.csv": "x,y\n0.04,0.06\n0.2,0.0\n",
    "model.npz": "not a model\n",
    "existing.csv": "an earlier result\n",
}

#: A cheap, valid command line of every command, which the examples then mutate.
BASE = {
    "reproduce": ["reproduce", "--config", "tiny.toml", "--out", "out"],
    "simulate": ["simulate", "--finger", "thumb", "--controller", "pid", "--config", "tiny.toml", "--out", "o.csv"],
    "equations": ["equations", "--finger", "thumb", "--config", "tiny.toml"],
    "ik": ["ik", "--finger", "thumb", "--method", "newton", "--targets", "targets.csv", "--out", "o.csv"],
    "train-anfis": ["train-anfis", "--finger", "thumb", "--config", "tiny.toml", "--out", "m.npz"],
    "ik-benchmark": ["ik-benchmark", "--n-targets", "2", "--ga-targets", "1", "--config", "tiny.toml"],
    "config show": ["config", "show"],
    "export urdf": ["export", "urdf", "--preset", "paper", "--out", "hand.urdf"],
    "study robustness": [
        *("study", "robustness", "--n", "1", "--controllers", "pd", "--fingers", "thumb"),
        *("--config", "tiny.toml", "--out", "out"),
    ],
    "study sweep": [
        *("study", "sweep", "--controller", "pd", "--x", "kp=1,2", "--y", "kd=1,2", "--fingers", "thumb"),
        *("--config", "tiny.toml", "--out", "out"),
    ],
}

#: Values a number flag may get: every kind of float and integer (no mid-size count that would run for minutes).
NUMBERS = ["0", "-1", str(10**30), "nan", "inf", "-0", "1e308", "1e-308", "-inf", "5e-324", "1", "2", "0.5"]
NUMBERS += ["1e-3", "20", str(2**63), str(-(10**30)), "-1e308", "1e30", "-nan", "0x10", "1_000", " 1 "]
PATHS = ["", *FILES, "missing.toml", "adir", ".", "adir/inside.csv", "not-utf8.csv"]
#: Words of the command line's own vocabulary, for the options that take free text.
WORDS = ["pid_ga", "pid", "lqr", "lqr_inf", "pd", "pid_torque", "thumb", "index", "pid,lqr", "thumb,index", ","]
WORDS += ["kp=1,2", "kp=1:1000:3", "kp=lin:1:2:2", "ki=0,1", "q_scale=1e-300,1e300", "kp=1:1:0", "kp=nan,1"]
#: Flags whose value names a file to read, or one to write.
INPUTS = {"--config", "--targets", "--model"}
OUTPUTS = {"--out"}


def _commands() -> dict[str, argparse.ArgumentParser]:
    """Every command's own parser, keyed as in `BASE` (``"study sweep"``)."""
    found = {}

    def walk(parser: argparse.ArgumentParser, prefix: str) -> None:
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            found[prefix] = parser
        for action in subs:
            for name, sub in action.choices.items():
                walk(sub, f"{prefix} {name}".strip())

    walk(build_parser(), "")
    return found


COMMANDS = _commands()


def _flags(command: str) -> dict[str, argparse.Action]:
    """The options of `command` (their long names), help excepted."""
    return {
        a.option_strings[-1]: a
        for a in COMMANDS[command]._actions
        if a.option_strings and not isinstance(a, argparse._HelpAction)
    }


text = st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)), max_size=12)


@st.composite
def values(draw, flag: str, action: argparse.Action) -> str:
    """A value for `flag`: one of its choices, a number, a file, or any text."""
    specials = [*NUMBERS, *(sorted(action.choices) if action.choices else [])]
    specials += PATHS if flag in INPUTS or flag in OUTPUTS else []
    specials += WORDS if action.type is None and not action.choices else []
    value = draw(st.one_of(st.sampled_from(specials), text))  # the special values as often as any text
    if flag == "--scheduler":  # an address with a port would wait for a connection: keep them unconnectable
        value = value.replace(":", "")
    if flag in OUTPUTS:  # outputs stay in the example's directory (special paths are output.py's tests)
        value = value.replace("/", "_") if value != "adir/inside.csv" else value
        value = "out-dotdot" if value == ".." else value
    return value


@st.composite
def command_lines(draw) -> list[str]:
    """A mutated command line of one command."""
    command = draw(st.sampled_from(sorted(BASE)))
    argv = list(BASE[command])
    flags = _flags(command)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["set", "set", "set", "set", "drop", "stray"])) if flags else "stray"
        if op == "stray":
            argv.insert(draw(st.integers(0, len(argv))), draw(st.one_of(text, st.sampled_from(NUMBERS))))
            continue
        flag = draw(st.sampled_from(sorted(flags)))
        action = flags[flag]
        if flag in argv:
            i = argv.index(flag)
            del argv[i : i + (1 if action.nargs == 0 else 2)]
        if op == "drop":
            continue
        if action.nargs == 0:
            argv.append(flag)
        else:
            argv += [flag, draw(values(flag, action))]
    return argv


def _prepare(directory: Path) -> None:
    for name, content in FILES.items():
        (directory / name).write_text(content, encoding="utf-8")
    (directory / "not-utf8.csv").write_bytes("x,y\n0,0 # r\xe9glage\n".encode("latin-1"))
    (directory / "adir").mkdir()


#: A line of an error: ours, or argparse's (``smarthand simulate: error: ...``).
ERROR_LINE = re.compile(r"^smarthand(?: [\w-]+)*: error: \S")
#: A Python parameter named in backquotes, as the library's messages do.
PYTHON_NAME = re.compile(r"`[A-Za-z_]\w*`")


def _run(argv: list[str]) -> tuple[object, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse: --help, --version (0) and usage errors (2)
            code = ("exit", exc.code)
    return code, err.getvalue()


@settings(
    max_examples=160,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(argv=command_lines())
def test_no_traceback_escapes_whatever_the_arguments(argv):
    home = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="smarthand-fuzz-") as directory:
        _prepare(Path(directory))
        os.chdir(directory)
        try:
            code, err = _run(argv)  # any other exception fails the example, with the argv that raised it
            event(f"{argv[0]}: {code}")
        finally:
            os.chdir(home)
    assert "Traceback" not in err, (argv, err)
    if isinstance(code, tuple):
        assert code[1] in (0, 2), (argv, code, err)
        failed = code[1] != 0
    else:
        assert code in (0, 1, 2), (argv, code, err)
        failed = code != 0
    errors = [line for line in err.splitlines() if ERROR_LINE.match(line)]
    if failed:
        assert errors, (argv, code, err)  # a failure says why
    for line in errors:
        assert not PYTHON_NAME.search(line), (argv, line)  # in the command line's language
