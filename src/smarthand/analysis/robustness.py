r"""Robustness studies: Monte Carlo over plant perturbations, and sweeps over gains or weights.

Both run closed loops on the compiled engine in batches (threads over the local
cores), or on a Dask cluster when given a scheduler address: the same runs,
split into chunks, each chunk one `simulate_batch` call on a worker. Results
are identical either way.

A **Monte Carlo study** (`robustness_study`) draws ``n`` plants: every link's
mass, inertia, length and centre-of-mass distance is the nominal value times
an independent factor uniform in :math:`[1 - a, 1 + a]` (``a`` per parameter,
`Perturbation`), and a noise seed. Run ``i`` uses the same plant and seed for
every controller and every motion duration (common random numbers, so
controllers are compared on the same hands). The controllers keep the nominal
model; the scenario's other conditions (noise, actuator limits, sampling,
disturbance) apply to every run. Each motion duration is the scenario
time-scaled (`time_scaled`).

A **sweep** (`gain_sweep`) runs a grid over two parameters of one controller
(``kp``, ``ki``, ``kd`` of a PID or PD; ``kp_scale``, ``ki_scale``, ``kd_scale``
multiplying the per-joint gains of ``pid_torque``; ``q_scale``, ``r_scale`` multiplying the
LQR weights Q and R) under the scenario's conditions.

Results are tidy tables (`Table`: one row per run and joint, one column per
variable) that the CLI writes as CSV or Parquet.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from smarthand._validation import SmarthandError
from smarthand.analysis.metrics import METRIC_NAMES
from smarthand.analysis.tuning import integral_squared_error, tune_pid
from smarthand.models.scenario import MAX_ABS_TIME, JointGains, LQRWeights, PIDGains, Scenario

__all__ = [
    "SWEEP_PARAMETERS",
    "Perturbation",
    "RobustnessResult",
    "SweepResult",
    "Table",
    "gain_sweep",
    "robustness_study",
    "run_batches",
    "summarize",
    "time_scaled",
    "worst_joint",
]

#: Parameters a sweep can vary, per controller.
SWEEP_PARAMETERS = {
    "pid": ("kp", "ki", "kd"),
    "pid_torque": ("kp_scale", "ki_scale", "kd_scale"),
    "pd": ("kp", "kd"),
    "lqr": ("q_scale", "r_scale"),
    "lqr_inf": ("q_scale", "r_scale"),
}

_RMS = METRIC_NAMES.index("rms_error_rad")

#: Metrics summarized and plotted (the worst joint of each run).
SUMMARY_METRICS = ("overshoot_pct", "settling_time_s", "rms_error_rad", "final_error_rad", "peak_torque_Nm")


@dataclass(frozen=True)
class Perturbation:
    """Half-widths ``a`` of the uniform plant factors :math:`[1 - a, 1 + a]`, each in [0, 1).

    A centre-of-mass factor that would put the centre of mass past the end of its (perturbed) link is
    clipped there (never, for the paper's mid-length centres of mass, while ``com`` < 1/3).
    """

    mass: float = 0.2
    inertia: float = 0.2
    length: float = 0.0
    com: float = 0.0

    def __post_init__(self) -> None:
        for name in ("mass", "inertia", "length", "com"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < 1:
                raise SmarthandError(f"`{name}` perturbation must be a number in [0, 1), got {v!r}")


@dataclass(frozen=True)
class Table:
    """A tidy table: named columns of equal length.

    Attributes
    ----------
    columns : dict of str to ndarray
        Column name to values (numbers, booleans or strings).
    """

    columns: dict[str, NDArray]

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str) -> NDArray:
        return self.columns[name]

    def where(self, rows: NDArray) -> Table:
        """The rows where the boolean mask `rows` holds (or the rows of the integer index array `rows`)."""
        return Table({k: v[rows] for k, v in self.columns.items()})

    @staticmethod
    def concat(tables: Sequence[Table]) -> Table:
        return Table({k: np.concatenate([t.columns[k] for t in tables]) for k in tables[0].columns})


@dataclass(frozen=True)
class RobustnessResult:
    """A Monte Carlo study.

    Attributes
    ----------
    table : Table
        One row per (duration, controller, finger, run, joint): the metrics of `METRIC_NAMES`
        (NaN for a failed run), ``success``, ``message``, and the run's plant factors of that
        joint's link (``mass_factor``, ``inertia_factor``, ``length_factor``, ``com_factor``) and ``noise_seed``.
    plants : dict of str to ndarray
        Per finger, the plant parameter vectors of the runs, shape (n_runs, 4n + 1).
    seeds : ndarray of int, shape (n_runs,)
        Noise seed of each run.
    scenarios : dict of float to Scenario
        The time-scaled scenario of each duration [s].
    gains : dict
        The GA-tuned PID gains per duration and finger, if ``pid_ga`` ran.
    elapsed_s : float
        Wall time [s].
    n_simulations : int
    """

    table: Table
    plants: dict[str, NDArray[np.float64]]
    seeds: NDArray[np.int64]
    scenarios: dict[float, Scenario]
    gains: dict
    elapsed_s: float
    n_simulations: int


@dataclass(frozen=True)
class SweepResult:
    """A sweep over two parameters: the tidy table and, per finger, the grid of the chosen cost.

    Attributes
    ----------
    table : Table
        One row per (x, y, finger, joint), with the metrics.
    x, y : tuple of (str, ndarray)
        Parameter names and values.
    cost : dict of str to ndarray, shape (len(y), len(x))
        Integral of the squared tracking error per finger [rad^2 s] (NaN where the run failed).
    controller : str
    elapsed_s : float
    """

    table: Table
    x: tuple[str, NDArray[np.float64]]
    y: tuple[str, NDArray[np.float64]]
    cost: dict[str, NDArray[np.float64]]
    controller: str
    elapsed_s: float


def time_scaled(scenario: Scenario, duration: float) -> Scenario:
    """The scenario with its motion (and the controller horizon) lasting `duration` [s]: ``tf = t0 + duration``.

    The output sampling is scaled alike, so every duration has as many samples.
    """
    if isinstance(duration, bool) or not isinstance(duration, (int, float)) or not 0 < duration < math.inf:
        raise SmarthandError(f"`duration` must be a positive number of seconds, got {duration!r}")
    span = scenario.tf - scenario.t0
    if duration == span:
        return scenario
    tf, dt_out = scenario.t0 + duration, scenario.dt_out * duration / span
    if tf > MAX_ABS_TIME:
        raise SmarthandError(f"`duration` must end the motion by {MAX_ABS_TIME:g} s, got {duration!r}")
    raw = {**scenario.raw, "simulation": {**scenario.raw["simulation"], "tf": tf, "dt_out": dt_out}}
    return replace(scenario, tf=tf, dt_out=dt_out, raw=raw)


def _generator(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise SmarthandError(f"`seed` must be a non-negative integer, a numpy.random.Generator or None, got {seed!r}")
    return np.random.default_rng(seed)


def _check_choice(values: Sequence[str], allowed: Sequence[str], name: str) -> list[str]:
    values = list(values)
    bad = [v for v in values if v not in allowed]
    if not values or bad:
        raise SmarthandError(f"`{name}` must be a non-empty list of {sorted(allowed)}, got {values!r}")
    return values


def run_batches(
    runs: list,
    *,
    dt: float,
    scheduler: str | None = None,
    chunk_size: int = 250,
    progress: Callable[[int], None] | None = None,
):
    """Run `runs` (`BatchRun`) in chunks, locally or on a Dask cluster; returns the chunks' `BatchResult` in order.

    Parameters
    ----------
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``); default: this process, threads over the local cores.
    chunk_size : int
        Runs per chunk (one `simulate_batch` call, and one progress update).
    progress : callable, optional
        Called with the number of runs of each finished chunk.
    """
    from smarthand.simulation.compiled import simulate_batch

    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise SmarthandError(f"`chunk_size` must be a positive integer, got {chunk_size!r}")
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


def _gather(results) -> tuple[NDArray, NDArray, list[str]]:
    """The chunks' metrics (padded with NaN to the most joints), successes and messages, in run order."""
    n_max = max(r.values.shape[2] for r in results)
    values = np.concatenate(
        [np.pad(r.values, ((0, 0), (0, 0), (0, n_max - r.values.shape[2])), constant_values=np.nan) for r in results]
    )
    return values, np.concatenate([r.success for r in results]), [m for r in results for m in r.messages]


