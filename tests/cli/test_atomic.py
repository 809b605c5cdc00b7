"""The atomic writers replace nothing they may not: no-replace renames, --force over smarthand's own only, pairs whole.

Oracles: the file system after the fact. A target that appears between the start and the commit (made here,
deterministically, from inside the writer's block) is left exactly as it was and the results are kept under the
name the error gives; `rename_noreplace` is checked on both of its routes (Linux's renameat2 and the portable
fallback); what ``--force`` may replace is checked on the special files a test may make (a FIFO, a socket, symbolic
links) and on the special directories (the current one and its parents, the home directory), never on a real device.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import pytest

import smarthand.cli.atomic as atomic
from smarthand.cli.atomic import (
    MARKER,
    OutputConflictError,
    OutputExistsError,
    OutputRefusedError,
    atomic_directory,
    atomic_file,
    atomic_files,
    kept_name,
    refuse_existing,
    remove_stale_partials,
    rename_noreplace,
)


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _names(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


@pytest.fixture(params=["renameat2", "portable"])
def route(request, monkeypatch):
    """Both routes of `rename_noreplace`: the system call (where there is one) and the fallback."""
    if request.param == "renameat2":
        if atomic._renameat2() is None:
            pytest.skip("no renameat2 on this system")
    else:
        monkeypatch.setattr(atomic, "_renameat2", lambda: None)
    return request.param


def _dead_pid() -> int:
    """The id of a process that has ended (and been reaped)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


# --- renaming without replacing -------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["file", "directory"])
@pytest.mark.parametrize("there", ["file", "directory with a file", "empty directory", "dangling link"])
def test_rename_noreplace_never_replaces_what_is_there(tmp_path, route, kind, there):
    src = tmp_path / "src"
    if kind == "file":
        src.write_text("new")
    else:
        src.mkdir()
        (src / "new.txt").write_text("new")
    dst = tmp_path / "dst"
    if there == "file":
        dst.write_text("precious")
    elif there == "dangling link":
        dst.symlink_to(tmp_path / "nowhere")
    else:
        dst.mkdir()
        if there == "directory with a file":
            (dst / "precious.txt").write_text("precious")
    before = _tree(tmp_path)
    with pytest.raises(FileExistsError):
        rename_noreplace(src, dst)
    assert _tree(tmp_path) == before and os.path.lexists(dst) and src.exists()
    if there == "dangling link":
        assert dst.is_symlink()


@pytest.mark.parametrize("kind", ["file", "directory"])
def test_rename_noreplace_moves_to_a_free_name(tmp_path, route, kind):
    src = tmp_path / "src"
    if kind == "file":
        src.write_text("new")
    else:
        src.mkdir()
        (src / "new.txt").write_text("new")
    rename_noreplace(src, tmp_path / "dst")
    assert _names(tmp_path) == ["dst"]
    assert (tmp_path / "dst").read_text() == "new" if kind == "file" else (tmp_path / "dst" / "new.txt").is_file()


# --- what --force may replace, refused before any work ---------------------------------------------------


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _socket(path: Path) -> None:
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    s.close()  # the socket file stays


def _link_to_a_file(path: Path) -> None:
    (path.parent / "target.txt").write_text("precious")
    path.symlink_to(path.parent / "target.txt")


def _link_to_a_directory(path: Path) -> None:
    (path.parent / "target").mkdir()
    (path.parent / "target" / "precious.txt").write_text("precious")
    path.symlink_to(path.parent / "target")


SPECIAL_FILES = {
    "named pipe": (_fifo, r"output '.*out' is a named pipe \(FIFO\); smarthand replaces only files and directories"),
    "socket": (_socket, r"output '.*out' is a socket; smarthand replaces only files and directories it wrote"),
    "link to a file": (_link_to_a_file, r"output '.*out' is a symbolic link; smarthand replaces only files"),
    "link to a directory": (_link_to_a_directory, r"output '.*out' is a symbolic link"),
}


@pytest.mark.parametrize("force", [False, True], ids=["", "--force"])
@pytest.mark.parametrize("case", list(SPECIAL_FILES))
def test_special_files_are_never_replaced(tmp_path, case, force):
    make, match = SPECIAL_FILES[case]
    out = tmp_path / "out"
    make(out)
    before = _names(tmp_path)
    with pytest.raises(OutputRefusedError, match=match + r".*even with --force: choose another --out"):
        refuse_existing([out], force=force)
    with pytest.raises(OutputRefusedError, match=match):
        atomic_file(out, "x", force=force)
    with pytest.raises(OutputRefusedError, match=match):
        with atomic_directory(out, force=force):
            pytest.fail("the block ran: work was done before the refusal")
    assert _names(tmp_path) == before  # nothing written beside it, no temporary left
    if "link" in case:  # neither the link nor what it points to
        assert (
            out.is_symlink()
            and (out.read_text() if out.is_file() else (out / "precious.txt").read_text()) == "precious"
        )


