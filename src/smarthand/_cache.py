r"""The on-disk cache of generated, compiled modules: where it is, how modules are named, written and loaded.

Directory: ``$SMARTHAND_CACHE_DIR``, else ``$XDG_CACHE_HOME/smarthand``, else
``~/.cache/smarthand``; if it cannot be written, a per-user temporary
directory is used instead, with a `CacheWarning` (the cache never makes a
computation fail). `cached_module` writes a generated module named
``<prefix>_<key>.py`` there, where ``key`` hashes everything that determines
its text, and imports it; Numba then keeps the machine code of its
``njit(cache=True)`` functions in the ``__pycache__`` beside it (or under
``NUMBA_CACHE_DIR``). Every compiled artefact of smarthand goes through here,
so one directory holds them all. Each module records the SHA-256 of its body,
checked on load: a damaged file is regenerated. `clear_cache` removes everything.

A foundation module: it imports no stage of the package.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import sys
import tempfile
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from smarthand._validation import SmarthandError

__all__ = [
    "CACHE_PREFIX",
    "CacheWarning",
    "CachedModule",
    "cache_dir",
    "cache_key",
    "cached_module",
    "clear_cache",
    "on_clear",
    "source_module",
]

#: File-name prefix of everything smarthand writes into the cache directory.
CACHE_PREFIX = "smarthand_"

_BODY_MARKER = "# --- generated body ---\n"
_lock = threading.Lock()
_fallback_dir: Path | None = None
_CLEAR_HOOKS: list[Callable[[], None]] = []


class CacheWarning(UserWarning):
    """The on-disk cache could not be used as configured; a fallback was taken."""


def on_clear(hook: Callable[[], None]) -> Callable[[], None]:
    """Register ``hook()`` to run after `clear_cache` (e.g. to drop in-memory handles of removed modules)."""
    _CLEAR_HOOKS.append(hook)
    return hook


def _default_cache_dir() -> Path:
    env = os.environ.get("SMARTHAND_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "smarthand"


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=directory, prefix=".probe-"):
            pass
    except OSError:
        return False
    return True


def _temporary_cache_dir() -> Path:
    global _fallback_dir
    if _fallback_dir is None or not _writable(_fallback_dir):
        uid = os.getuid() if hasattr(os, "getuid") else "user"
        candidate = Path(tempfile.gettempdir()) / f"smarthand-cache-{uid}"
        try:
            candidate.mkdir(mode=0o700, exist_ok=True)
            owned = not hasattr(os, "getuid") or candidate.stat().st_uid == os.getuid()
        except OSError:
            owned = False
        _fallback_dir = candidate if owned and _writable(candidate) else Path(tempfile.mkdtemp(prefix="smarthand-"))
    return _fallback_dir


def cache_dir(*, create: bool = True) -> Path:
    """The directory of the on-disk cache (see the module docstring for how it is chosen).

    Parameters
    ----------
    create : bool
        Create it, and fall back to a per-user temporary directory with a
        `CacheWarning` if it cannot be written. With ``False``, return the
        configured path as is.
    """
    directory = _default_cache_dir()
    if not create or _writable(directory):
        return directory
    fallback = _temporary_cache_dir()
    warnings.warn(
        f"smarthand cache directory {str(directory)!r} is not writable; using {str(fallback)!r} instead "
        "(set SMARTHAND_CACHE_DIR to choose another)",
        CacheWarning,
        stacklevel=2,
    )
    return fallback


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def cache_key(parts: dict[str, object]) -> str:
    """A 20-hex-digit key hashing `parts`, independent of the order of its keys.

    Parameters
    ----------
    parts : dict of str to object
        Everything that determines the cached artefact. Serialised as JSON with sorted keys; values that JSON
        cannot hold are written with ``str``.

    Returns
    -------
    key : str
        The first 20 hex digits of the SHA-256 of that JSON text.
    """
    return _sha256(json.dumps(parts, sort_keys=True, default=str))[:20]


def _atomic_write(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _wrap(body: str, key: str, parts: dict[str, object]) -> str:
    header = (
        "# Generated by smarthand; do not edit. Delete with smarthand.dynamics.clear_cache().\n"
        f"# key {key}: {json.dumps(parts, sort_keys=True, default=str)}\n"
        f"# body sha256 {_sha256(body)}\n"
    )
    return header + _BODY_MARKER + body


def _intact(path: Path) -> bool:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    head, sep, body = text.partition(_BODY_MARKER)
    return bool(sep) and f"# body sha256 {_sha256(body)}\n" in head


def _import_file(name: str, path: Path) -> ModuleType:
    if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(path):
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


@dataclass(frozen=True)
class CachedModule:
    """A generated module imported from the cache.

    Attributes
    ----------
    module : module
    path : Path
        Its file.
    key : str
        The hash in its name.
    from_cache : bool
        Whether the file was already there (nothing was generated).
    """

    module: ModuleType
    path: Path
    key: str
    from_cache: bool


def cached_module(prefix: str, parts: dict[str, object], make_body: Callable[[], str]) -> CachedModule:
    """Import the module ``<prefix>_<cache_key(parts)>`` from the cache, generating it first if absent.

    Parameters
    ----------
    prefix : str
        Module-name prefix, a Python identifier, e.g. ``"smarthand_dyn_n3"``.
    parts : dict
        Everything the body depends on (hashed into the name).
    make_body : callable
        ``make_body() -> str``, the module text; called only on a cache miss.
    """
    if not prefix.isidentifier() or not prefix.startswith(CACHE_PREFIX):
        raise SmarthandError(f"`prefix` must be an identifier starting with {CACHE_PREFIX!r}, got {prefix!r}")
    key = cache_key(parts)
    name = f"{prefix}_{key}"
    with _lock:
        directory = cache_dir()
        path = directory / f"{name}.py"
        hit = path.exists() and _intact(path)
        if not hit:
            try:
                _atomic_write(path, _wrap(make_body(), key, parts))
            except OSError as exc:
                fallback = _temporary_cache_dir()
                warnings.warn(
                    f"cannot write {str(path)!r} ({exc.strerror}); using {str(fallback)!r}", CacheWarning, stacklevel=2
                )
                path = fallback / f"{name}.py"
                _atomic_write(path, _wrap(make_body(), key, parts))
        return CachedModule(module=_import_file(name, path), path=path, key=key, from_cache=hit)


def source_module(name: str, body: str, **parts: object) -> ModuleType:
    """The module of Python source `body` (e.g. Numba kernels) from the cache, named by a hash of its text.

    Parameters
    ----------
    name : str
        What follows `CACHE_PREFIX` in the module's name, an identifier (e.g. ``"riccati"``).
    body : str
        The module's text; it is written on the first call in a fresh cache only.
    **parts
        Anything else the compiled code depends on, hashed into the name with the text's SHA-256 and the
        Numba version (e.g. the number of joints).
    """
    import numba

    key = {"sha256": _sha256(body), "numba": numba.__version__, **parts}
    return cached_module(f"{CACHE_PREFIX}{name}", key, lambda: body).module


def _machine_code_dirs(directory: Path) -> list[Path]:
    """Where Numba keeps the machine code of modules in `directory`: next to them, or under NUMBA_CACHE_DIR."""
    dirs = [directory / "__pycache__"]
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    if numba_dir:
        dirs += [Path(root) for root, _, _ in os.walk(Path(numba_dir).expanduser())]
    return [d for d in dirs if d.is_dir()]


def clear_cache(*, directory: str | Path | None = None) -> int:
    """Delete every smarthand module and its Numba machine code from the cache.

    Parameters
    ----------
    directory : path, optional
        Default: `cache_dir` (without creating it). Machine code is removed
        from its ``__pycache__`` and, when ``NUMBA_CACHE_DIR`` is set, from there.

    Returns
    -------
    int
        Number of files removed.
    """
    directory = cache_dir(create=False) if directory is None else Path(directory)
    removed = 0
    if directory.is_dir():
        for entry in directory.iterdir():
            if entry.name.startswith(CACHE_PREFIX) and entry.is_file():
                entry.unlink(missing_ok=True)
                removed += 1
    for sub in _machine_code_dirs(directory):
        for entry in sub.iterdir():
            if entry.name.startswith(CACHE_PREFIX) and entry.is_file():
                entry.unlink(missing_ok=True)
                removed += 1
    pycache = directory / "__pycache__"
    if pycache.is_dir() and not any(pycache.iterdir()):
        shutil.rmtree(pycache, ignore_errors=True)
    for hook in _CLEAR_HOOKS:
        hook()
    return removed