def _metrics_columns(values: NDArray, success: NDArray, messages, n: int) -> dict[str, NDArray]:
    R = values.shape[0]
    cols = {name: values[:, k, :n].reshape(-1) for k, name in enumerate(METRIC_NAMES)}
    cols["success"] = np.repeat(success, n)
    cols["message"] = np.repeat(np.array(messages, dtype=object), n)
    cols["joint"] = np.tile(np.arange(1, n + 1), R)
    return cols


def robustness_study(
    scenario: Scenario,
    *,
    n: int,
    controllers: Sequence[str] = ("pid", "lqr", "lqr_inf", "pid_ga"),
    fingers: Sequence[str] | None = None,
    durations: Sequence[float] | None = None,
    perturbation: Perturbation | None = None,
    seed: int | np.random.Generator | None = 0,
    dt: float = 1e-3,
    scheduler: str | None = None,
    chunk_size: int = 250,
    progress: Callable[[int], None] | None = None,
) -> RobustnessResult:
    """Monte Carlo over plant perturbations for every controller, finger and motion duration.

    Parameters
    ----------
    scenario : Scenario
        Nominal model, motion and conditions (noise, actuator limits, sampling, disturbance). Its
        ``conditions.model`` is not used: the study draws the plants (see `Perturbation`).
    n : int
        Perturbed plants (runs per controller, finger and duration), >= 1.
    controllers : sequence of str
        Keys of `smarthand.simulation.compiled.COMPILED_CONTROLLERS`.
    fingers : sequence of str, optional
        Default all the scenario's fingers.
    durations : sequence of float, optional
        Motion durations [s]; default the scenario's ``tf - t0``.
    perturbation : Perturbation, optional
        Default ±20 % on every mass and inertia.
    seed : int or numpy.random.Generator or None
        Of the plant factors and noise seeds.
    dt : float
        RK4 step [s] (shortened to divide a control period).
    scheduler : str, optional
        Dask scheduler address (see `run_batches`).
    chunk_size : int
    progress : callable, optional
        Called with the number of finished runs, chunk by chunk (``pid_ga`` is tuned before the first call).

    Returns
    -------
    RobustnessResult
    """
    from smarthand.dynamics.codegen import dynamics_parameters
    from smarthand.simulation.compiled import COMPILED_CONTROLLERS, BatchRun

    start = time.perf_counter()
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise SmarthandError(f"`n` must be a positive integer, got {n!r}")
    controllers = _check_choice(controllers, list(COMPILED_CONTROLLERS), "controllers")
    fingers = _check_choice(fingers or list(scenario.fingers), list(scenario.fingers), "fingers")
    scaled = [(d, time_scaled(scenario, d)) for d in (durations or [scenario.tf - scenario.t0])]  # validates each
    scenarios = {float(d): sc for d, sc in scaled}
    perturbation = perturbation or Perturbation()
    if not isinstance(perturbation, Perturbation):
        raise SmarthandError(f"`perturbation` must be a Perturbation or None, got {type(perturbation).__name__}")
    rng = _generator(seed)
    seeds = rng.integers(0, 2**32, size=n, dtype=np.int64)
    plants: dict[str, NDArray] = {}
    factors: dict[str, NDArray] = {}
    for name in fingers:
        finger = scenario.fingers[name].finger
        k = finger.n_joints
        half = np.array([perturbation.length, perturbation.mass, perturbation.inertia, perturbation.com])
        f = 1.0 + rng.uniform(-1.0, 1.0, size=(n, 4, k)) * half[None, :, None]  # (run, [L, m, I, r], link)
        with np.errstate(divide="ignore"):  # a centre of mass at the joint (com = 0) is never clipped
            f[:, 3, :] = np.minimum(f[:, 3, :], f[:, 0, :] * np.array(finger.lengths) / np.array(finger.com))
        p = np.tile(dynamics_parameters(finger, g=scenario.gravity), (n, 1))
        p[:, : 4 * k] *= f.reshape(n, 4 * k)
        plants[name], factors[name] = p, f
    base_cond = scenario.conditions
    conds = [replace(base_cond, sensor=replace(base_cond.sensor, seed=int(s))) for s in seeds]
    gains: dict = {}
    items, meta = [], []
    for d, sc in scenarios.items():
        for ctrl in controllers:
            for name in fingers:
                run_sc, run_ctrl = sc, ctrl
                if ctrl == "pid_ga":
                    # tuned here, once: its runs carry the tuned gains as a PID (Dask workers need not tune again)
                    g = tune_pid(sc, name).gains  # at the engine's default step, as the `pid_ga` controller
                    gains.setdefault(d, {})[name] = {"kp": g.kp, "ki": g.ki, "kd": g.kd}
                    run_sc, run_ctrl = replace(sc, pid=g), "pid"
                meta.append((d, ctrl, name, len(items)))
                items += [
                    BatchRun(run_sc, name, run_ctrl, plant=plants[name][i], conditions=conds[i]) for i in range(n)
                ]
    values, success, messages = _gather(
        run_batches(items, dt=dt, scheduler=scheduler, chunk_size=chunk_size, progress=progress)
    )
    tables = []
    for d, ctrl, name, first in meta:
        k = scenarios[d].fingers[name].finger.n_joints
        sl = slice(first, first + n)
        cols = _metrics_columns(values[sl], success[sl], messages[sl], k)
        rows = n * k
        f = factors[name]  # (n, 4, k)
        table = {
            "duration_s": np.full(rows, d),
            "controller": np.full(rows, ctrl, dtype=object),
            "finger": np.full(rows, name, dtype=object),
            "run": np.repeat(np.arange(n), k),
            "joint": cols.pop("joint"),
            **{f"{p}_factor": f[:, i, :].reshape(-1) for i, p in enumerate(("length", "mass", "inertia", "com"))},
            "noise_seed": np.repeat(seeds, k),
            **cols,
        }
        tables.append(Table(table))
    return RobustnessResult(
        table=Table.concat(tables),
        plants=plants,
        seeds=seeds,
        scenarios=scenarios,
        gains=gains,
        elapsed_s=time.perf_counter() - start,
        n_simulations=len(items),
    )


