r"""Many closed loops at once in the compiled engine, in parallel over the cores (`simulate_batch`)."""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.control.controllers import CONTROLLERS, compiled_outer_loop
from smarthand.control.laws import CompiledOuterLoop
from smarthand.dynamics.finger_dynamics import engine_parameters
from smarthand.dynamics.spatial_codegen import n_spatial_parameters
from smarthand.dynamics.torque_bound import torque_bound
from smarthand.models.conditions import Conditions
from smarthand.models.finger import Finger
from smarthand.models.scenario import Scenario
from smarthand.simulation.compiled.kernel_module import kernels
from smarthand.simulation.compiled.layout import Cond, condition_vector, kernel_conditions_active, plant_vector
from smarthand.simulation.compiled.single import (
    check_conditions,
    check_sampling,
    compiled_result,
    failure_message,
    reference_nodes,
)
from smarthand.simulation.grid import StepGrid, check_graded, check_positive, control_step, step_grid
from smarthand.simulation.metrics import METRIC_NAMES, Metrics
from smarthand.simulation.preparation import scenario_reference, transient_rate
from smarthand.simulation.result import RUNAWAY_TORQUE, SimulationResult

__all__ = ["BatchResult", "BatchRun", "RunMetric", "simulate_batch"]


@dataclass(frozen=True)
class BatchRun:
    """One run of a batch.

    Attributes
    ----------
    scenario : Scenario
    finger : str
    controller : str
        A key of `smarthand.control.CONTROLLERS` with a compiled form.
    plant : Finger, SpatialFinger or ndarray of shape (P,), optional
        The simulated plant if it differs from the controller's model (see `simulate_compiled`).
    ik : str, optional
        Inverse-kinematics method of the desired trajectory; default the finger's.
    conditions : Conditions, optional
        The run's conditions; default the scenario's.
    """

    scenario: Scenario
    finger: str
    controller: str
    plant: Finger | NDArray[np.float64] | None = None
    ik: str | None = None
    conditions: Conditions | None = None

    @property
    def key(self) -> str:
        """``"controller/finger"``."""
        return f"{self.controller}/{self.finger}"


@dataclass(frozen=True, eq=False)
class RunMetric:
    """One summary metric of every run of a batch, labelled: which run (its key), which joint.

    Array access stays: ``np.asarray(m)`` and ``m[i, j]`` are those of `values`. By key, ``m["lqr/index"]``
    is the run's metric per joint, without padding (for a key that names one run of the batch); `items`
    gives ``(key, per-joint values)`` for every run in order, repeated keys included.

    Attributes
    ----------
    name : str
        One of `METRIC_NAMES`.
    keys : tuple of str
        ``"controller/finger"`` per run.
    joints : tuple of str
        The columns of `values`: ``"q1"``, ..., ``"q<n_max>"``.
    n_joints : ndarray of int, shape (R,)
        Joints of each run's finger.
    values : ndarray, shape (R, n_max)
        Read-only; NaN for joints a finger does not have and for failed runs. Unit: the metric's
        (see `smarthand.simulation.metrics`).
    """

    name: str
    keys: tuple[str, ...]
    joints: tuple[str, ...]
    n_joints: NDArray[np.int64]
    values: NDArray[np.float64]

    def __array__(self, dtype=None, copy=None) -> NDArray:
        if copy:
            return np.array(self.values, dtype=dtype)
        return np.asarray(self.values, dtype=dtype)

    def __len__(self) -> int:
        return len(self.keys)

    @property
    def shape(self) -> tuple[int, int]:
        """``(R, n_max)``, that of `values`."""
        return self.values.shape

    def __getitem__(self, index):
        if isinstance(index, str):
            return self.run(self._position(index))
        return self.values[index]

    def _position(self, key: str) -> int:
        where = [i for i, k in enumerate(self.keys) if k == key]
        if len(where) != 1:
            found = f"names runs {where}" if where else "names no run"
            raise SmarthandError(
                f"`key` {key!r} {found} of the batch: index by position (metric[i]) or use items(); "
                f"keys: {sorted(set(self.keys))}"
            )
        return where[0]

    def run(self, i: int) -> NDArray[np.float64]:
        """Run `i`'s metric per joint of its finger, shape (n_joints[i],).

        Parameters
        ----------
        i : int
            Run index.
        """
        return self.values[i, : int(self.n_joints[i])]

    def items(self) -> list[tuple[str, NDArray[np.float64]]]:
        """``(key, metric per joint)`` for every run, in input order (keys may repeat)."""
        return [(k, self.run(i)) for i, k in enumerate(self.keys)]

    def as_dict(self) -> dict[str, NDArray[np.float64]]:
        """``key -> metric per joint``, for a batch whose keys are distinct (else `SmarthandError`)."""
        for key in self.keys:
            self._position(key)
        return dict(self.items())

    def __repr__(self) -> str:
        width = max([len("run"), *map(len, self.keys)])
        head = f"{'run':<{width}}  " + "  ".join(f"{j:>10}" for j in self.joints)
        rows = [f"{k:<{width}}  " + "  ".join(f"{v:>10.4g}" for v in values) for k, values in self.items()]
        return "\n".join([f"{self.name}:", head, *rows])


