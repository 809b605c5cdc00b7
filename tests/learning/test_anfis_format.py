"""Tests of the ``.npz`` file format of ANFIS models.

Oracles: bit-for-bit round trips through files and file objects; archives
corrupted field by field, each refused with a one-line message naming the file.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from archives import metadata_with, rewrite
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
    case(
        r"is not a readable .*allow_pickle",
        lambda: rewrite(saved, bad, coef=np.array([{"a": 1}], dtype=object)),
    )
    case(r"lacks the 'format', 'version' or 'metadata' field", lambda: rewrite(saved, bad, version=None))
    case(
        r"holds format 'other', expected 'smarthand-anfis'",
        lambda: rewrite(saved, bad, format=np.array("other")),
    )
    case(r"format version 2; this smarthand reads version 1", lambda: rewrite(saved, bad, version=np.array(2)))
    case(r"is corrupt: unreadable version or metadata", lambda: rewrite(saved, bad, metadata=np.array("{oops")))
    case(r"is corrupt: its metadata is not a JSON object", lambda: rewrite(saved, bad, metadata=np.array("[1]")))
    case(
        r"is corrupt: missing or invalid entry 'params'",
        lambda: rewrite(saved, bad, metadata=metadata_with(saved, params=None)),
    )
    case(r"is corrupt: missing or invalid entry 'coef'", lambda: rewrite(saved, bad, coef=None))
    case(
        r"is corrupt: invalid membership description mf='tri'",
        lambda: rewrite(saved, bad, metadata=metadata_with(saved, mf="tri")),
    )
    case(
        r"is corrupt: `coef` has shape \(5, 3\), expected \(6, 3\)",
        lambda: rewrite(saved, bad, coef=np.zeros((5, 3))),
    )
    case(
        r"is corrupt: best epoch 9 outside 0\.\.4",
        lambda: rewrite(saved, bad, metadata=metadata_with(saved, best_epoch=9)),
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


# --- models that are not finite, and files too large: refused at load ------------------------------------------


def _with(field, change):
    def edit(arrays):
        arrays[field] = change(arrays[field].copy())

    return edit


def _set(index, value):
    def change(a):
        a[index] = value
        return a

    return change


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (_with("coef", _set((1, 2), np.nan)), r"`coef` must be finite, got nan at index \(1, 2\)$"),
        (_with("x_offset", _set(0, np.inf)), r"`x_offset` must be finite, got inf at index \(0,\)$"),
        (_with("x_scale", _set(1, 0.0)), r"`x_scale` must be > 0 \(inputs are divided by it\), got 0\.0 at index 1$"),
        (_with("x_scale", _set(0, -1.0)), r"`x_scale` must be > 0 .*got -1\.0 at index 0$"),
        (
            _with("premises", _set((2, 0), 0.0)),
            r"`premises` column 0 \('a', a width\) must not be 0, got 0 at index \(2, 0\)$",
        ),
        # finite, yet every grade of input 0 vanishes (centres at 1e308): the normalisation is 0/0, NaN out
        (
            _with("premises", _set((slice(0, 3), 2), 1e308)),
            r"`premises` give the network a non-finite output on its training range",
        ),
        (_with("coef", _set(slice(None), 1e308)), r"`coef` give the network a non-finite output on its training range"),
    ],
)
def test_a_model_that_cannot_predict_finite_values_is_refused_at_load(saved, tmp_path, edit, match):
    with np.load(saved) as data:
        arrays = {k: data[k] for k in data.files}
    edit(arrays)
    bad = tmp_path / "bad.npz"
    with open(bad, "wb") as fh:
        np.savez(fh, **arrays)
    with pytest.raises(SmarthandError, match=r"^`path` '.*bad\.npz' is corrupt: " + match.lstrip("^")):
        ANFISRegressor.load(bad)


def test_a_model_file_larger_than_the_limit_is_refused_unread(saved, tmp_path, monkeypatch):
    from smarthand import _limits

    monkeypatch.setattr(_limits, "MAX_MODEL_BYTES", saved.stat().st_size - 1)
    with pytest.raises(SmarthandError, match=r"must hold at most \d+ bytes \(the limit MAX_MODEL_BYTES\), got \d+$"):
        ANFISRegressor.load(saved)


def test_a_compressed_archive_declaring_too_much_is_refused_before_decompressing(saved, tmp_path):
    # 80 MB of zeros compress to 80 kB: the zip directory's declared sizes are checked, nothing is inflated
    with np.load(saved) as data:
        arrays = {k: data[k] for k in data.files}
    bomb = tmp_path / "bomb.npz"
    np.savez_compressed(bomb, **arrays, padding=np.zeros(10_000_000))
    assert bomb.stat().st_size < 200_000
    with pytest.raises(
        SmarthandError, match=r"must declare at most 67108864 bytes of arrays \(the limit MAX_MODEL_BYTES\)"
    ):
        ANFISRegressor.load(bomb)


def test_an_array_header_declaring_more_than_its_member_holds_is_refused(saved, tmp_path):
    # numpy.load allocates what a member's header declares before reading it: a 10**12-entry header is corrupt
    import zipfile

    bad = tmp_path / "header.npz"
    with zipfile.ZipFile(saved) as src, zipfile.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "coef.npy":
                header = data[: data.index(b"}") + 1]
                shape = header[header.index(b"(") : header.index(b")") + 1]
                data = data.replace(shape, b"(1000000000000,)".ljust(len(shape)), 1)
            dst.writestr(info, data)
    with pytest.raises(
        SmarthandError, match=r"is corrupt: `coef` declares shape \(1000000000000,\) \(8000000000000 bytes\)"
    ):
        ANFISRegressor.load(bad)


def test_a_npy_file_is_refused_without_reading_its_array(tmp_path):
    path = tmp_path / "array.npy"
    np.save(path, np.zeros(3))
    with pytest.raises(SmarthandError, match=r"is not a smarthand-anfis file: not an \.npz archive$"):
        ANFISRegressor.load(path)


def test_an_array_of_an_npy_version_not_written_by_numpy_savez_is_refused(saved, tmp_path):
    # np.savez writes version 1.0 (2.0 for huge headers); the size of a 3.0 header is not checked, so it is refused
    import zipfile

    from numpy.lib import format as npy_format

    member = io.BytesIO()
    npy_format.write_array(member, np.zeros((6, 3)), version=(3, 0))
    bad = tmp_path / "v3.npz"
    with zipfile.ZipFile(saved) as src, zipfile.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, member.getvalue() if info.filename == "coef.npy" else src.read(info))
    with pytest.raises(SmarthandError, match=r"is not a readable smarthand-anfis file \(\.npy version \(3, 0\)\)$"):
        ANFISRegressor.load(bad)