def worst_joint(table: Table, metric: str) -> tuple[NDArray, NDArray[np.bool_]]:
    """Per run of `table` (in order of ``run``): the worst joint's `metric` and whether the run succeeded.

    The worst is the largest value over the run's joints (of the magnitude, for the signed
    ``final_error_rad``). `table` holds one controller, finger and duration.
    """
    order = np.lexsort((table["joint"], table["run"]))
    runs = table["run"][order]
    starts = np.flatnonzero(np.r_[True, runs[1:] != runs[:-1]])
    values = np.asarray(table[metric], dtype=float)[order]
    values = np.abs(values) if metric == "final_error_rad" else values
    ok = np.logical_and.reduceat(np.asarray(table["success"], dtype=bool)[order], starts)
    return np.maximum.reduceat(values, starts), ok


def summarize(table: Table, by: Sequence[str] = ("duration_s", "controller", "finger")) -> Table:
    """Per group, over runs: the worst joint's metric (`worst_joint`) as median, 95th percentile and max.

    Also ``runs``, ``failed`` (runs that did not reach tf, left out of every statistic) and
    ``not_settled`` (successful runs whose error never settled within the 2 % band: left out of
    the settling-time statistics, which are then those of the runs that settled).
    """
    keys = list(zip(*(table[c] for c in by)))
    groups: dict[tuple, list[int]] = {}
    for i, key in enumerate(keys):
        groups.setdefault(key, []).append(i)
    out: dict[str, list] = {c: [] for c in (*by, "runs", "failed", "not_settled")}
    for m in SUMMARY_METRICS:
        for stat in ("median", "p95", "max"):
            out[f"{m}_{stat}"] = []
    for key, idx in groups.items():
        group = table.where(np.array(idx))
        for c, v in zip(by, key):
            out[c].append(v)
        for m in SUMMARY_METRICS:
            worst, ok = worst_joint(group, m)
            worst = worst[ok]
            if m == "settling_time_s":
                out["not_settled"].append(int(np.sum(~np.isfinite(worst))))
                worst = worst[np.isfinite(worst)]
            stats = (np.median(worst), np.percentile(worst, 95), np.max(worst)) if len(worst) else (np.nan,) * 3
            for stat, v in zip(("median", "p95", "max"), stats):
                out[f"{m}_{stat}"].append(float(v))
        out["runs"].append(len(ok))
        out["failed"].append(int(np.sum(~ok)))
    return Table({k: np.array(v, dtype=object if k in ("controller", "finger") else None) for k, v in out.items()})


