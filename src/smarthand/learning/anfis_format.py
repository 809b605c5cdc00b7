r"""The ``.npz`` file format of ANFIS models.

An archive, written by `numpy.savez` and read with ``allow_pickle=False``,
holds the fields

* ``format``: what the archive holds, a string: ``"smarthand-anfis"``
  (`REGRESSOR_FORMAT`, one `~smarthand.learning.anfis.ANFISRegressor`), or
  the format of a model built on regressors (``"smarthand-anfis-ik"``, the
  networks of an inverse-kinematics solver);
* ``version``: the layout's version, `FORMAT_VERSION`;
* ``metadata``: a JSON object (hyper-parameters, and whatever else the format
  records);
* the float64 arrays of the fitted model, so that a loaded model predicts bit
  for bit what the saved one did.

A regressor's record (`regressor_record`) is the metadata object
``{"params", "mf", "n_mfs", "n_features_in", "best_epoch", "n_iter"}`` and the
arrays ``premises`` (the membership parameters of all inputs, stacked),
``coef``, ``x_offset``, ``x_scale``, ``train_error``, ``check_error`` and
``step_size``; their names may carry a prefix, so that one archive holds
several regressors (``model0.coef``, ``model1.coef``, ...).

Every error on reading is a one-line `~smarthand._validation.SmarthandError`
that names the file and says what is wrong with it.
"""

from __future__ import annotations

import json
import math
import os
import zipfile
from collections.abc import Mapping
from typing import Any, BinaryIO

import numpy as np
from numpy.lib import format as npy_format
from numpy.typing import NDArray

from smarthand import _limits
from smarthand._validation import SmarthandError

__all__ = [
    "FORMAT_VERSION",
    "REGRESSOR_FORMAT",
    "PathLike",
    "read_archive",
    "regressor_from_record",
    "regressor_record",
    "write_archive",
]

#: Version of the ``.npz`` layout written by this module.
FORMAT_VERSION = 1

#: The ``format`` field of an archive holding one regressor.
REGRESSOR_FORMAT = "smarthand-anfis"

#: Where an archive is written to or read from: a path, or a binary file object.
PathLike = str | os.PathLike | BinaryIO

_REGRESSOR_ARRAYS = ("premises", "coef", "x_offset", "x_scale", "train_error", "check_error", "step_size")


def write_archive(path: PathLike, fmt: str, metadata: dict[str, Any], arrays: dict[str, NDArray]) -> None:
    """Write an archive of format `fmt`.

    Parameters
    ----------
    path : str, path-like or binary file
        Written exactly there (no suffix is added).
    fmt : str
        The ``format`` field.
    metadata : dict
        JSON-serialisable; stored as the ``metadata`` field.
    arrays : dict of str to ndarray
        The model's arrays, by field name.
    """
    fields = {"format": np.array(fmt), "version": np.array(FORMAT_VERSION), "metadata": np.array(json.dumps(metadata))}
    if hasattr(path, "write"):
        np.savez(path, **fields, **arrays)
    else:
        with open(path, "wb") as fh:
            np.savez(fh, **fields, **arrays)


def read_archive(path: PathLike, fmt: str) -> tuple[dict[str, Any], dict[str, NDArray], str]:
    """Read an archive written by `write_archive` with format `fmt`.

    Parameters
    ----------
    path : str, path-like or binary file
    fmt : str
        The expected ``format`` field.

    Returns
    -------
    metadata : dict
        The decoded ``metadata`` field.
    arrays : dict of str to ndarray
        Every field of the archive, ``format``, ``version`` and ``metadata`` included.
    where : str
        How error messages name the file, e.g. ``"`path` 'model.npz'"``.

    Raises
    ------
    SmarthandError
        If the file is missing, unreadable, not an ``.npz`` archive, larger (or declaring arrays larger) than
        `smarthand._limits.MAX_MODEL_BYTES`, holds objects that need pickle, lacks a field, is of another format
        or version, or its metadata are not a JSON object.
    """
    is_file_object = hasattr(path, "read")
    where = f"`path` {getattr(path, 'name', '<file object>') if is_file_object else os.fspath(path)!r}"
    if not is_file_object and not os.path.isfile(path):
        raise SmarthandError(f"{where} is not a file")
    try:
        _check_sizes(path, where, fmt)
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise SmarthandError(f"{where} is not a {fmt} file: not an .npz archive")
        with archive:
            data = {k: archive[k] for k in archive.files}
    except SmarthandError:
        raise
    except Exception as exc:  # a corrupt archive fails in many ways (zip, zlib, npy header, pickle refusal)
        raise SmarthandError(f"{where} is not a readable {fmt} file ({type(exc).__name__}: {exc})") from None
    if "format" not in data or "version" not in data or "metadata" not in data:
        raise SmarthandError(f"{where} is not a {fmt} file: it lacks the 'format', 'version' or 'metadata' field")
    if data["format"].shape != () or str(data["format"]) != fmt:
        raise SmarthandError(f"{where} holds format {str(data['format'])!r}, expected {fmt!r}")
    try:
        version = int(data["version"])
        meta = json.loads(str(data["metadata"]))
    except (TypeError, ValueError) as exc:
        raise SmarthandError(f"{where} is corrupt: unreadable version or metadata ({exc})") from None
    if version != FORMAT_VERSION:
        raise SmarthandError(
            f"{where} has {fmt} format version {version}; this smarthand reads version {FORMAT_VERSION}"
        )
    if not isinstance(meta, dict):
        raise SmarthandError(f"{where} is corrupt: its metadata is not a JSON object")
    return meta, data, where


