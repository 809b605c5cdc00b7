r"""Monte Carlo robustness studies: every controller on many perturbed plants, and the worst runs again.

A **Monte Carlo study** (`robustness_study`) draws ``n`` plants: every link's
mass, inertia, length and centre-of-mass distance is the nominal value times
an independent factor uniform in :math:`[1 - a, 1 + a]` (``a`` per parameter,
`Perturbation`), and a noise seed. Run ``i`` uses the same plant and seed for
every controller and every motion duration (common random numbers, so
controllers are compared on the same hands). The controllers keep the nominal
model; the scenario's other conditions (noise, actuator limits, sampling,
disturbance) apply to every run. Each motion duration is the scenario
time-scaled (`time_scaled`); with ``pid_ga``, each is tuned first
(`smarthand.analysis.tuning.tune_scenario`), so that no batch tunes.

The runs go in batches (`smarthand.analysis.batches.run_batches`: threads over
the local cores, or a Dask cluster; the same results either way). The result is
a tidy table (`smarthand.analysis.tables.Table`: one row per run and joint, one
column per variable), summarized by `smarthand.analysis.tables.summarize`;
`worst_runs` runs the worst run of each controller again, for its time series.

The plants are drawn by `perturbed_plants`, the one generator of plant
parameter arrays: uniform factors (half-widths) as in the study, or log-normal
ones (:math:`e^{\sigma \xi}`) as in `perturbed_runs`.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from smarthand import _limits
from smarthand._validation import SmarthandError
from smarthand.analysis._checks import choice, positive_int
from smarthand.analysis.batches import merge_batches, run_batches
from smarthand.analysis.tables import Table, metric_columns
from smarthand.analysis.tuning import tune_scenario
from smarthand.control.controllers import compiled_controllers
from smarthand.dynamics.finger_dynamics import engine_parameters, gravity_vector
from smarthand.dynamics.spatial_codegen import scaled_spatial_parameters
from smarthand.models.conditions import Conditions
from smarthand.models.finger import Finger
from smarthand.models.scenario import Scenario, ScenarioError
from smarthand.models.scenario_validation import MAX_ABS_TIME
from smarthand.models.spatial import SpatialFinger
from smarthand.simulation import BatchRun, SimulationResult, simulate_compiled
from smarthand.simulation.grid import control_step
from smarthand.simulation.preparation import closed_loop_errors

__all__ = [
    "PLANT_PARAMETERS",
    "Perturbation",
    "RobustnessResult",
    "WorstRun",
    "check_closed_loops",
    "check_robustness_study",
    "check_study_size",
    "failure_reasons",
    "perturbed_plants",
    "perturbed_runs",
    "robustness_study",
    "time_scaled",
    "worst_runs",
]

#: The per-link blocks of the plant parameter vector (`smarthand.dynamics.codegen.dynamics_parameters`), in order.
PLANT_PARAMETERS = ("length", "mass", "inertia", "com")

_DISTRIBUTIONS = ("lognormal", "uniform")

#: Estimated memory of a study, per run (its BatchRun, plant, conditions and batch entry; measured 1.7 kB) [bytes]
BYTES_PER_RUN = 2048
#: and per row of its table (one per run and joint, with its summary and CSV line; measured 0.7 kB) [bytes].
BYTES_PER_ROW = 768


def check_study_size(runs: int, rows: int, what: str, *, per_run: int = BYTES_PER_RUN) -> None:
    """Refuse a study of `runs` closed loops and a table of `rows` rows, before any of them is built.

    Parameters
    ----------
    runs : int
        Closed loops, at most `smarthand._limits.MAX_RUNS`.
    rows : int
        Rows of the table (one per run and joint).
    what : str
        The request, as messages name it (e.g. ``"`n` = 1000 (4 controllers x 2 fingers x 1 durations)"``).
    per_run : int
        Estimated bytes per run besides its rows (a sweep's runs carry a scenario each) [bytes].

    Raises
    ------
    SmarthandError
        If the runs exceed `MAX_RUNS` or the estimated memory ``runs x per_run + rows x BYTES_PER_ROW``
        exceeds `smarthand._limits.MAX_STUDY_BYTES`.
    """
    if runs > _limits.MAX_RUNS:
        raise SmarthandError(f"{what} gives {runs} runs, more than the {_limits.MAX_RUNS} allowed (the limit MAX_RUNS)")
    need = runs * per_run + rows * BYTES_PER_ROW
    if need > _limits.MAX_STUDY_BYTES:
        raise SmarthandError(
            f"{what} gives {runs} runs and {rows} table rows, which would need about {need / 2**30:.3g} GiB, more "
            f"than the {_limits.MAX_STUDY_BYTES / 2**30:g} GiB allowed (the limit MAX_STUDY_BYTES)"
        )


def check_closed_loops(
    scenarios: Sequence[Scenario],
    controllers: Sequence[str],
    fingers: Sequence[str],
    *,
    dt: float,
    step_name: str = "`dt`",
) -> None:
    """Refuse runs that would report garbage (`smarthand.simulation.preparation.closed_loop_errors`).

    Parameters
    ----------
    scenarios : sequence of Scenario
        Each with its conditions (a study's durations).
    controllers, fingers : sequence of str
        Every pair is checked on every scenario.
    dt : float
        Largest RK4 step [s].
    step_name : str
        How messages name the step.

    Raises
    ------
    ScenarioError
        Listing every distinct problem.
    """
    errors: list[str] = []
    for sc in scenarios:
        step = control_step(dt, sc.conditions, sc.dt_out, False)
        for ctrl in controllers:
            for name in fingers:
                for e in closed_loop_errors(sc, name, ctrl, conditions=sc.conditions, step=step, step_name=step_name):
                    if e not in errors:
                        errors.append(e)
    if errors:
        raise ScenarioError(errors)


def check_robustness_study(
    scenario: Scenario,
    *,
    n: int,
    controllers: Sequence[str],
    fingers: Sequence[str],
    durations: Sequence[float],
    dt: float,
    names: Mapping[str, str] | None = None,
) -> None:
    """Refuse, before any work, a study too large (`check_study_size`) or whose runs would report garbage.

    ``pid_ga`` is checked only if the scenario carries its tuned gains (`robustness_study` checks it once tuned).

    Parameters
    ----------
    scenario : Scenario
    n : int
        Plants.
    controllers, fingers : sequence of str
        Checked names.
    durations : sequence of float
        Motion durations [s].
    dt : float
        Largest RK4 step [s].
    names : mapping of str to str, optional
        How messages name ``n`` and ``dt`` (default ``"`n`"``, ``"`dt`"``; the command line's ``"--n"``, ``"--dt"``).
    """
    names = {"n": "`n`", "dt": "`dt`", **(names or {})}
    scaled = [time_scaled(scenario, d) for d in durations]
    joints = sum(scenario.fingers[f].finger.n_joints for f in fingers)
    check_study_size(
        n * len(controllers) * len(fingers) * len(scaled),
        n * len(controllers) * len(scaled) * joints,
        f"{names['n']}{' ' if names['n'].startswith('--') else ' = '}{n} "
        f"({len(controllers)} controllers x {len(fingers)} fingers x {len(scaled)} durations)",
    )
    ready = [c for c in controllers if c != "pid_ga" or all(f in scenario.tuned_pid for f in fingers)]
    check_closed_loops(scaled, ready, fingers, dt=dt, step_name=names["dt"])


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
class RobustnessResult:
    """A Monte Carlo study.

    Attributes
    ----------
    table : Table
        One row per (duration, controller, finger, run, joint): the metrics of `METRIC_NAMES`
        (NaN for a failed run), ``success``, ``message``, and the run's plant factors of that
        joint's link (``mass_factor``, ``inertia_factor``, ``length_factor``, ``com_factor``) and ``noise_seed``.
    plants : dict of str to ndarray
        Per finger, the plant parameter vectors of the runs, shape (n_runs, P) (`perturbed_plants`).
    seeds : ndarray of int, shape (n_runs,)
        Noise seed of each run.
    scenarios : dict of float to Scenario
        The time-scaled scenario of each duration [s] (with the GA-tuned gains, if ``pid_ga`` ran).
    gains : dict
        The GA-tuned PID gains per duration and finger, if ``pid_ga`` ran.
    elapsed_s : float
        Wall time [s].
    n_simulations : int
    controllers : tuple of str
        The controllers, in the order of the table.
    dt : float
        The RK4 step of the runs [s].
    """

    table: Table
    plants: dict[str, NDArray[np.float64]]
    seeds: NDArray[np.int64]
    scenarios: dict[float, Scenario]
    gains: dict
    elapsed_s: float
    n_simulations: int
    controllers: tuple[str, ...]
    dt: float


@dataclass(frozen=True)
class WorstRun:
    """The run of largest RMS error of one controller in a study, run again for its time series.

    Attributes
    ----------
    controller : str
    finger : str
    run : int
        Its plant and noise seed: row ``run`` of ``RobustnessResult.plants[finger]`` and ``seeds``.
    duration_s : float
        Its motion duration [s].
    result : SimulationResult
        The closed loop, sampled as the scenario says.
    """

    controller: str
    finger: str
    run: int
    duration_s: float
    result: SimulationResult


def failure_reasons(table: Table) -> list[tuple[str, str, int, str]]:
    """The failed runs of a study's or sweep's table, grouped by what they are and why, most frequent first.

    Runs are told apart by the numbers in their messages (a divergence's time and value): a reason is the
    message with every number replaced by ``#`` (not the joint of ``tau_1``).

    Parameters
    ----------
    table : Table
        One row per run and joint, with ``joint``, ``success`` and ``message`` columns, and ``controller``
        and ``finger`` where it has them.

    Returns
    -------
    list of (str, str, int, str)
        ``(label, reason, runs, first message)`` per group, where `label` is ``"controller/finger"`` (or the
        finger) and `runs` counts the runs of the group.
    """
    first = np.flatnonzero(table["joint"] == 1)
    labels = [table[c][first] for c in ("controller", "finger") if c in table.columns]
    groups: dict[tuple[str, str], list[str]] = {}
    for j, i in enumerate(first):
        if table["success"][i]:
            continue
        message = str(table["message"][i])
        label = "/".join(str(col[j]) for col in labels)
        groups.setdefault((label, re.sub(r"(?<![\w.])-?\d+(\.\d+)?(e[-+]?\d+)?", "#", message)), []).append(message)
    return sorted(((k[0], k[1], len(v), v[0]) for k, v in groups.items()), key=lambda g: -g[2])


def time_scaled(scenario: Scenario, duration: float) -> Scenario:
    """The scenario with its motion (and the controller horizon) lasting `duration` [s]: ``tf = t0 + duration``.

    The output sampling is scaled alike, so every duration has as many samples.

    Parameters
    ----------
    scenario : Scenario
    duration : float
        The motion's duration [s], > 0; ``t0 + duration`` at most `MAX_ABS_TIME`.

    Returns
    -------
    Scenario
        `scenario` itself if it already lasts `duration`.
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


def perturbed_plants(
    finger: Finger | SpatialFinger,
    n: int,
    spread: Mapping[str, float],
    *,
    distribution: str = "uniform",
    gravity: float | NDArray[np.float64],
    rng: np.random.Generator | int | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Draw `n` plants around `finger`: each link's parameters times independent random factors.

    A factor is :math:`1 + a u`, :math:`u \sim U(-1, 1)` (``"uniform"``, half-width :math:`a`) or
    :math:`e^{\sigma \xi}`, :math:`\xi \sim N(0, 1)` (``"lognormal"``). Factors are drawn, in one call of
    `rng`, for the parameters named in `spread`, in the order of `PLANT_PARAMETERS`, shape
    (n, len(spread), n_links); the others are 1. A centre-of-mass factor that would put the centre of mass
    past the end of its (perturbed) link is clipped there.

    Parameters
    ----------
    finger : Finger or SpatialFinger
        The nominal model.
    n : int
        Plants, >= 1.
    spread : mapping of str to float
        Per parameter of `PLANT_PARAMETERS` to perturb: the half-width (``"uniform"``, in [0, 1)) or
        :math:`\sigma` (``"lognormal"``, >= 0). A parameter given with 0 is still drawn (its factors are 1).
    distribution : {"uniform", "lognormal"}
    gravity : float or array_like of shape (3,)
        Gravity of the plants in the finger's base frame [m/s^2]; a number is a planar finger's ``(0, -g, 0)``
        (`smarthand.dynamics.finger_dynamics.gravity_vector`). A planar plant vector ends with g.
    rng : numpy.random.Generator or int or None
        Normalised with `numpy.random.default_rng` (a Generator is used, and advanced, as it is).

    Returns
    -------
    plants : ndarray, shape (n, 4 n_links + 1) or (n, 28 n_links + 3)
        Plant parameter vectors (`smarthand.dynamics.codegen.dynamics_parameters`: L, m, I, r, g; for a spatial
        finger `smarthand.dynamics.spatial_codegen.scaled_spatial_parameters`, whose centres of mass are not
        clipped: a chain's links have no end).
    factors : ndarray, shape (n, 4, n_links)
        The factors, by plant, parameter (order `PLANT_PARAMETERS`) and link.
    """
    positive_int(n, "n")
    if n > _limits.MAX_RUNS:
        raise SmarthandError(f"`n` must be at most {_limits.MAX_RUNS} plants (the limit MAX_RUNS), got {n}")
    if distribution not in _DISTRIBUTIONS:
        raise SmarthandError(f"`distribution` must be one of {list(_DISTRIBUTIONS)}, got {distribution!r}")
    if not isinstance(spread, Mapping) or not spread or set(spread) - set(PLANT_PARAMETERS):
        raise SmarthandError(f"`spread` must map some of {list(PLANT_PARAMETERS)} to numbers, got {spread!r}")
    drawn = [i for i, p in enumerate(PLANT_PARAMETERS) if p in spread]
    for i in drawn:
        name, v = PLANT_PARAMETERS[i], spread[PLANT_PARAMETERS[i]]
        number = not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
        if distribution == "uniform" and not (number and 0 <= v < 1):
            raise SmarthandError(f"`spread[{name!r}]` of a uniform distribution must be in [0, 1), got {v!r}")
        if distribution == "lognormal" and not (number and v >= 0):
            raise SmarthandError(f"`spread[{name!r}]` of a lognormal distribution must be >= 0, got {v!r}")
    rng = np.random.default_rng(rng)
    k = finger.n_joints
    width = np.array([spread[PLANT_PARAMETERS[i]] for i in drawn], dtype=float)[None, :, None]
    f = np.ones((n, len(PLANT_PARAMETERS), k))
    if distribution == "uniform":
        f[:, drawn, :] = 1.0 + rng.uniform(-1.0, 1.0, size=(n, len(drawn), k)) * width
    else:
        f[:, drawn, :] = np.exp(width * rng.standard_normal((n, len(drawn), k)))
    if isinstance(finger, SpatialFinger):
        return scaled_spatial_parameters(finger, gravity_vector(gravity), f), f
    with np.errstate(divide="ignore"):  # a centre of mass at the joint (com = 0) is never clipped
        f[:, 3, :] = np.minimum(f[:, 3, :], f[:, 0, :] * np.array(finger.lengths) / np.array(finger.com))
    p = np.tile(engine_parameters(finger, gravity), (n, 1))
    p[:, : 4 * k] *= f.reshape(n, 4 * k)
    return p, f


def _generator(seed) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise SmarthandError(f"`seed` must be a non-negative integer, a numpy.random.Generator or None, got {seed!r}")
    return np.random.default_rng(seed)


def _gains_record(g) -> dict[str, float]:
    return {"kp": g.kp, "ki": g.ki, "kd": g.kd}


def _seeded(conditions: Conditions, seed) -> Conditions:
    """`conditions` with the sensor noise of seed `seed`."""
    return replace(conditions, sensor=replace(conditions.sensor, seed=int(seed)))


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
        Registered controllers with a compiled form (`smarthand.control.compiled_controllers`).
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
        Runs per parallel batch (see `run_batches`).
    progress : callable, optional
        Called with the number of finished runs, chunk by chunk (``pid_ga`` is tuned before the first call).

    Returns
    -------
    RobustnessResult

    Examples
    --------
    >>> import dataclasses, smarthand as sh
    >>> from smarthand.analysis import robustness_study, summarize
    >>> short = dataclasses.replace(sh.default_scenario(), tf=2.0)
    >>> study = robustness_study(short, n=4, controllers=["pid", "lqr_inf"], seed=0)
    >>> study.n_simulations  # 4 plants x 2 controllers x 2 fingers
    16
    >>> len(study.table)  # one row per run and joint: 4 x 2 x (2 + 3)
    40
    >>> summary = summarize(study.table)
    >>> [(c, f) for c, f in zip(summary["controller"], summary["finger"])]
    [('pid', 'thumb'), ('pid', 'index'), ('lqr_inf', 'thumb'), ('lqr_inf', 'index')]
    """
    start = time.perf_counter()
    positive_int(n, "n")
    controllers = choice(controllers, compiled_controllers(), "controllers")
    fingers = choice(fingers or list(scenario.fingers), list(scenario.fingers), "fingers")
    scaled = [(d, time_scaled(scenario, d)) for d in (durations or [scenario.tf - scenario.t0])]  # validates each
    scenarios = {float(d): sc for d, sc in scaled}
    perturbation = perturbation or Perturbation()
    if not isinstance(perturbation, Perturbation):
        raise SmarthandError(f"`perturbation` must be a Perturbation or None, got {type(perturbation).__name__}")
    check_robustness_study(scenario, n=n, controllers=controllers, fingers=fingers, durations=list(scenarios), dt=dt)
    rng = _generator(seed)
    seeds = rng.integers(0, 2**32, size=n, dtype=np.int64)
    spread = {p: getattr(perturbation, p) for p in PLANT_PARAMETERS}
    plants: dict[str, NDArray] = {}
    factors: dict[str, NDArray] = {}
    for name in fingers:
        finger = scenario.fingers[name].finger
        gravity = scenario.gravity_vector(name)
        plants[name], factors[name] = perturbed_plants(finger, n, spread, gravity=gravity, rng=rng)
    conds = [_seeded(scenario.conditions, s) for s in seeds]
    gains: dict = {}
    if "pid_ga" in controllers:
        # tuned here, once per duration: the runs carry the tuned gains (Dask workers need not tune again)
        scenarios = {d: tune_scenario(sc, fingers) for d, sc in scenarios.items()}
        gains = {d: {f: _gains_record(sc.tuned_pid[f]) for f in fingers} for d, sc in scenarios.items()}
        check_closed_loops(list(scenarios.values()), ["pid_ga"], fingers, dt=dt)
    items, meta = [], []
    for d, sc in scenarios.items():
        for ctrl in controllers:
            for name in fingers:
                meta.append((d, ctrl, name, len(items)))
                items += [BatchRun(sc, name, ctrl, plant=plants[name][i], conditions=conds[i]) for i in range(n)]
    batch = merge_batches(run_batches(items, dt=dt, scheduler=scheduler, chunk_size=chunk_size, progress=progress))
    tables = []
    for d, ctrl, name, first in meta:
        k = scenarios[d].fingers[name].finger.n_joints
        cols = metric_columns(batch, slice(first, first + n), k)
        rows = n * k
        f = factors[name]  # (n, 4, k)
        table = {
            "duration_s": np.full(rows, d),
            "controller": np.full(rows, ctrl, dtype=object),
            "finger": np.full(rows, name, dtype=object),
            "run": np.repeat(np.arange(n), k),
            "joint": cols.pop("joint"),
            **{f"{p}_factor": f[:, i, :].reshape(-1) for i, p in enumerate(PLANT_PARAMETERS)},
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
        controllers=tuple(controllers),
        dt=dt,
    )


def worst_runs(result: RobustnessResult, duration: float) -> list[WorstRun]:
    """The worst run (largest RMS error of any joint) of each controller at one duration, run again.

    Each is simulated anew (`smarthand.simulation.simulate_compiled`) on its plant, with its noise seed,
    at the study's step: the same closed loop as the study's row, with its time series.

    Parameters
    ----------
    result : RobustnessResult
        The study.
    duration : float
        One of ``result.scenarios`` [s].

    Returns
    -------
    list of WorstRun
        In the order of ``result.controllers``; a controller none of whose runs succeeded is left out.
    """
    if duration not in result.scenarios:
        raise SmarthandError(f"`duration` must be one of the study's {sorted(result.scenarios)}, got {duration!r}")
    sc = result.scenarios[duration]
    t = result.table
    rms = t["rms_error_rad"]
    out = []
    for ctrl in result.controllers:
        mask = (t["duration_s"] == duration) & (t["controller"] == ctrl) & t["success"]
        if not mask.any():
            continue
        i = int(np.flatnonzero(mask)[np.nanargmax(rms[mask])])
        finger, run = t["finger"][i], int(t["run"][i])
        res = simulate_compiled(
            sc,
            finger,
            ctrl,
            dt=result.dt,
            plant=result.plants[finger][run],
            conditions=_seeded(sc.conditions, result.seeds[run]),
        )
        out.append(WorstRun(controller=ctrl, finger=finger, run=run, duration_s=float(duration), result=res))
    return out


def perturbed_runs(
    scenario: Scenario,
    finger_name: str,
    controller_name: str,
    *,
    count: int,
    rel_std: float = 0.1,
    rng: np.random.Generator | int | None = None,
) -> list[BatchRun]:
    """Monte Carlo over model uncertainty: runs whose plants have perturbed masses and inertias.

    Each plant multiplies every link mass and inertia of the scenario's finger
    by an independent factor :math:`e^{\\sigma \\xi}`, :math:`\\xi \\sim N(0, 1)`
    (`perturbed_plants`, ``"lognormal"``); the controller keeps the nominal model.

    Parameters
    ----------
    scenario : Scenario
        Nominal model, motion and conditions of every run.
    finger_name : str
        A key of ``scenario.fingers``.
    controller_name : str
        A registered controller with a compiled form.
    count : int
        Number of runs, >= 1.
    rel_std : float
        :math:`\\sigma`, >= 0 (about the relative standard deviation).
    rng : numpy.random.Generator or int or None
        Of the factors.

    Returns
    -------
    list of BatchRun
    """
    positive_int(count, "count")
    if count > _limits.MAX_RUNS:
        raise SmarthandError(f"`count` must be at most {_limits.MAX_RUNS} runs (the limit MAX_RUNS), got {count}")
    if not (isinstance(rel_std, (int, float)) and 0 <= rel_std < math.inf):
        raise SmarthandError(f"`rel_std` must be a number >= 0, got {rel_std!r}")
    if finger_name not in scenario.fingers:
        raise SmarthandError(f"`finger` must be one of {sorted(scenario.fingers)}, got {finger_name!r}")
    finger = scenario.fingers[finger_name].finger
    spread = {"mass": float(rel_std), "inertia": float(rel_std)}
    gravity = scenario.gravity_vector(finger_name)
    P, _ = perturbed_plants(finger, count, spread, distribution="lognormal", gravity=gravity, rng=rng)
    return [BatchRun(scenario, finger_name, controller_name, plant=row) for row in P]