SPECIAL_DIRECTORIES = {
    ".": (lambda tmp: Path("."), r"output directory '\.' is the current directory; smarthand never replaces it"),
    "..": (lambda tmp: Path(".."), r"output directory '\.\.' holds the current directory; smarthand never"),
    "/": (lambda tmp: Path("/"), r"output directory '/' holds the current directory; smarthand never replaces it"),
    "the current directory, by its full name": (lambda tmp: tmp / "work", r"' is the current directory"),
    "the home directory": (lambda tmp: tmp / "home", r"output directory '.*home' is the home directory; smarthand"),
    "a parent of the home directory": (lambda tmp: tmp, r"' holds the (current|home) directory; smarthand never"),
}


@pytest.mark.parametrize("force", [False, True], ids=["", "--force"])
@pytest.mark.parametrize("case", list(SPECIAL_DIRECTORIES))
def test_the_current_and_home_directories_and_their_parents_are_never_replaced(tmp_path, monkeypatch, case, force):
    (tmp_path / "work").mkdir()
    (tmp_path / "home").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    where, match = SPECIAL_DIRECTORIES[case]
    out = where(tmp_path)
    with pytest.raises(OutputRefusedError, match=match + r".*even with --force: choose another --out"):
        refuse_existing([out], force=force)
    with pytest.raises(OutputRefusedError, match=match):
        with atomic_directory(out, force=force):
            pytest.fail("the block ran: work was done before the refusal")
    assert _names(tmp_path) == ["home", "work"] and _names(tmp_path / "work") == []


def _smarthand_output(directory: Path, files: dict[str, str]) -> dict[str, bytes]:
    with atomic_directory(directory) as tmp:
        for name, text in files.items():
            (tmp / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp / name).write_text(text)
    return _tree(directory)


def test_force_replaces_a_directory_smarthand_wrote_and_nothing_else(tmp_path):
    out = tmp_path / "res"
    _smarthand_output(out, {"metrics.json": "{}", "runs/a.csv": "t\n0\n"})
    record = json.loads((out / MARKER).read_text())
    assert record["files"] == {"metrics.json": 2, "runs/a.csv": 4} and record["directories"] == ["runs"]
    refuse_existing([out], force=True)  # smarthand's own: may be replaced
    with pytest.raises(OutputExistsError, match=r"output directory '.*res' already exists; pass --force"):
        refuse_existing([out], force=False)
    with atomic_directory(out, force=True) as tmp:
        (tmp / "new.txt").write_text("new")
    assert _names(out) == [MARKER, "new.txt"] and _names(tmp_path) == ["res"]


FOREIGN = {
    "a file of someone's": lambda out: (out / "notes.txt").write_text("mine"),
    "a file of someone's in a subdirectory": lambda out: (out / "runs" / "notes.txt").write_text("mine"),
    "a subdirectory of someone's": lambda out: (out / "photos").mkdir(),
    "a file smarthand wrote, edited": lambda out: (out / "metrics.json").write_text('{"edited": true}'),
    "a link": lambda out: (out / "link").symlink_to("/"),
    "no marker": lambda out: (out / MARKER).unlink(),
    "a marker that is not smarthand's": lambda out: (out / MARKER).write_text("[]"),
    "only a marker that is not smarthand's": lambda out: [
        shutil.rmtree(out),
        out.mkdir(),
        (out / MARKER).write_text(""),
    ],
}


@pytest.mark.parametrize("case", list(FOREIGN))
def test_force_never_replaces_a_directory_holding_what_smarthand_did_not_write(tmp_path, case):
    out = tmp_path / "res"
    _smarthand_output(out, {"metrics.json": "{}", "runs/a.csv": "t\n0\n"})
    FOREIGN[case](out)
    before = _tree(out)
    match = r"output directory '.*res' was not written by smarthand alone: it(?: holds '.*', which smarthand did"
    match += r" not write|s \.smarthand-output\.json is not smarthand's); --force replaces only smarthand's own outputs"
    with pytest.raises(OutputRefusedError, match=match):
        refuse_existing([out], force=True)
    with pytest.raises(OutputRefusedError, match=match):
        with atomic_directory(out, force=True):
            pytest.fail("the block ran: work was done before the refusal")
    assert _tree(out) == before and _names(tmp_path) == ["res"]


