"""Outputs that never destroy data: built under a temporary name, committed by one rename that replaces nothing.

Every file and directory the command line writes is built under a hidden name beside its target,
``.NAME.partial-HOST-PID-XXXXXXXX`` (HOST: a hash of the machine's name, PID: the writing process), and
committed by renames held against Ctrl-C, SIGTERM and SIGHUP (`uninterrupted`):

- Without ``--force`` the commit replaces nothing (`rename_noreplace`: ``renameat2(RENAME_NOREPLACE)`` on
  Linux; elsewhere a hard link for a file, and for a directory a plain rename, which never replaces a file or
  a non-empty directory). An output that appeared while the command ran is left as it was, the results are
  kept under the next free name ``NAME.1``, ``NAME.2``, ... (a file's before its first suffix: ``run.1.csv``),
  and `OutputConflictError` says where.
- ``--force`` replaces only what smarthand wrote (`refuse_existing`, before any work, and again at the
  commit): a regular file, an empty directory, or a directory holding smarthand's marker `MARKER` (written
  into every output directory, with the list of its files) and nothing else; never a symbolic link, a device,
  a pipe or a socket, never the current or the home directory or one of their parents, never a mount point.
  The earlier output is moved aside first and put back if the new one cannot take its place.
- Several files written together (a CSV and its ``.json`` record) appear together or not at all.
- A temporary name left by a process that no longer runs (SIGKILL, a crash) is removed by the next command
  that writes beside it (`remove_stale_partials`).
"""

from __future__ import annotations

import contextlib
import errno
import functools
import hashlib
import json
import os
import re
import secrets
import shutil
import socket
import stat
import sys
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import smarthand
from smarthand._validation import SmarthandError
from smarthand.cli.signals import uninterrupted

__all__ = [
    "MARKER",
    "OutputConflictError",
    "OutputExistsError",
    "OutputRefusedError",
    "atomic_directory",
    "atomic_file",
    "atomic_files",
    "kept_name",
    "refuse_existing",
    "remove_stale_partials",
    "rename_noreplace",
]

#: The file smarthand writes into every output directory: what it wrote there (paths and sizes), so that
#: ``--force`` can tell an earlier output from a directory holding someone's files.
MARKER = ".smarthand-output.json"
_MARKER_FORMAT = "smarthand-output"
_MARKER_MAX_BYTES = 64 * 2**20
#: How many ``NAME.N`` are tried for the results of a run whose output appeared meanwhile.
_MAX_KEPT = 1000


class OutputExistsError(SmarthandError):
    """The output path exists and ``--force`` was not given."""


class OutputRefusedError(SmarthandError):
    """The output path is something smarthand never replaces, even with ``--force``."""


class OutputConflictError(SmarthandError):
    """An output appeared (or changed) while the command ran: nothing was replaced, the results were kept.

    Parameters
    ----------
    message : str
    kept : sequence of Path
        Where the results are.
    """

    #: The command line's exit code: not a usage mistake, the run itself is complete.
    exit_code = 1

    def __init__(self, message: str, kept: Sequence[Path]) -> None:
        super().__init__(message)
        self.kept = tuple(kept)


# --- renaming without replacing ---------------------------------------------------------------------------

_AT_FDCWD = -100
_RENAME_NOREPLACE = 1