@dataclass(frozen=True)
class BatchResult:
    """Summary metrics of every run of a batch, in input order.

    Attributes
    ----------
    values : ndarray, shape (R, 7, n_max)
        The metrics of `smarthand.simulation.metrics` (order `METRIC_NAMES`) per
        run and joint; NaN for joints a finger does not have and for failed runs.
    n_joints : ndarray of int, shape (R,)
    success : ndarray of bool, shape (R,)
    messages : tuple of str
        ``"ok"`` or the divergence message, per run.
    keys : tuple of str
        ``"controller/finger"`` per run.
    trajectories : tuple of SimulationResult, optional
        Per run (None for failed runs), only with ``keep_trajectories=True``.
    elapsed_s : float
        Wall time of the batch, preparation included [s].
    """

    values: NDArray[np.float64]
    n_joints: NDArray[np.int64]
    success: NDArray[np.bool_]
    messages: tuple[str, ...]
    keys: tuple[str, ...]
    trajectories: tuple[SimulationResult | None, ...] | None
    elapsed_s: float

    def __len__(self) -> int:
        return len(self.keys)

    def metric(self, name: str) -> RunMetric:
        """One metric for every run and joint, labelled by run key and joint.

        Parameters
        ----------
        name : str
            One of `METRIC_NAMES`.

        Returns
        -------
        RunMetric
            ``m["pid/thumb"]``: that run's values per joint; ``np.asarray(m)``: shape (R, n_max), NaN-padded.
        """
        if name not in METRIC_NAMES:
            raise SmarthandError(f"`name` must be one of {list(METRIC_NAMES)}, got {name!r}")
        values = self.values[:, METRIC_NAMES.index(name), :].view()
        values.flags.writeable = False
        joints = tuple(f"q{j + 1}" for j in range(values.shape[1]))
        return RunMetric(name=name, keys=self.keys, joints=joints, n_joints=self.n_joints, values=values)

    def metrics(self, i: int) -> Metrics:
        """The `Metrics` of run `i`.

        Parameters
        ----------
        i : int
            Run index.
        """
        n = int(self.n_joints[i])
        return Metrics(**{k: tuple(float(v) for v in self.values[i, j, :n]) for j, k in enumerate(METRIC_NAMES)})


def _as_run(item, i: int) -> BatchRun:
    if isinstance(item, BatchRun):
        return item
    if isinstance(item, tuple) and 3 <= len(item) <= 4:
        return BatchRun(*item)
    raise SmarthandError(
        f"`runs[{i}]` must be a BatchRun or a tuple (scenario, finger, controller[, plant]), got {type(item).__name__}"
    )


# One batch at a time per process: each is parallel over the cores already, and Numba's thread pool is not
# for concurrent callers (e.g. a Dask worker with several threads). Nothing that runs under it takes another lock.
_BATCH_LOCK = threading.Lock()


