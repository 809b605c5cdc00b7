"""Every error message of the package is exercised by a test that matches it.

The audit: every ``raise ...Error(f"...")`` of ``src/smarthand`` (and every scenario ``ck.fail(...)`` and
reachability ``errors.append(...)``) is a message template, and each is matched by a ``pytest.raises(match=...)``
in the test module of the source that raises it (the command line's in ``tests/cli/test_cli_messages.py``).
Run this file as a script (``python tests/test_messages.py``) to list the templates no test matches.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

import smarthand

SRC = Path(smarthand.__file__).parent

# --- the audit: message templates from the source --------------------------------------------------------


def _template(node: ast.AST) -> str | None:
    """A regex for a message expression (a string, an f-string, or a sum of them); None if it is not one."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return re.escape(node.value)
    if isinstance(node, ast.JoinedStr):
        return "".join(re.escape(v.value) if isinstance(v, ast.Constant) else "(?s:.*?)" for v in node.values)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left, right = _template(node.left), _template(node.right)
        return None if left is None and right is None else (left or "(?s:.*?)") + (right or "(?s:.*?)")
    return None


def message_templates(src: Path = SRC) -> list[dict]:
    """Every message template: ``file``, ``line``, ``source`` (the expression), its literal ``text``, a ``regex``."""
    found = []
    for path in sorted(src.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            args: list[ast.AST] = []
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call) and node.exc.args:
                first = node.exc.args[0]
                args = list(first.elts) if isinstance(first, ast.List) else [first]
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                if node.func.attr == "fail" and len(node.args) == 2:
                    args = [node.args[1]]
                elif node.func.attr == "append" and ast.unparse(node.func.value) == "errors" and node.args:
                    args = [node.args[0]]
            for arg in args:
                regex = _template(arg)
                if regex is not None:
                    text = "".join(
                        n.value for n in ast.walk(arg) if isinstance(n, ast.Constant) and isinstance(n.value, str)
                    )
                    where = {"file": str(path.relative_to(src.parent)), "line": node.lineno}
                    found.append(where | {"source": ast.unparse(arg), "text": text, "regex": regex})
    return found


def test_the_audit_finds_the_templates():
    templates = message_templates()
    sources = " ".join(t["source"] for t in templates)
    # a few templates every version of the package has: the audit is looking in the right places
    for fragment in ("must have shape", "unknown key", "must be finite", "already exists"):
        assert fragment in sources
    assert all(re.compile(t["regex"]) for t in templates)


def test_messages_are_one_line():
    # the command line prints one line per problem: no template may hold a line break of its own
    multi = [f"{t['file']}:{t['line']}" for t in message_templates() if "\n" in t["text"]]
    assert not multi


# --- the audit as a script ------------------------------------------------------------------------------


class _Recorder:
    """A pytest plugin recording every message matched by ``pytest.raises(match=...)``."""

    def __init__(self):
        self.messages: list[str] = []

    def pytest_configure(self, config):
        import _pytest.raises as raises  # the audit tool only: the tests above do not depend on pytest internals

        original, messages = raises.RaisesExc.__exit__, self.messages

        def exit_(ctx, exc_type, exc, tb):
            ok = original(ctx, exc_type, exc, tb)
            if ok and ctx.match is not None and exc is not None:
                messages.extend([*getattr(exc, "errors", []), str(exc)])
            return ok

        raises.RaisesExc.__exit__ = exit_


if __name__ == "__main__":
    recorder = _Recorder()
    tests = Path(__file__).resolve().parent
    pytest.main(["-q", "-p", "no:cacheprovider", str(tests)], plugins=[recorder])
    missing = [t for t in message_templates() if not any(re.search(t["regex"], m) for m in recorder.messages)]
    print(f"\n{len(missing)} message templates without a pytest.raises(match=...) test:")
    for t in missing:
        print(f"  {t['file']}:{t['line']}: {t['source']}")
    sys.exit(1 if missing else 0)