def _with_parameters(scenario: Scenario, controller: str, finger: str, values: dict[str, float]) -> Scenario:
    if controller in ("lqr", "lqr_inf"):
        w = scenario.lqr[finger]
        lqr = {**scenario.lqr, finger: LQRWeights(Q=w.Q * values["q_scale"], R=w.R * values["r_scale"], F=w.F)}
        return replace(scenario, lqr=lqr)
    if controller == "pid_torque":
        g = scenario.pid_torque[finger]
        scaled = JointGains(
            *(tuple(v * values.get(f"{k}_scale", 1.0) for v in getattr(g, k)) for k in ("kp", "ki", "kd"))
        )
        return replace(scenario, pid_torque={**scenario.pid_torque, finger: scaled})
    g = getattr(scenario, controller)
    return replace(scenario, **{controller: PIDGains(**{**g.__dict__, **values})})


def gain_sweep(
    scenario: Scenario,
    controller: str,
    x: tuple[str, Sequence[float]],
    y: tuple[str, Sequence[float]],
    *,
    fingers: Sequence[str] | None = None,
    dt: float = 1e-3,
    scheduler: str | None = None,
    chunk_size: int = 250,
    progress: Callable[[int], None] | None = None,
) -> SweepResult:
    """Run `controller` over the grid ``x x y`` of two of its parameters (`SWEEP_PARAMETERS`).

    Parameters
    ----------
    x, y : (str, sequence of float)
        Parameter name and values (> 0). A parameter not swept keeps the scenario's value
        (``q_scale`` and ``r_scale`` default to 1).

    Returns
    -------
    SweepResult
    """
    from smarthand.simulation.compiled import BatchRun

    start = time.perf_counter()
    if controller not in SWEEP_PARAMETERS:
        raise SmarthandError(f"`controller` of a sweep must be one of {sorted(SWEEP_PARAMETERS)}, got {controller!r}")
    allowed = SWEEP_PARAMETERS[controller]
    axes = []
    for label, (name, vals) in (("x", x), ("y", y)):
        if name not in allowed:
            raise SmarthandError(f"`{label}` parameter of {controller!r} must be one of {list(allowed)}, got {name!r}")
        vals = np.asarray(vals, dtype=float)
        if vals.ndim != 1 or len(vals) < 1 or not np.all(np.isfinite(vals) & (vals > 0)):
            raise SmarthandError(f"`{label}` values must be a list of positive numbers, got {vals.tolist()!r}")
        axes.append((name, vals))
    if axes[0][0] == axes[1][0]:
        raise SmarthandError(f"`x` and `y` must be two different parameters, got {axes[0][0]!r} twice")
    fingers = _check_choice(fingers or list(scenario.fingers), list(scenario.fingers), "fingers")
    (xn, xv), (yn, yv) = axes
    items, meta = [], []
    for name in fingers:
        for iy, vy in enumerate(yv):
            for ix, vx in enumerate(xv):
                values = {"q_scale": 1.0, "r_scale": 1.0} if controller in ("lqr", "lqr_inf") else {}
                values.update({xn: float(vx), yn: float(vy)})
                items.append(BatchRun(_with_parameters(scenario, controller, name, values), name, controller))
                meta.append((name, ix, iy))
    values, success, messages = _gather(
        run_batches(items, dt=dt, scheduler=scheduler, chunk_size=chunk_size, progress=progress)
    )
    span = scenario.tf - scenario.t0
    cost = {name: np.full((len(yv), len(xv)), np.nan) for name in fingers}
    tables = []
    for r, (name, ix, iy) in enumerate(meta):
        k = scenario.fingers[name].finger.n_joints
        if success[r]:
            cost[name][iy, ix] = float(integral_squared_error(values[r, _RMS, :k], span))
        cols = _metrics_columns(values[r : r + 1], success[r : r + 1], messages[r : r + 1], k)
        tables.append(
            Table(
                {
                    xn: np.full(k, xv[ix]),
                    yn: np.full(k, yv[iy]),
                    "finger": np.full(k, name, dtype=object),
                    "joint": cols.pop("joint"),
                    **cols,
                }
            )
        )
    return SweepResult(
        table=Table.concat(tables),
        x=(xn, xv),
        y=(yn, yv),
        cost=cost,
        controller=controller,
        elapsed_s=time.perf_counter() - start,
    )