def simulate_batch(
    runs: Sequence[BatchRun | tuple],
    *,
    dt: float = 1e-3,
    dt_out: float | None = None,
    sampling: str = "stage",
    keep_trajectories: bool = False,
    max_torque: float = RUNAWAY_TORQUE,
    workers: int | None = None,
    memory_budget: int = 256 * 2**20,
    dt_initial: float | None = None,
) -> BatchResult:
    """Run many closed loops in parallel on all cores and return their summary metrics.

    Runs are grouped by number of joints and kernel (ideal or with conditions); each group runs in one
    compiled parallel loop (Numba ``prange``, one run per iteration, threads over the cores), each run on
    its own step grid (horizon, output sampling, step: runs with equal grids share one). References and
    LQR gain schedules (the nodes of their interpolants, evaluated inside the loop) are computed once per
    distinct finger path and LQR weights and shared by the runs that use them. Metrics are computed inside the compiled
    loop from the output samples, exactly as `smarthand.simulation.metrics.tracking_metrics` computes them;
    trajectories are not kept unless asked. A run's result never depends on the other runs of its batch.

    Parameters
    ----------
    runs : sequence of BatchRun or tuple
        ``(scenario, finger, controller[, plant])`` tuples are accepted.
    dt : float
        Largest RK4 step [s], as in `simulate_compiled`.
    dt_out : float, optional
        Output sampling [s]; default each scenario's.
    sampling : {"stage", "zoh"}
        As in `simulate_compiled`.
    keep_trajectories : bool
        Also return a `SimulationResult` per run (memory grows with runs x samples).
    max_torque : float
        As in `simulate_compiled` [N m].
    workers : int, optional
        Number of threads; default all cores (Numba's default).
    memory_budget : int
        Bytes of reference and gain-schedule nodes held at once;
        larger batches of distinct paths and weights are processed in chunks.
    dt_initial : float, optional
        As in `simulate_compiled`: the step at t0 of a grid graded over each run's initial transient.

    Returns
    -------
    BatchResult
        A diverged run is reported in ``success`` and ``messages``, not raised.

    Examples
    --------
    >>> import smarthand as sh
    >>> from smarthand.simulation import BatchRun, simulate_batch
    >>> sc = sh.default_scenario()
    >>> batch = simulate_batch([BatchRun(sc, f, c) for f in ("thumb", "index") for c in ("pid", "lqr")])
    >>> batch.metric("overshoot_pct").shape    # 4 runs, up to 3 joints
    (4, 3)
    >>> batch.metric("overshoot_pct")["pid/thumb"].shape    # the thumb's two joints
    (2,)
    """
    start = time.perf_counter()
    import numba

    zoh = check_sampling(sampling)
    max_torque = check_positive(max_torque, "max_torque", "N m", allow_inf=True)
    memory_budget = int(check_positive(memory_budget, "memory_budget", "bytes"))
    items = [_as_run(r, i) for i, r in enumerate(runs)]
    conds = []
    for i, r in enumerate(items):
        CONTROLLERS.lookup(r.controller)
        if r.finger not in r.scenario.fingers:
            raise SmarthandError(f"`runs[{i}].finger` must be one of {sorted(r.scenario.fingers)}, got {r.finger!r}")
        conds.append(check_conditions(r.conditions, r.scenario, f"runs[{i}].conditions"))
    R = len(items)
    n_joints = np.array([r.scenario.fingers[r.finger].finger.n_joints for r in items], dtype=np.int64)
    n_max = int(n_joints.max()) if R else 0
    values = np.full((R, len(METRIC_NAMES), n_max), np.nan)
    success = np.zeros(R, dtype=bool)
    messages = ["ok"] * R
    trajectories: list[SimulationResult | None] | None = [None] * R if keep_trajectories else None
    groups: dict[tuple, list[int]] = {}
    grids: list[StepGrid] = []
    refs = _references(items)
    rates: dict[tuple, float] = {}  # the loops' transient rates, by scenario object (hashing one is not free)
    for i, r in enumerate(items):
        sc = r.scenario
        d_out = dt_out or sc.dt_out
        step = control_step(dt, conds[i], d_out, zoh)
        active = kernel_conditions_active(conds[i], zoh=zoh)
        rate = 0.0
        if dt_initial is not None:
            check_graded(conds[i], zoh=zoh)
            key = (id(sc), r.finger, r.controller, r.ik)
            if key not in rates:
                rates[key] = transient_rate(sc, r.finger, r.controller, refs[i])
            rate = rates[key]
        grids.append(step_grid(sc.t0, sc.tf, dt=step, dt_out=d_out, dt_initial=dt_initial, rate=rate))
        spatial = items[i].scenario.fingers[items[i].finger].spatial
        groups.setdefault((int(n_joints[i]), spatial, active), []).append(i)
    previous_threads = numba.get_num_threads()
    if workers is not None:
        limit = numba.config.NUMBA_NUM_THREADS
        if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= limit:
            raise SmarthandError(f"`workers` must be an integer in [1, {limit}], got {workers!r}")
        numba.set_num_threads(workers)
    try:
        with _BATCH_LOCK:
            for (n, spatial, active), idx in groups.items():
                module = kernels(n, conditions=active, spatial=spatial)
                for chunk, outers in _chunks(items, refs, idx, grids, memory_budget):
                    batch = _run_chunk(
                        items, refs, conds, chunk, outers, n, spatial, grids, module, zoh, max_torque, keep_trajectories
                    )  # fmt: skip
                    for i, ok, message, traj in batch:
                        success[i] = ok
                        messages[i] = message
                        values[i, :, :n] = traj[0] if ok else np.nan
                        if trajectories is not None:
                            trajectories[i] = traj[1]
    finally:
        if workers is not None:
            numba.set_num_threads(previous_threads)
    return BatchResult(
        values=values,
        n_joints=n_joints,
        success=success,
        messages=tuple(messages),
        keys=tuple(r.key for r in items),
        trajectories=None if trajectories is None else tuple(trajectories),
        elapsed_s=time.perf_counter() - start,
    )


