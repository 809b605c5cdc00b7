"""Runs in chunks: the same metrics as one batch, in run order, with one progress call per chunk."""

import sys

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.analysis.batches import merge_batches, run_batches
from smarthand.simulation import BatchRun, simulate_batch


@pytest.fixture(scope="module")
def runs(short_paper):
    """Seven runs of both fingers: chunks of three mix fingers with two and three joints."""
    return [BatchRun(short_paper, f, c) for f in ("thumb", "index") for c in ("pid", "lqr_inf", "pd", "pid_ga")][:7]


def test_chunks_give_the_metrics_of_one_batch_in_order(runs):
    whole = simulate_batch(runs, dt=2e-3)
    done = []
    chunks = run_batches(runs, dt=2e-3, chunk_size=3, progress=done.append)
    assert [len(c) for c in chunks] == [3, 3, 1] and done == [3, 3, 1]
    merged = merge_batches(chunks)
    np.testing.assert_array_equal(merged.values, whole.values)
    np.testing.assert_array_equal(merged.n_joints, whole.n_joints)
    np.testing.assert_array_equal(merged.success, whole.success)
    assert merged.messages == whole.messages and merged.keys == whole.keys and merged.trajectories is None


def test_merge_pads_chunks_of_fewer_joints_with_nan(runs):
    thumbs, index = simulate_batch(runs[:2], dt=2e-3), simulate_batch(runs[4:5], dt=2e-3)
    merged = merge_batches([thumbs, index])
    assert merged.values.shape == (3, thumbs.values.shape[1], 3)
    assert np.isnan(merged.values[:2, :, 2]).all() and not np.isnan(merged.values[2]).any()
    np.testing.assert_array_equal(merged.values[:2, :, :2], thumbs.values)
    assert merged.elapsed_s == thumbs.elapsed_s + index.elapsed_s


def test_bad_batches_are_refused(runs, monkeypatch):
    with pytest.raises(SmarthandError, match="`chunk_size` must be a positive integer, got 0"):
        run_batches(runs, dt=1e-3, chunk_size=0)
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if Dask were not installed
    with pytest.raises(SmarthandError, match=r"`scheduler` needs Dask's distributed scheduler: pip install"):
        run_batches(runs, dt=1e-3, scheduler="tcp://127.0.0.1:9")