def _check_sizes(path: PathLike, where: str, fmt: str) -> None:
    """Refuse, before anything is decompressed or allocated, an archive larger than `_limits.MAX_MODEL_BYTES`.

    The file itself, the decompressed sizes its zip directory declares, and the array each member's header
    declares (which `numpy.load` allocates before reading) are each bounded; a member whose header declares
    more than the member holds is corrupt.
    """
    limit = _limits.MAX_MODEL_BYTES
    if not hasattr(path, "read") and os.path.getsize(path) > limit:
        raise SmarthandError(
            f"{where} must hold at most {limit} bytes (the limit MAX_MODEL_BYTES), got {os.path.getsize(path)}"
        )
    start = path.tell() if hasattr(path, "read") else 0
    try:
        if not zipfile.is_zipfile(path):
            if _starts_with(path, npy_format.MAGIC_PREFIX, start):  # refused unread: its header may declare anything
                raise SmarthandError(f"{where} is not a {fmt} file: not an .npz archive")
            return  # not an archive: numpy.load says what is wrong with it
        with zipfile.ZipFile(path) as archive:
            total = 0
            for info in archive.infolist():
                total += info.file_size
                if total > limit:
                    raise SmarthandError(
                        f"{where} must declare at most {limit} bytes of arrays (the limit MAX_MODEL_BYTES), "
                        f"got {total} or more"
                    )
                with archive.open(info) as member:
                    version = npy_format.read_magic(member)
                    read_header = npy_format.read_array_header_2_0 if version == (2, 0) else None
                    read_header = npy_format.read_array_header_1_0 if version == (1, 0) else read_header
                    if read_header is None:
                        raise SmarthandError(f"{where} is not a readable {fmt} file (.npy version {version})")
                    shape, _, dtype = read_header(member)
                declared = math.prod(shape) * dtype.itemsize
                if not dtype.hasobject and declared > info.file_size:
                    name = info.filename.removesuffix(".npy")
                    raise SmarthandError(
                        f"{where} is corrupt: `{name}` declares shape {shape} ({declared} bytes), more than the "
                        f"{info.file_size} bytes it holds"
                    )
    finally:
        if hasattr(path, "seek"):
            path.seek(start)


def _starts_with(path: PathLike, prefix: bytes, start: int) -> bool:
    if hasattr(path, "read"):
        path.seek(start)
        return path.read(len(prefix)) == prefix
    with open(path, "rb") as fh:
        return fh.read(len(prefix)) == prefix


def regressor_record(model: Any, *, mf: str, prefix: str = "") -> tuple[dict[str, Any], dict[str, NDArray]]:
    """The metadata and arrays recording a fitted regressor.

    Parameters
    ----------
    model : ANFISRegressor
        Fitted.
    mf : str
        Membership family of its fitted premises (which `set_params` may
        since have made differ from ``model.mf``).
    prefix : str
        Prepended to the array names.

    Returns
    -------
    metadata : dict
    arrays : dict of str to ndarray
        Float64 arrays, names prefixed.
    """
    meta = {
        "params": model.get_params(),
        "mf": mf,
        "n_mfs": list(model.n_mfs_),
        "n_features_in": model.n_features_in_,
        "best_epoch": int(model.best_epoch_),
        "n_iter": int(model.n_iter_),
    }
    arrays = {
        "premises": np.concatenate(model.premises_),
        "coef": model.coef_,
        "x_offset": model.x_offset_,
        "x_scale": model.x_scale_,
        "train_error": model.train_error_,
        "check_error": model.check_error_,
        "step_size": model.step_size_,
    }
    return meta, {prefix + k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()}