def _references(items: list[BatchRun]) -> list:
    """Each run's reference, built once per distinct scenario object, finger and IK method (the memo of
    `scenario_reference` holds only a few, and hashing a scenario for each of many runs is not free)."""
    seen: dict[tuple, object] = {}
    out = []
    for r in items:
        key = (id(r.scenario), r.finger, r.ik)
        if key not in seen:
            seen[key] = scenario_reference(r.scenario, r.finger, ik=r.ik)
        out.append(seen[key])
    return out


def _concatenated(nodes: list[tuple]) -> tuple[NDArray[np.int64], list[NDArray[np.float64]]]:
    """Row offsets, shape (len(nodes) + 1,), and the concatenation of each of the node arrays of `nodes`."""
    offsets = np.cumsum([0] + [len(t) for t, *_ in nodes]).astype(np.int64)
    return offsets, [np.ascontiguousarray(np.concatenate(arrays)) for arrays in zip(*nodes)]


def _gain_key(run: BatchRun) -> tuple:
    """Runs with equal keys share one compiled outer loop (the LQR's by its weights and horizon)."""
    sc = run.scenario
    if run.controller == "lqr":
        return ("lqr", sc.fingers[run.finger].finger.n_joints, sc.lqr[run.finger], sc.t0, sc.tf)
    return ("other", run.controller, id(sc), run.finger)


def _chunks(items: list[BatchRun], refs: list, idx: list[int], grids: list[StepGrid], budget: int):
    """Split `idx` into chunks whose distinct reference and gain nodes fit in `budget` bytes.

    Yields ``(chunk, outers)``: the runs' indices and their compiled outer loops by `_gain_key`.
    """
    chunk: list[int] = []
    outers: dict[tuple, CompiledOuterLoop] = {}
    seen: set = set()
    used = 0
    for i in idx:
        r = items[i]
        gk = _gain_key(r)
        outer = outers[gk] if gk in outers else compiled_outer_loop(r.controller, r.scenario, r.finger)
        cost = {
            ("ref", id(refs[i])): sum(a.nbytes for a in reference_nodes(refs[i], grids[i])),
            gk: sum(a.nbytes for a in outer.gain_nodes()),
        }
        extra = sum(c for k, c in cost.items() if k not in seen)
        if chunk and used + extra > budget:
            yield chunk, outers
            chunk, outers, seen, used = [], {}, set(), 0
            extra = sum(cost.values())
        chunk.append(i)
        outers[gk] = outer
        seen.update(cost)
        used += extra
    if chunk:
        yield chunk, outers