def test_force_replaces_regular_files_and_empty_directories(tmp_path):
    f, d = tmp_path / "a.csv", tmp_path / "d"
    f.write_text("old")
    d.mkdir()
    refuse_existing([f, d], force=True)
    atomic_files({f: "new", d: b"bytes"}, force=True)
    assert f.read_text() == "new" and d.read_bytes() == b"bytes" and _names(tmp_path) == ["a.csv", "d"]


# --- outputs that appear while the command runs ----------------------------------------------------------


@pytest.mark.parametrize("force", [False, True], ids=["", "--force"])
def test_a_directory_that_appears_meanwhile_is_kept_and_so_are_the_results(tmp_path, route, force):
    out = tmp_path / "race"
    with pytest.raises(OutputConflictError) as err:
        with atomic_directory(out, force=force) as tmp:
            (tmp / "result.csv").write_text("t\n0\n")
            out.mkdir()  # made by someone else, mid-run
            (out / "precious.txt").write_text("x")
    message = str(err.value)
    why = "holds 'precious.txt', which smarthand did not write" if force else "appeared while this command ran"
    assert message.startswith("output ") and why in message and message.endswith(f"results are in {str(out) + '.1'!r}")
    assert "nothing was replaced" in message and err.value.kept == (tmp_path / "race.1",)
    assert _tree(out) == {"precious.txt": b"x"}
    assert _names(tmp_path / "race.1") == [MARKER, "result.csv"]
    assert _names(tmp_path) == ["race", "race.1"]  # no temporary left


def test_of_two_runs_on_one_output_the_first_to_finish_wins_and_the_other_is_kept(tmp_path, route):
    out = tmp_path / "same"
    with pytest.raises(OutputConflictError, match=r"output '.*same' appeared while this command ran; nothing was"):
        with atomic_directory(out) as first:
            (first / "who").write_text("first")
            with atomic_directory(out) as second:
                (second / "who").write_text("second")
    assert (out / "who").read_text() == "second" and (tmp_path / "same.1" / "who").read_text() == "first"
    # a third run finds the next free name
    out.rename(tmp_path / "moved")
    with pytest.raises(OutputConflictError, match=r"this run's results are in '.*same\.2'"):
        with atomic_directory(out) as third:
            (third / "who").write_text("third")
            out.mkdir()
    assert _names(tmp_path) == ["moved", "same", "same.1", "same.2"]


def test_a_conflict_inside_the_block_discards_the_outer_temporary(tmp_path):
    # the error of an inner writer is the block's error: the outer temporary goes, as for any other
    (tmp_path / "inner").mkdir()
    with pytest.raises(OutputExistsError):
        with atomic_directory(tmp_path / "outer"):
            atomic_file(tmp_path / "inner", "x")
    with pytest.raises(OutputConflictError):
        with atomic_directory(tmp_path / "outer"):
            with atomic_directory(tmp_path / "other"):
                (tmp_path / "other").mkdir()
    assert _names(tmp_path) == ["inner", "other", "other.1"]


def test_a_file_that_appears_meanwhile_is_kept(tmp_path, route, monkeypatch):
    out = tmp_path / "x.csv"
    original = atomic._commit

    def commit(moves, *, force):
        out.write_text("precious")  # between the writing and the rename
        return original(moves, force=force)

    monkeypatch.setattr(atomic, "_commit", commit)
    with pytest.raises(OutputConflictError, match=r"output '.*x\.csv' appeared .*results are in '.*x\.1\.csv'$"):
        atomic_file(out, "new")
    assert out.read_text() == "precious" and (tmp_path / "x.1.csv").read_text() == "new"
    assert _names(tmp_path) == ["x.1.csv", "x.csv"]


def test_finished_results_are_kept_rather_than_refused(tmp_path):
    # `keep`: the command refused its outputs before its work, so one in the way at the end appeared meanwhile
    out = tmp_path / "bench.json"
    out.write_text("someone's")
    with pytest.raises(OutputExistsError, match=r"output file '.*bench\.json' already exists; pass --force"):
        atomic_file(out, "results")
    with pytest.raises(OutputConflictError, match=r"appeared while this command ran; .* in '.*bench\.1\.json'$"):
        atomic_file(out, "results", keep=True)
    assert out.read_text() == "someone's" and (tmp_path / "bench.1.json").read_text() == "results"
    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(OutputConflictError, match=r"output '.*pipe' is a named pipe .* in '.*pipe\.1'$"):
        atomic_file(tmp_path / "pipe", "results", force=True, keep=True)


