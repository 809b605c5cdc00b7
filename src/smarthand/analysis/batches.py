"""Many closed loops at once: batches in chunks, on this machine's cores or scaled out on a Dask cluster.

The studies (`smarthand.analysis.robustness`, `smarthand.analysis.sweep`) build
their runs (`BatchRun`) and hand them to `run_batches`: the runs are split into
chunks, each chunk one `simulate_batch` call, run here (threads over the local
cores) or on the workers of a Dask scheduler. Results are identical either way;
`merge_batches` puts the chunks back together in run order.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.analysis._checks import positive_int
from smarthand.simulation import BatchResult, BatchRun, simulate_batch

__all__ = ["merge_batches", "run_batches"]


def run_batches(
    runs: list[BatchRun],
    *,
    dt: float,
    scheduler: str | None = None,
    chunk_size: int = 250,
    progress: Callable[[int], None] | None = None,
) -> list[BatchResult]:
    """Run `runs` in chunks, locally or on a Dask cluster; returns the chunks' `BatchResult` in order.

    Parameters
    ----------
    runs : list of BatchRun
        The closed loops, in the order wanted.
    dt : float
        RK4 step [s] (`simulate_batch` shortens it to divide a control period).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``); default: this process, threads over the local cores.
    chunk_size : int
        Runs per chunk (one `simulate_batch` call, and one progress update).
    progress : callable, optional
        Called with the number of runs of each finished chunk.

    Returns
    -------
    list of BatchResult
        One per chunk of `chunk_size` consecutive runs (the last one shorter); see `merge_batches`.
    """
    positive_int(chunk_size, "chunk_size")
    chunks = [runs[i : i + chunk_size] for i in range(0, len(runs), chunk_size)]
    if scheduler is None:
        out = []
        for chunk in chunks:
            out.append(simulate_batch(chunk, dt=dt))
            if progress:
                progress(len(chunk))
        return out
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SmarthandError("`scheduler` needs Dask's distributed scheduler: pip install 'smarthand[dask]'") from None
    try:
        client = Client(scheduler, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SmarthandError(f"`scheduler` {scheduler!r}: cannot connect to a Dask scheduler: {exc}") from None
    with client:
        futures = [client.submit(simulate_batch, chunk, dt=dt, pure=False) for chunk in chunks]
        index = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(chunks)
        for fut in as_completed(futures):
            i = index[fut.key]
            out[i] = fut.result()
            if progress:
                progress(len(chunks[i]))
    return out


def merge_batches(results: Sequence[BatchResult]) -> BatchResult:
    """The chunks of `run_batches` as one `BatchResult`, in run order.

    Parameters
    ----------
    results : sequence of BatchResult
        At least one.

    Returns
    -------
    BatchResult
        The runs of every chunk, their metrics padded with NaN to the most joints of any chunk; trajectories
        if every chunk kept them; ``elapsed_s`` the sum of the chunks' (their wall times, whether or not they
        ran concurrently).
    """
    n_max = max(r.values.shape[2] for r in results)
    values = np.concatenate(
        [np.pad(r.values, ((0, 0), (0, 0), (0, n_max - r.values.shape[2])), constant_values=np.nan) for r in results]
    )
    kept = all(r.trajectories is not None for r in results)
    return BatchResult(
        values=values,
        n_joints=np.concatenate([r.n_joints for r in results]),
        success=np.concatenate([r.success for r in results]),
        messages=tuple(m for r in results for m in r.messages),
        keys=tuple(k for r in results for k in r.keys),
        trajectories=tuple(t for r in results for t in r.trajectories) if kept else None,
        elapsed_s=float(sum(r.elapsed_s for r in results)),
    )