def _run_chunk(items, refs, conds, chunk, outers, n, spatial, grids, module, zoh, max_torque, keep):
    """Run one chunk in the parallel kernel; yields ``(i, ok, message, (metrics, trajectory))`` per run."""
    m = len(chunk)
    grid_rows: dict[int, int] = {}  # id of a distinct grid -> its index in the chunk's grid arrays
    chunk_grids: list[StepGrid] = []
    ref_rows: dict[int, int] = {}  # id of a distinct reference -> its index in the chunk's reference nodes
    ref_nodes = []
    gain_rows: dict[tuple, int] = {}
    gain_nodes = []
    grid_of = np.empty(m, dtype=np.int64)
    ref_of = np.empty(m, dtype=np.int64)
    gain_of = np.empty(m, dtype=np.int64)
    res_off = np.zeros(m, dtype=np.int64)
    y0s = np.zeros((m, 3 * n))
    width = n_spatial_parameters(n) if spatial else 4 * n + 1
    pps = np.empty((m, width))
    pms = np.empty((m, width))
    tbs = np.empty((m, 2))
    same = np.empty(m, dtype=np.bool_)
    kis = np.zeros((m, n))
    nzs = np.zeros(m, dtype=np.int64)
    cvs = np.empty((m, len(Cond)))
    samples = 0
    for row, i in enumerate(chunk):
        r = items[i]
        sc = r.scenario
        setup = sc.fingers[r.finger]
        grid = grids[i]
        if id(grid) not in grid_rows:
            grid_rows[id(grid)] = len(chunk_grids)
            chunk_grids.append(grid)
        grid_of[row] = grid_rows[id(grid)]
        ref = refs[i]
        if id(ref) not in ref_rows:
            ref_rows[id(ref)] = len(ref_nodes)
            ref_nodes.append(reference_nodes(ref, grid))
        ref_of[row] = ref_rows[id(ref)]
        gk = _gain_key(r)
        outer = outers[gk]
        if gk not in gain_rows:
            gain_rows[gk] = len(gain_nodes)
            gain_nodes.append(outer.gain_nodes())
        gain_of[row] = gain_rows[gk]
        kis[row] = outer.K_I
        nzs[row] = outer.n_internal
        y0s[row, : 2 * n] = np.concatenate([setup.initial_q, setup.initial_dq])
        gravity = sc.gravity_vector(r.finger)
        pms[row] = engine_parameters(setup.finger, gravity)
        tbs[row] = torque_bound(setup.finger, gravity).vector
        pps[row] = plant_vector(r.plant, setup.finger, gravity, conds[i], f"runs[{i}].plant")
        cvs[row] = condition_vector(conds[i], outer)
        same[row] = bool(np.array_equal(pps[row], pms[row]))
        res_off[row] = samples
        samples += len(grid.t_out)
    ts_off = np.cumsum([0] + [len(g.ts) for g in chunk_grids]).astype(np.int64)
    out_off = np.cumsum([0] + [len(g.t_out) for g in chunk_grids]).astype(np.int64)
    ts_all = np.concatenate([g.ts for g in chunk_grids])
    out_all = np.concatenate([g.out_steps for g in chunk_grids]).astype(np.int64)
    tout_all = np.concatenate([g.t_out for g in chunk_grids])
    ref_off, (rt_all, rV_all, rdV_all, rddV_all) = _concatenated(ref_nodes)
    gain_off, (kt_all, kV_all, kdV_all, kddV_all) = _concatenated(gain_nodes)
    shape = (samples, n) if keep else (1, n)
    q_all, dq_all, tau_all = (np.empty(shape) for _ in range(3))
    metrics_out = np.empty((m, len(METRIC_NAMES), n))
    fails = np.zeros((m, 4))
    module.run_batch(
        ts_all=ts_all,
        ts_off=ts_off,
        out_all=out_all,
        tout_all=tout_all,
        out_off=out_off,
        grid_of=grid_of,
        y0s=y0s,
        pps=pps,
        pms=pms,
        tbs=tbs,
        same=same,
        rt_all=rt_all,
        rV_all=rV_all,
        rdV_all=rdV_all,
        rddV_all=rddV_all,
        ref_off=ref_off,
        ref_of=ref_of,
        kt_all=kt_all,
        kV_all=kV_all,
        kdV_all=kdV_all,
        kddV_all=kddV_all,
        gain_off=gain_off,
        gain_of=gain_of,
        kis=kis,
        nzs=nzs,
        max_torque=max_torque,
        zoh=zoh,
        conds=cvs,
        keep=keep,
        q_all=q_all,
        dq_all=dq_all,
        tau_all=tau_all,
        res_off=res_off,
        metrics_out=metrics_out,
        fails=fails,
    )
    sampling = "zoh" if zoh else "stage"
    for row, i in enumerate(chunk):
        if fails[row, 0] != 0:
            yield i, False, failure_message(fails[row], max_torque), (None, None)
            continue
        traj = None
        if keep:
            r = items[i]
            grid = grids[i]
            rows = slice(res_off[row], res_off[row] + len(grid.t_out))
            traj = compiled_result(
                r.finger, r.controller, grid, refs[i], q_all[rows].copy(), dq_all[rows].copy(), tau_all[rows].copy(),
                sampling,
            )  # fmt: skip
        yield i, True, "ok", (metrics_out[row], traj)