# --- a pair is written whole or not at all --------------------------------------------------------------


@pytest.mark.parametrize("force", [False, True], ids=["new pair", "over an earlier pair, --force"])
def test_a_pair_whose_record_becomes_a_directory_is_written_whole_elsewhere(tmp_path, route, monkeypatch, force):
    csv, record = tmp_path / "side.csv", tmp_path / "side.csv.json"
    if force:
        csv.write_text("old csv")
        record.write_text("old record")
    original = atomic._commit

    def commit(moves, *, force):
        with contextlib.suppress(FileNotFoundError):
            record.unlink()
        record.mkdir()  # someone's directory where the record goes, mid-run
        (record / "precious.txt").write_text("x")
        return original(moves, force=force)

    monkeypatch.setattr(atomic, "_commit", commit)
    with pytest.raises(OutputConflictError, match=r"results are in '.*side\.1\.csv' and '.*side\.1\.csv\.json'"):
        atomic_files({csv: "new csv", record: "new record"}, force=force)
    assert (tmp_path / "side.1.csv").read_text() == "new csv"
    assert (tmp_path / "side.1.csv.json").read_text() == "new record"
    assert _tree(record) == {"precious.txt": b"x"}
    if force:
        assert csv.read_text() == "old csv"  # put back: the new CSV never stands without its record
    else:
        assert not csv.exists()
    assert _names(tmp_path) == sorted(["side.1.csv", "side.1.csv.json", "side.csv.json"] + (["side.csv"] * force))


def test_a_pair_with_a_record_that_may_not_be_replaced_is_refused_before_writing(tmp_path):
    csv, record = tmp_path / "side.csv", tmp_path / "side.csv.json"
    record.mkdir()
    (record / "precious.txt").write_text("x")
    with pytest.raises(OutputRefusedError, match=r"output directory '.*side\.csv\.json' was not written by smarthand"):
        atomic_files({csv: "new csv", record: "new record"}, force=True)
    assert _names(tmp_path) == ["side.csv.json"]


# --- temporary names of processes that ended -------------------------------------------------------------


def test_partials_of_ended_processes_are_removed_and_no_others(tmp_path):
    host, dead, alive = atomic._host(), _dead_pid(), os.getpid()
    stale = [f".res.partial-{host}-{dead}-abcdefgh", f".res.csv.partial-{host}-{dead}-abcdefgh"]
    kept = [
        f".res.partial-{host}-{alive}-abcdefgh",  # a live process's (this one)
        f".res.partial-{'0' * 8 if host != '0' * 8 else '1' * 8}-{dead}-abcdefgh",  # another machine's
        f".other.partial-{host}-{dead}-abcdefgh",  # beside another output
        f".res.partial-{host}-{dead}-abc",  # not a name smarthand makes
        ".res.partial-abcdefgh",  # the names of earlier versions: no process id, left alone
        "res.1",
    ]
    (tmp_path / stale[0]).mkdir()
    (tmp_path / stale[0] / "half.csv").write_text("")
    (tmp_path / stale[1]).write_text("")
    for name in kept:
        (tmp_path / name).mkdir()
    with atomic_directory(tmp_path / "res") as tmp:
        (tmp / "a").write_text("a")
    assert _names(tmp_path) == sorted([*kept, stale[1], "res"])  # the file partial is another output's
    atomic_file(tmp_path / "res.csv", "x")
    assert _names(tmp_path) == sorted([*kept, "res", "res.csv"])
    assert remove_stale_partials(tmp_path / "res") == []


def test_temporary_names_carry_the_machine_and_the_process(tmp_path):
    with atomic_directory(tmp_path / "res") as tmp:
        assert tmp.name.startswith(f".res.partial-{atomic._host()}-{os.getpid()}-")
        assert remove_stale_partials(tmp_path / "res") == [] and tmp.is_dir()  # its own: alive


def test_kept_names_keep_a_file_and_its_record_a_pair():
    assert kept_name(Path("d/run.csv"), 1) == Path("d/run.1.csv")
    assert kept_name(Path("run.csv.json"), 1) == Path("run.1.csv.json")
    assert kept_name(Path("res"), 2) == Path("res.2")
    assert kept_name(Path(".hidden"), 1) == Path(".hidden.1")