#: Parameters of a membership function that divide the input, so that they must not be 0.
_DIVISORS = ("a", "sigma")


def _check_parameters(fields: Mapping[str, NDArray], columns: tuple[str, ...], prefix: str, where: str) -> None:
    """Refuse a record whose prediction cannot be finite: non-finite parameters, a zero scale or width."""
    for k in ("premises", "coef", "x_offset", "x_scale"):
        arr = fields[k]
        if not np.all(np.isfinite(arr)):
            index = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            raise SmarthandError(f"{where} is corrupt: `{prefix}{k}` must be finite, got {arr[index]} at index {index}")
    bad = np.flatnonzero(fields["x_scale"] <= 0)
    if len(bad):
        raise SmarthandError(
            f"{where} is corrupt: `{prefix}x_scale` must be > 0 (inputs are divided by it), "
            f"got {fields['x_scale'][bad[0]]} at index {int(bad[0])}"
        )
    for j, name in enumerate(columns):
        bad = np.flatnonzero(fields["premises"][:, j] == 0) if name in _DIVISORS else []
        if len(bad):
            raise SmarthandError(
                f"{where} is corrupt: `{prefix}premises` column {j} ({name!r}, a width) must not be 0, "
                f"got 0 at index ({int(bad[0])}, {j})"
            )


def regressor_from_record(
    cls: type,
    metadata: dict[str, Any],
    arrays: Mapping[str, NDArray],
    *,
    membership_functions: Mapping[str, tuple[str, ...]],
    prefix: str = "",
    where: str,
) -> Any:
    """A regressor rebuilt from the record written by `regressor_record`.

    Parameters
    ----------
    cls : type
        The regressor class, called with the recorded hyper-parameters.
    metadata : dict
        The regressor's metadata object.
    arrays : mapping of str to ndarray
        The archive's arrays.
    membership_functions : mapping of str to tuple of str
        The membership families and their parameter names, which fix the
        width of ``premises``.
    prefix : str
        The prefix of the regressor's array names.
    where : str
        The file, as error messages name it (see `read_archive`).

    Returns
    -------
    model
        With every fitted attribute of the record set; ``rules_``, which
        follows from ``n_mfs_``, is left to the caller.

    Raises
    ------
    SmarthandError
        If an entry is missing or of the wrong type or shape, or a parameter is not finite (a zero input
        scale or membership width included).
    """
    try:
        params = dict(metadata["params"])
        if isinstance(params.get("n_mfs"), list):
            params["n_mfs"] = tuple(params["n_mfs"])
        model = cls(**params)
        kind, n_mfs, d = metadata["mf"], tuple(int(v) for v in metadata["n_mfs"]), int(metadata["n_features_in"])
        best_epoch, n_iter = int(metadata["best_epoch"]), int(metadata["n_iter"])
        fields = {k: arrays[prefix + k] for k in _REGRESSOR_ARRAYS}
    except (KeyError, TypeError, ValueError) as exc:
        raise SmarthandError(f"{where} is corrupt: missing or invalid entry {exc}") from None
    if kind not in membership_functions or len(n_mfs) != d or min(n_mfs, default=0) < 1:
        raise SmarthandError(f"{where} is corrupt: invalid membership description mf={kind!r}, n_mfs={n_mfs}")
    p, R = len(membership_functions[kind]), int(np.prod(n_mfs))
    expected = {
        "premises": (sum(n_mfs), p),
        "coef": (R, d + 1),
        "x_offset": (d,),
        "x_scale": (d,),
        "train_error": (n_iter,),
        "check_error": (n_iter,),
        "step_size": (n_iter,),
    }
    for k, shape in expected.items():
        if fields[k].shape != shape or fields[k].dtype != np.float64:
            raise SmarthandError(f"{where} is corrupt: `{k}` has shape {fields[k].shape}, expected {shape}")
    if not 0 <= best_epoch < max(n_iter, 1):
        raise SmarthandError(f"{where} is corrupt: best epoch {best_epoch} outside 0..{n_iter - 1}")
    _check_parameters(fields, membership_functions[kind], prefix, where)
    model.premises_ = np.split(fields["premises"], np.cumsum(n_mfs)[:-1])
    model.coef_ = fields["coef"]
    model.x_offset_, model.x_scale_ = fields["x_offset"], fields["x_scale"]
    model.train_error_, model.check_error_ = fields["train_error"], fields["check_error"]
    model.step_size_ = fields["step_size"]
    model.n_features_in_, model.n_mfs_ = d, n_mfs
    model.best_epoch_, model.n_iter_ = best_epoch, n_iter
    return model
