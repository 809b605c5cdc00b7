"""Tests of the ``.npz`` file format of ANFIS models.

Oracles: bit-for-bit round trips through files and file objects; archives
corrupted field by field, each refused with a one-line message naming the file.
"""

from __future__ import annotations

import io
import json

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.learning import FORMAT_VERSION, ANFISRegressor
from smarthand.learning.anfis_format import REGRESSOR_FORMAT, read_archive, write_archive


def test_save_load_round_trips_bit_for_bit(fitted, tmp_path):
    model, X, _ = fitted
    path = tmp_path / "model.anfis"
    model.save(path)
    assert path.exists()  # written where asked, no suffix added
    loaded = ANFISRegressor.load(path)
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
    assert loaded.get_params() == model.get_params() and loaded.best_epoch_ == model.best_epoch_
    for name in ("coef_", "rules_", "train_error_", "check_error_", "step_size_", "x_offset_", "x_scale_"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(model, name))
    buffer = io.BytesIO()
    model.save(buffer)
    buffer.seek(0)
    np.testing.assert_array_equal(ANFISRegressor.load(buffer).predict(X), model.predict(X))


def _rewrite(src, dst, **changes):
    """Copy the archive `src` to `dst`, replacing fields (None drops one)."""
    with np.load(src) as data:
        fields = {k: data[k] for k in data.files}
    for k, v in changes.items():
        if v is None:
            fields.pop(k)
        else:
            fields[k] = v
    with open(dst, "wb") as fh:
        np.savez(fh, **fields)


def _metadata(src, **changes):
    with np.load(src) as data:
        meta = json.loads(str(data["metadata"]))
    for k, v in changes.items():
        if v is None:
            meta.pop(k)
        else:
            meta[k] = v
    return np.array(json.dumps(meta))


@pytest.fixture
def saved(fitted, tmp_path):
    path = tmp_path / "good.npz"
    fitted[0].save(path)
    return path


def test_bad_files_raise_a_clear_error(saved, tmp_path):
    bad = tmp_path / "bad.npz"
    data = saved.read_bytes()
    cases = []

    def case(match, write):
        write()
        with pytest.raises(SmarthandError, match=match) as info:
            ANFISRegressor.load(bad)
        assert "\n" not in str(info.value)
        cases.append(match)

    case(r"is not a readable smarthand-anfis file \(BadZipFile", lambda: bad.write_bytes(data[: len(data) // 2]))
    case(r"is not a readable smarthand-anfis file", lambda: bad.write_bytes(b"this is not an archive"))
    case(r"not an \.npz archive", lambda: np.save(open(bad, "wb"), np.zeros(3)))
    case(r"is not a readable .*allow_pickle", lambda: _rewrite(saved, bad, coef=np.array([{"a": 1}], dtype=object)))
    case(r"lacks the 'format', 'version' or 'metadata' field", lambda: _rewrite(saved, bad, version=None))
    case(r"holds format 'other', expected 'smarthand-anfis'", lambda: _rewrite(saved, bad, format=np.array("other")))
    case(r"format version 2; this smarthand reads version 1", lambda: _rewrite(saved, bad, version=np.array(2)))
    case(r"is corrupt: unreadable version or metadata", lambda: _rewrite(saved, bad, metadata=np.array("{oops")))
    case(r"is corrupt: its metadata is not a JSON object", lambda: _rewrite(saved, bad, metadata=np.array("[1]")))
    case(
        r"is corrupt: missing or invalid entry 'params'",
        lambda: _rewrite(saved, bad, metadata=_metadata(saved, params=None)),
    )
    case(r"is corrupt: missing or invalid entry 'coef'", lambda: _rewrite(saved, bad, coef=None))
    case(
        r"is corrupt: invalid membership description mf='tri'",
        lambda: _rewrite(saved, bad, metadata=_metadata(saved, mf="tri")),
    )
    case(
        r"is corrupt: `coef` has shape \(5, 3\), expected \(6, 3\)", lambda: _rewrite(saved, bad, coef=np.zeros((5, 3)))
    )
    case(
        r"is corrupt: best epoch 9 outside 0\.\.4",
        lambda: _rewrite(saved, bad, metadata=_metadata(saved, best_epoch=9)),
    )
    assert len(cases) == 14
    with pytest.raises(SmarthandError, match=r"`path` '.*missing\.npz' is not a file"):
        ANFISRegressor.load(tmp_path / "missing.npz")


# --- the container ---------------------------------------------------------------------------------


def test_an_archive_holds_format_version_metadata_and_arrays(tmp_path):
    path = tmp_path / "any.npz"
    write_archive(path, "my-format", {"k": [1, 2.5], "name": "x"}, {"a": np.arange(3.0), "b": np.eye(2)})
    meta, data, where = read_archive(path, "my-format")
    assert meta == {"k": [1, 2.5], "name": "x"} and where == f"`path` {str(path)!r}"
    assert str(data["format"]) == "my-format" and int(data["version"]) == FORMAT_VERSION == 1
    np.testing.assert_array_equal(data["a"], np.arange(3.0))
    np.testing.assert_array_equal(data["b"], np.eye(2))
    with pytest.raises(SmarthandError, match=r"holds format 'my-format', expected 'other-format'"):
        read_archive(path, "other-format")


def test_a_regressor_archive_is_the_documented_record(saved, fitted):
    model = fitted[0]
    meta, data, _ = read_archive(saved, REGRESSOR_FORMAT)
    assert meta == {
        "params": {**model.get_params(), "n_mfs": [3, 2]},  # JSON: the tuple is a list
        "mf": "gbell",
        "n_mfs": [3, 2],
        "n_features_in": 2,
        "best_epoch": int(model.best_epoch_),
        "n_iter": 5,
    }
    arrays = ("premises", "coef", "x_offset", "x_scale", "train_error", "check_error", "step_size")
    assert sorted(data) == sorted(("format", "version", "metadata", *arrays))
    assert all(data[k].dtype == np.float64 for k in arrays)
    np.testing.assert_array_equal(data["premises"], np.concatenate(model.premises_))


def test_a_file_object_is_named_in_messages():
    with pytest.raises(SmarthandError, match=r"^`path` '<file object>' is not a readable smarthand-anfis file"):
        ANFISRegressor.load(io.BytesIO(b"junk"))
