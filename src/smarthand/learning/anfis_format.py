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
import os
from collections.abc import Mapping
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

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
        If the file is missing, unreadable, not an ``.npz`` archive, holds
        objects that need pickle, lacks a field, is of another format or
        version, or its metadata are not a JSON object.
    """
    is_file_object = hasattr(path, "read")
    where = f"`path` {getattr(path, 'name', '<file object>') if is_file_object else os.fspath(path)!r}"
    if not is_file_object and not os.path.isfile(path):
        raise SmarthandError(f"{where} is not a file")
    try:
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
        If an entry is missing or of the wrong type or shape.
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
    model.premises_ = np.split(fields["premises"], np.cumsum(n_mfs)[:-1])
    model.coef_ = fields["coef"]
    model.x_offset_, model.x_scale_ = fields["x_offset"], fields["x_scale"]
    model.train_error_, model.check_error_ = fields["train_error"], fields["check_error"]
    model.step_size_ = fields["step_size"]
    model.n_features_in_, model.n_mfs_ = d, n_mfs
    model.best_epoch_, model.n_iter_ = best_epoch, n_iter
    return model