@functools.cache
def _renameat2():
    """Linux's ``renameat2`` from the C library (glibc >= 2.28), or None."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    try:
        func = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    func.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    func.restype = ctypes.c_int
    return func


def rename_noreplace(src: Path, dst: Path) -> None:
    """Rename `src` to `dst` in one step, refusing if `dst` exists: it is never replaced.

    Linux: ``renameat2(RENAME_NOREPLACE)``, atomic. Where the system or the file system lacks it: a hard link
    and an unlink for a file (atomic too); for a directory a check and a rename, which never replaces a file
    or a non-empty directory (only an empty directory made in that instant could be).

    Parameters
    ----------
    src, dst : Path
        On the same file system.

    Raises
    ------
    FileExistsError
        If `dst` exists (a dangling symbolic link included).
    """
    func = _renameat2()
    if func is not None:
        import ctypes

        if func(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), _RENAME_NOREPLACE) == 0:
            return
        err = ctypes.get_errno()
        if err not in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):  # else: not supported here
            raise OSError(err, os.strerror(err), str(src), None, str(dst))
    if os.path.isdir(src) and not os.path.islink(src):
        if os.path.lexists(dst):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst))
        try:
            os.rename(src, dst)
        except OSError as exc:
            if exc.errno in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
                raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst)) from None
            raise
        return
    try:
        os.link(src, dst)  # src is smarthand's own temporary file, never a link
    except FileExistsError:
        raise
    except OSError:  # no hard links on this file system: check, then rename
        if os.path.lexists(dst):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst)) from None
        os.rename(src, dst)
        return
    os.unlink(src)


# --- temporary names and what a dead process left ---------------------------------------------------------


@functools.cache
def _host() -> str:
    return hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]


def _partial_prefix(name: str) -> str:
    return f".{name}.partial-{_host()}-{os.getpid()}-"


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    if os.name != "posix":  # no harmless test (os.kill would end the process): assume it runs
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: it runs, as another user
        return True
    return True


def remove_stale_partials(path: Path) -> list[Path]:
    """Remove the temporary names beside `path` left by processes of this machine that no longer run.

    Parameters
    ----------
    path : Path
        An output; its siblings ``.NAME.partial-HOST-PID-XXXXXXXX`` whose HOST is this machine and whose PID
        is not a running process are removed (directories whole). Nothing else is touched.

    Returns
    -------
    list of Path
        What was removed.
    """
    pattern = re.compile(rf"\.{re.escape(path.name)}\.partial-([0-9a-f]{{8}})-(\d+)-[a-z0-9_]{{8}}")
    removed = []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for entry in entries:
        m = pattern.fullmatch(entry.name)
        if m is None or m[1] != _host() or _alive(int(m[2])):
            continue
        try:
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path)
            elif entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
            else:
                continue
        except OSError:
            continue
        removed.append(Path(entry.path))
    return removed


def kept_name(path: Path, n: int) -> Path:
    """The `n`-th name for results that could not take `path`'s place: ``run.csv`` -> ``run.1.csv``.

    The number goes before the first suffix, so that a file and its record stay a pair
    (``run.1.csv``, ``run.1.csv.json``); a directory ``res`` becomes ``res.1``.

    Parameters
    ----------
    path : Path
    n : int
    """
    name = path.name
    i = name.find(".", 1)
    return path.with_name(f"{name}.{n}" if i < 0 else f"{name[:i]}.{n}{name[i:]}")


def _discard(path: Path) -> None:
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)


# --- what --force may replace -----------------------------------------------------------------------------

_KINDS = (
    (stat.S_ISLNK, "symbolic link"),
    (stat.S_ISFIFO, "named pipe (FIFO)"),
    (stat.S_ISSOCK, "socket"),
    (stat.S_ISCHR, "character device"),
    (stat.S_ISBLK, "block device"),
)


def _lstat(path: Path) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None


def _special(path: Path, st: os.stat_result) -> str | None:
    """Why smarthand never replaces `path`, whatever the options; None for a file or an ordinary directory."""
    if stat.S_ISREG(st.st_mode):
        return None
    if not stat.S_ISDIR(st.st_mode):
        kind = next((k for test, k in _KINDS if test(st.st_mode)), "special file")
        return f"output {str(path)!r} is a {kind}; smarthand replaces only files and directories it wrote"
    real = Path(os.path.realpath(path))
    for what, place in (("current", os.getcwd), ("home", Path.home)):
        try:
            here = Path(os.path.realpath(place()))
        except (OSError, RuntimeError, KeyError):
            continue
        if real == here:
            return f"output directory {str(path)!r} is the {what} directory; smarthand never replaces it"
        if real in here.parents:
            return f"output directory {str(path)!r} holds the {what} directory; smarthand never replaces it"
    if os.path.ismount(path):
        return f"output directory {str(path)!r} is a mount point; smarthand never replaces it"
    return None


def _read_marker(directory: Path) -> dict | None:
    marker = directory / MARKER
    st = _lstat(marker)
    if st is None or not stat.S_ISREG(st.st_mode) or st.st_size > _MARKER_MAX_BYTES:
        return None
    try:
        record = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    ok = isinstance(record, dict) and record.get("format") == _MARKER_FORMAT
    ok = ok and isinstance(record.get("files"), dict) and isinstance(record.get("directories"), list)
    return record if ok else None


def _foreign(directory: Path) -> str | None:
    """What in `directory` smarthand did not write (by its marker's list), or None if nothing."""
    with os.scandir(directory) as it:
        if next(it, None) is None:
            return None  # empty: nothing to lose
    record = _read_marker(directory)
    files, dirs = (record["files"], set(record["directories"])) if record else ({}, set())
    stack = [""]
    while stack:
        rel = stack.pop()
        with os.scandir(directory / rel) as it:
            for entry in it:
                name = f"{rel}/{entry.name}" if rel else entry.name
                if name == MARKER:
                    continue
                if entry.is_dir(follow_symlinks=False) and name in dirs:
                    stack.append(name)
                elif not (entry.is_file(follow_symlinks=False) and files.get(name) == entry.stat().st_size):
                    return f"it holds {name!r}, which smarthand did not write"
    return None if record else f"its {MARKER} is not smarthand's"


def _refusal(path: Path, st: os.stat_result) -> str | None:
    """Why ``--force`` may not replace `path` (whose ``lstat`` is `st`), or None if it may."""
    why = _special(path, st)
    if why is None and stat.S_ISDIR(st.st_mode):
        foreign = _foreign(path)
        if foreign is not None:
            why = f"output directory {str(path)!r} was not written by smarthand alone: {foreign}"
    return why


def refuse_existing(paths: Sequence[Path], *, force: bool) -> None:
    """Refuse, before any work, an output that exists (unless `force`) or that ``--force`` may not replace.

    Parameters
    ----------
    paths : sequence of Path
        The outputs (files or directories).
    force : bool
        ``--force``: replacing what smarthand wrote is allowed (a regular file, an empty directory, or a
        directory holding only what its `MARKER` lists).

    Raises
    ------
    OutputRefusedError
        Naming the first of `paths` that smarthand never replaces (a link, a device, a pipe, a socket; the
        current or the home directory, one of their parents, a mount point), or, with `force`, a directory
        holding files smarthand did not write.
    OutputExistsError
        Naming the first of `paths` that exists, without `force`.
    """
    for path in map(Path, paths):
        st = _lstat(path)
        if st is None:
            continue
        why = _special(path, st)
        if why is not None:
            raise OutputRefusedError(f"{why}, even with --force: choose another --out")
        if not force:
            kind = "directory" if stat.S_ISDIR(st.st_mode) else "file"
            raise OutputExistsError(f"output {kind} {str(path)!r} already exists; pass --force to replace it")
        why = _refusal(path, st)
        if why is not None:
            raise OutputRefusedError(f"{why}; --force replaces only smarthand's own outputs: choose another --out")


# --- the commit ---------------------------------------------------------------------------------------------


class _Appeared(Exception):
    """A target that may not be replaced now (it appeared, or changed): the reason."""


def _changed(backup: Path, target: Path) -> str | None:
    """Why the earlier output `target`, now moved to `backup`, may not be removed after all, or None."""
    st = os.lstat(backup)
    if stat.S_ISDIR(st.st_mode):
        foreign = _foreign(backup)
        return None if foreign is None else f"output directory {str(target)!r} changed: {foreign}"
    return None if stat.S_ISREG(st.st_mode) else f"output {str(target)!r} is no longer a regular file"


def _move_aside(target: Path) -> Path:
    """Move the earlier output `target` to a hidden name (to be removed once the new one is in place)."""
    st = _lstat(target)
    why = None if st is None else _refusal(target, st)
    if why is not None:
        raise _Appeared(why)
    backup = target.with_name(f".{target.name}.old-{_host()}-{os.getpid()}-{secrets.token_hex(4)}")
    rename_noreplace(target, backup)
    why = _changed(backup, target)  # what was moved is what will be removed: it may have changed since the check
    if why is not None:
        with contextlib.suppress(OSError):
            rename_noreplace(backup, target)
        raise _Appeared(why)
    return backup


def _keep(tmps: list[Path], targets: list[Path]) -> list[Path]:
    """Move the finished `tmps` to the first free ``kept_name`` of their targets, all with the same number."""
    for n in range(1, _MAX_KEPT + 1):
        names = [kept_name(t, n) for t in targets]
        if any(os.path.lexists(p) for p in names):
            continue
        done: list[tuple[Path, Path]] = []
        try:
            for tmp, name in zip(tmps, names):
                rename_noreplace(tmp, name)
                done.append((tmp, name))
        except FileExistsError:
            for tmp, name in reversed(done):
                rename_noreplace(name, tmp)
            continue
        return names
    return tmps


def _commit(moves: list[tuple[Path, Path]], *, force: bool) -> None:
    """Rename each temporary onto its target, all or none; a target that may not be replaced keeps them."""
    placed: list[tuple[Path, Path]] = []
    backups: list[tuple[Path, Path]] = []
    try:
        for tmp, target in moves:
            if os.path.lexists(target):
                if not force:
                    raise _Appeared(f"output {str(target)!r} appeared while this command ran")
                backups.append((target, _move_aside(target)))
            try:
                rename_noreplace(tmp, target)
            except FileExistsError:
                raise _Appeared(f"output {str(target)!r} appeared while this command ran") from None
            placed.append((tmp, target))
    except _Appeared as exc:
        for tmp, target in reversed(placed):
            rename_noreplace(target, tmp)
        lost = []
        for target, backup in reversed(backups):
            try:
                rename_noreplace(backup, target)
            except FileExistsError:
                lost.append(f"; the earlier {str(target)!r} is at {str(backup)!r}")
        kept = _keep([tmp for tmp, _ in moves], [target for _, target in moves])
        where = " and ".join(repr(str(p)) for p in kept)
        raise OutputConflictError(
            f"{exc}; nothing was replaced, this run's results are in {where}{''.join(lost)}", kept
        ) from None
    for _, backup in backups:
        _discard(backup)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_marker(directory: Path) -> None:
    files, dirs = {}, []
    for root, dirnames, filenames in os.walk(directory):
        rel = Path(root).relative_to(directory)
        dirs += [(rel / d).as_posix() for d in dirnames]
        files.update({(rel / f).as_posix(): os.lstat(Path(root) / f).st_size for f in filenames})
    record = {
        "format": _MARKER_FORMAT,
        "written_by": f"smarthand {smarthand.__version__}",
        "note": "what smarthand wrote here: --force replaces this directory only if nothing else is in it",
        "directories": sorted(dirs),
        "files": dict(sorted(files.items())),
    }
    (directory / MARKER).write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")


@contextlib.contextmanager
def atomic_directory(path: Path, *, force: bool = False) -> Iterator[Path]:
    """Yield a temporary directory beside `path`; when the block ends, it takes `path`'s place whole.

    On any exception (Ctrl-C, SIGTERM and SIGHUP included) the temporary directory is removed and `path` is
    left as it was. The commit replaces nothing unless `force` (and then only what smarthand wrote); if `path`
    appeared meanwhile, the results are kept under `kept_name` and `OutputConflictError` says where.

    Parameters
    ----------
    path : Path
        The output directory.
    force : bool
        Replace `path` if it exists and smarthand wrote it (else `OutputExistsError` or `OutputRefusedError`,
        before anything is written).
    """
    path = Path(path)
    refuse_existing([path], force=force)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_partials(path)
    tmp = Path(tempfile.mkdtemp(prefix=_partial_prefix(path.name), dir=path.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it private; results follow the umask
        _write_marker(tmp)
    except BaseException:
        with uninterrupted():
            _discard(tmp)
        raise
    try:
        with uninterrupted():
            _commit([(tmp, path)], force=force)
    except OutputConflictError:
        raise  # the results were kept under another name
    except BaseException:
        with uninterrupted():
            _discard(tmp)
        raise


def atomic_files(contents: Mapping[Path, str | bytes], *, force: bool = False, keep: bool = False) -> None:
    """Write several files through temporary names, then rename them all at once: all appear, or none.

    Parameters
    ----------
    contents : mapping of Path to str or bytes
        Each file's text (written as UTF-8, as is) or bytes.
    force : bool
        Replace existing regular files (else `OutputExistsError`, before anything is written); if a file
        appeared meanwhile, or is no longer one smarthand may replace, nothing is replaced, the files are kept
        under `kept_name` and `OutputConflictError` says where.
    keep : bool
        The contents are a finished command's results, its outputs refused (`refuse_existing`) before its
        work: a file that is in the way now appeared meanwhile, and the files are kept under `kept_name`
        (`OutputConflictError`) rather than refused unwritten.
    """
    paths = [Path(p) for p in contents]
    if not keep:
        refuse_existing(paths, force=force)
    tmps: list[Path] = []
    try:
        for path, data in zip(paths, contents.values()):
            path.parent.mkdir(parents=True, exist_ok=True)
            remove_stale_partials(path)
            fd, tmp = tempfile.mkstemp(prefix=_partial_prefix(path.name), dir=path.parent)
            tmps.append(Path(tmp))
            if isinstance(data, bytes):
                with os.fdopen(fd, "wb") as fh:
                    fh.write(data)
            else:
                with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
                    fh.write(data)
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; results follow the umask
        with uninterrupted():
            _commit(list(zip(tmps, paths)), force=force)
    except OutputConflictError:
        raise
    except BaseException:
        with uninterrupted():
            for tmp in tmps:
                _discard(tmp)
        raise


def atomic_file(path: Path, data: str | bytes, *, force: bool = False, keep: bool = False) -> None:
    """Write `data` to `path` through a temporary file and a rename (see `atomic_files`).

    Parameters
    ----------
    path : Path
    data : str or bytes
    force : bool
        Replace `path` if it is a regular file (else `OutputExistsError`).
    keep : bool
        `data` is a finished command's result: if `path` is in the way, keep it under `kept_name`.
    """
    atomic_files({Path(path): data}, force=force, keep=keep)
