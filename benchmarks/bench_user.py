"""Benchmark what a user calls, end to end, against baselines measured in the same run (issue 12).

Rows (medians of repeats after warm-up; "fresh" = every memo of the preparation emptied before each call
(`_common.forget_preparation`: references, Riccati solutions, linearized loops, step grids), so the call pays
for the inverse kinematics along the path, the Riccati solve, the step check and the grid; the single runs also
give the call on a finger never seen, its constant arrays built too):

* ``simulate_compiled(scenario, finger, "lqr")`` from a fresh scenario, index and thumb, 20 s, at the default
  1 ms step and at the largest step whose joint angles stay within 1e-6 rad of a tight adaptive reference
  (DOP853, rtol 1e-12, atol 1e-14) — the error is measured in the same run; with a breakdown (reference,
  Riccati, the preparation with both reused (validation, the step grid), the loop alone, which evaluates the
  reference and the gain at every stage from their nodes);
* the baseline a user would write: SciPy ``solve_ivp`` RK45 (rtol 1e-8, atol 1e-10) on the NumPy closed loop
  with its own DRE solve (``solve_ivp`` backwards, dense output) — the reference is the package's, built
  inside the timing;
* the wall time of ``smarthand simulate`` (warm cache) in a fresh process, with where it goes (one more run
  whose stages are timed from inside, `_common.command_stages`: the interpreter's start and exit, imports,
  validation, the LQR checks, the run (its work, and the compiled code loaded from the cache on first use),
  metrics and writing);
* a batch of Monte Carlo runs (thumb + index, PID + LQR, masses and inertias +-10 %) in which every run
  stays within 1e-6 rad of its tight reference (checked on a sample), against the same runs one
  ``simulate_compiled`` at a time;
* a sweep over 100 distinct trajectories (the paper's motions time-scaled from 0.4 s to 20 s), references
  and Riccati solutions included, against one ``simulate_compiled`` per trajectory.

Run::

    python benchmarks/bench_user.py [--quick]
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Row, command_stages, forget_models, forget_preparation, median_time, standalone  # noqa: E402

from smarthand.analysis.robustness import perturbed_runs, time_scaled  # noqa: E402
from smarthand.control import error_dynamics, lqr_riccati  # noqa: E402
from smarthand.dynamics.numeric import mass_matrix_and_bias  # noqa: E402
from smarthand.models import default_scenario  # noqa: E402
from smarthand.simulation import preparation, scenario_reference, simulate_scenario  # noqa: E402
from smarthand.simulation.compiled import BatchRun, prepare_run, simulate_batch, simulate_compiled  # noqa: E402
from smarthand.simulation.grid import step_grid  # noqa: E402
from smarthand.simulation.preparation import transient_rate  # noqa: E402

TOLERANCE = 1e-6  # rad: the accuracy asked for
STEPS = (1e-2, 5e-3, 2.5e-3, 2e-3, 1e-3)  # candidate RK4 steps, largest first (each divides the 10 ms output)
GRADED_STARTS = (1e-2, 2e-3, 1e-3, 5e-4, 2.5e-4)  # candidate first steps of a grid graded up to 10 ms


def _tight(scenario, finger, controller, plant=None):
    tight = replace(scenario, rtol=1e-12, atol=1e-14)
    if plant is None:
        return simulate_scenario(tight, finger, controller).q
    from smarthand.control import make_controller
    from smarthand.simulation import simulate

    setup = tight.fingers[finger]
    run = simulate(
        plant, make_controller(controller, tight, finger), scenario_reference(tight, finger),
        t0=tight.t0, tf=tight.tf, q0=setup.initial_q, dq0=setup.initial_dq, g=tight.gravity,
        dt_out=tight.dt_out, rtol=1e-12, atol=1e-14,
    )  # fmt: skip
    return run.q


def user_scipy_baseline(scenario, finger_name, rtol=1e-8, atol=1e-10):
    """What a user writes: the DRE by solve_ivp backwards, then the closed loop by solve_ivp RK45, NumPy rhs."""
    setup = scenario.fingers[finger_name]
    finger, g = setup.finger, scenario.gravity
    n = finger.n_joints
    w = scenario.lqr[finger_name]
    A, B = error_dynamics(n)
    Rinv_Bt = np.linalg.solve(w.R, B.T)
    S = B @ Rinv_Bt

    def dre(_t, p):
        P = p.reshape(2 * n, 2 * n)
        return (-(P @ A) - A.T @ P - w.Q + P @ S @ P).ravel()

    ric = solve_ivp(dre, (scenario.tf, scenario.t0), np.asarray(w.F).ravel(), rtol=rtol, atol=atol, dense_output=True)
    reference = scenario_reference(scenario, finger_name)
    t_out = np.linspace(scenario.t0, scenario.tf, int(round((scenario.tf - scenario.t0) / scenario.dt_out)) + 1)

    def rhs(t, y):
        q, dq = y[:n], y[n:]
        q_d, dq_d, ddq_d = reference(t)
        K = Rinv_Bt @ ric.sol(t).reshape(2 * n, 2 * n)
        u = -K @ np.concatenate([q_d - q, dq_d - dq])
        M, N = mass_matrix_and_bias(finger, q, dq, g=g)
        tau = M @ (ddq_d - u) + N
        return np.concatenate([dq, np.linalg.solve(M, tau - N)])

    y0 = np.concatenate([setup.initial_q, setup.initial_dq])
    sol = solve_ivp(rhs, (scenario.t0, scenario.tf), y0, method="RK45", rtol=rtol, atol=atol, t_eval=t_out)
    return sol.y[:n].T


def bench_single(quick: bool) -> list[Row]:
    sc = default_scenario()
    reps = 7 if quick else 21
    rows = []
    for finger, target in (("index", 5e-3), ("thumb", 3e-3)):
        tight = _tight(sc, finger, "lqr")
        simulate_compiled(sc, finger, "lqr")  # warm: compiled code loaded
        errors = {dt: float(np.max(np.abs(simulate_compiled(sc, finger, "lqr", dt=dt).q - tight))) for dt in STEPS}
        dt_ok = next(dt for dt in STEPS if errors[dt] <= TOLERANCE)
        times, firsts = {}, {}  # fresh scenario; and a finger never seen (its constant arrays built too)
        for dt in sorted({dt_ok, 1e-3}, reverse=True):

            def call(dt=dt, finger=finger):
                forget_preparation()
                return simulate_compiled(sc, finger, "lqr", dt=dt)

            times[dt], _ = median_time(call, repeats=reps, warmup=2)

            def first(dt=dt, finger=finger):
                forget_models()
                return simulate_compiled(sc, finger, "lqr", dt=dt)

            firsts[dt], _ = median_time(first, repeats=reps, warmup=2)
        t_ref, _ = median_time(
            lambda f=finger: (forget_preparation(), scenario_reference(sc, f)), repeats=reps, warmup=1
        )
        t_ric, _ = median_time(
            lambda f=finger: (forget_preparation(), lqr_riccati(sc, f, solver="fast")), repeats=reps, warmup=1
        )
        breakdown = {}
        for dt in times:
            ref = scenario_reference(sc, finger)

            def prepare(dt=dt, ref=ref, finger=finger):  # the reference and Riccati reused, nothing else
                preparation._memo_loop.cache_clear()
                step_grid.cache_clear()
                return prepare_run(
                    sc, finger, "lqr", dt=dt, reference=ref, ik=None, dt_out=None, sampling="stage", plant=None,
                    plant_gravity=None, max_torque=1e3, conditions=None,
                )  # fmt: skip

            t_prepare, _ = median_time(prepare, repeats=reps, warmup=1)
            t_loop, _ = median_time(prepare().run, repeats=reps, warmup=1)
            breakdown[dt] = (t_prepare, t_loop)
        t_user, _ = median_time(  # the reference built inside the timing too (the memo emptied first)
            lambda f=finger: (forget_preparation(), user_scipy_baseline(sc, f)), repeats=2 if quick else 3, warmup=0
        )
        err_user = float(np.max(np.abs(user_scipy_baseline(sc, finger) - tight)))
        print(
            f"  {finger}: within {TOLERANCE:g} rad from dt = {dt_ok * 1e3:g} ms ({errors[dt_ok]:.1e} rad); "
            + ", ".join(f"{dt * 1e3:g} ms: {t * 1e3:.2f} ms" for dt, t in times.items())
            + f"; reference {t_ref * 1e3:.2f} ms, Riccati {t_ric * 1e3:.2f} ms; user SciPy {t_user * 1e3:.0f} ms",
            flush=True,
        )
        for dt, t in times.items():
            prepare, loop = breakdown[dt]
            goal = target if dt == dt_ok else 10e-3
            rows.append(
                Row(
                    f"single run end to end, fresh scenario (compiled code and the finger's constant arrays cached), "
                    f"{finger}, LQR, 20 s, RK4 {dt * 1e3:g} ms",
                    t * 1e3,
                    "ms",
                    f"<= {goal * 1e3:g} ms; >= 100x the user's SciPy",
                    met=t <= goal and t_user / t >= 100,
                    baseline_name="user SciPy RK45 + DRE",
                    baseline=t_user * 1e3,
                    note=f"error {errors[dt]:.1e} rad (user's {err_user:.1e}); reference {t_ref * 1e3:.2f} + Riccati "
                    f"{t_ric * 1e3:.2f} + preparation {prepare * 1e3:.2f} (reused reference and Riccati) "
                    f"+ loop {loop * 1e3:.2f} ms; on a finger never seen (its constant arrays built too): "
                    f"{firsts[dt] * 1e3:.2f} ms",
                )
            )
    return rows


# the stages of `smarthand simulate` timed by `command_stages`: (label, module, function)
_SIMULATE_STAGES = [
    ("scenario: read and validate", "smarthand.cli.simulate", "scenario_from_args"),
    ("scenario: read and validate", "smarthand.cli.simulate", "check_finger"),
    ("scenario: read and validate", "smarthand.cli.simulate", "check_ik"),
    ("LQR checks (warnings)", "smarthand.analysis.study", "lqr_warnings"),
    ("the run", "smarthand.simulation", "simulate_compiled"),
    ("metrics", "smarthand.cli.simulate", "tracking_metrics"),
    ("CSV text", "smarthand.cli.simulate", "csv_text"),
    ("writing the CSV and its JSON", "smarthand.cli.simulate", "write_with_sidecar"),
]


def bench_cli(quick: bool, tmp: Path) -> list[Row]:
    env = dict(os.environ)
    out = tmp / "sim.csv"
    argv = ["simulate", "--finger", "index", "--controller", "lqr", "--force", "--out", str(out)]

    def simulate():
        subprocess.run([sys.executable, "-m", "smarthand", *argv], check=True, capture_output=True, env=env)

    simulate()  # warm the cache
    reps = 3 if quick else 7
    t_sim, _ = median_time(simulate, repeats=reps, warmup=1)
    t_py, _ = median_time(lambda: subprocess.run([sys.executable, "-c", "pass"], check=True), repeats=reps)
    spent = command_stages(argv, _SIMULATE_STAGES, repeat="the run", env=env)
    print(f"  smarthand simulate (warm): {t_sim:.2f} s; where one such run goes (stages timed from inside):")
    for stage, seconds in spent.items():
        print(f"    {stage}: {seconds:.3f} s")
    print(f"    sum: {sum(spent.values()):.2f} s", flush=True)
    return [
        Row(
            "smarthand simulate --finger index --controller lqr, warm cache, wall time",
            t_sim,
            "s",
            "<= 1.5 s",
            met=t_sim <= 1.5,
            baseline_name="python -c pass",
            baseline=t_py,
            note="; ".join(f"{stage} {seconds:.3f} s" for stage, seconds in spent.items()),
        )
    ]


def bench_batch(quick: bool) -> list[Row]:
    sc = default_scenario()
    count = 200 if quick else 2000
    runs = {
        c: [r for f in ("thumb", "index") for r in perturbed_runs(sc, f, c, count=count // 4, rel_std=0.1, rng=7)]
        for c in ("pid", "lqr")
    }
    grids = {}  # per controller: the cheapest grid within the tolerance on a sample, and the uniform one

    def rate_of(run):
        return transient_rate(run.scenario, run.finger, run.controller)

    for c, rs in runs.items():
        sample = rs[:: max(1, len(rs) // 4)][:4]
        tights = [_tight(sc, r.finger, c, plant=_plant(sc, r)) for r in sample]

        def worst(sample=sample, tights=tights, **grid):
            res = simulate_batch(sample, keep_trajectories=True, **grid)
            return max(float(np.max(np.abs(tr.q - q))) for tr, q in zip(res.trajectories, tights))

        uniform_errors = {dt: worst(dt=dt) for dt in STEPS}
        graded_errors = {h0: worst(dt=STEPS[0], dt_initial=h0) for h0 in GRADED_STARTS}
        print(f"  {c.upper()}, worst error on {len(sample)} Monte Carlo plants against DOP853 (steps over 20 s):")
        for h0, e in graded_errors.items():
            n = step_grid(sc.t0, sc.tf, dt=STEPS[0], dt_out=sc.dt_out, dt_initial=h0, rate=rate_of(sample[0])).n_steps
            print(f"    dt 10 ms, dt_initial {h0 * 1e3:g} ms: {e:.1e} rad ({n} steps)")
        for dt, e in uniform_errors.items():
            print(f"    uniform {dt * 1e3:g} ms: {e:.1e} rad ({round((sc.tf - sc.t0) / dt)} steps)")
        uniform = next((dt, e) for dt, e in uniform_errors.items() if e <= TOLERANCE)
        graded = next((h0, e) for h0, e in graded_errors.items() if e <= TOLERANCE)
        grids[c] = {
            "uniform": ({"dt": uniform[0]}, uniform[1]),
            "graded": ({"dt": STEPS[0], "dt_initial": graded[0]}, graded[1]),
        }
    everything = runs["pid"] + runs["lqr"]
    rates = {}
    for kind in ("graded", "uniform"):
        for c, rs in runs.items():
            simulate_batch(rs[:4], **grids[c][kind][0])

        def batch(kind=kind):
            forget_preparation()  # each repeat builds its references and Riccati solutions, as a user's first call does
            return sum(len(simulate_batch(rs, **grids[c][kind][0])) for c, rs in runs.items())

        t, _ = median_time(batch, repeats=3 if quick else 5, warmup=1)
        rates[kind] = len(everything) / t
    few = everything[:: max(1, len(everything) // 40)]
    t_one, _ = median_time(
        lambda: [simulate_compiled(r.scenario, r.finger, r.controller, plant=r.plant) for r in few], repeats=1
    )
    base = len(few) / t_one

    def describe(kind):
        return "; ".join(
            f"{c.upper()} {', '.join(f'{k} {v * 1e3:g} ms' for k, v in grids[c][kind][0].items())} "
            f"({grids[c][kind][1]:.1e} rad)"
            for c in runs
        )

    print(
        f"  batch: graded grid {rates['graded']:.0f} runs/s ({describe('graded')}); uniform grid "
        f"{rates['uniform']:.0f} runs/s ({describe('uniform')}); one simulate_compiled at a time (1 ms): "
        f"{base:.0f} runs/s",
        flush=True,
    )
    return [
        Row(
            f"batch, {len(everything)} Monte Carlo runs (thumb + index, PID + LQR, +-10 % m, I), each within 1e-6 rad, "
            "references and Riccati included (compiled code cached)",
            rates["graded"],
            "runs/s",
            ">= 1000 runs/s on 2 cores",
            met=rates["graded"] >= 1000,
            baseline_name="one simulate_compiled at a time, 1 ms, reference reused",
            baseline=base,
            higher_is_better=True,
            note=f"steps graded over the initial transient: {describe('graded')}; uniform steps within the same "
            f"tolerance ({describe('uniform')}): {rates['uniform']:.0f} runs/s; errors measured on a sample "
            "against DOP853",
        )
    ]


def _plant(scenario, run):
    from smarthand.models import Finger

    nominal = scenario.fingers[run.finger].finger
    n = nominal.n_joints
    p = run.plant
    return Finger(
        name=nominal.name, lengths=tuple(p[:n]), masses=tuple(p[n : 2 * n]), inertias=tuple(p[2 * n : 3 * n]),
        com=tuple(p[3 * n : 4 * n]), joint_limits=nominal.joint_limits, base=nominal.base, coupling=nominal.coupling,
    )  # fmt: skip


def bench_sweep(quick: bool) -> list[Row]:
    sc = default_scenario()
    durations = np.linspace(0.4, 20.0, 100)

    def sweep():
        forget_preparation()
        scenarios = [time_scaled(sc, float(d)) for d in durations]
        return simulate_batch([BatchRun(s, f, "lqr") for s in scenarios for f in ("thumb", "index")])

    sweep()
    t, _ = median_time(sweep, repeats=2 if quick else 3, warmup=0)
    res = sweep()

    def serial():
        forget_preparation()
        for d in durations[::10]:
            s = time_scaled(sc, float(d))
            for f in ("thumb", "index"):
                simulate_compiled(s, f, "lqr")

    t_serial, _ = median_time(serial, repeats=1)
    t_serial *= len(durations) / len(durations[::10])
    print(f"  sweep over 100 trajectories x 2 fingers (LQR): {t:.2f} s; one run at a time: {t_serial:.2f} s")
    return [
        Row(
            "sweep over 100 distinct trajectories (0.4-20 s), both fingers, LQR, references and Riccati included "
            "(compiled code cached)",
            t,
            "s",
            "<= 2 s",
            met=t <= 2.0 and bool(res.success.all()),
            baseline_name="one simulate_compiled per run",
            baseline=t_serial,
            note=f"{len(res)} runs, all successful: {bool(res.success.all())}; baseline extrapolated from 20 runs",
        )
    ]


def run(quick: bool = False) -> list[Row]:
    import tempfile

    print("single runs, end to end")
    rows = bench_single(quick)
    print("smarthand simulate")
    with tempfile.TemporaryDirectory() as tmp:
        rows += bench_cli(quick, Path(tmp))
    print("batch within the tolerance")
    rows += bench_batch(quick)
    print("sweep over trajectories")
    rows += bench_sweep(quick)
    return rows


if __name__ == "__main__":
    start = time.perf_counter()
    standalone(__doc__, run, quick_help="fewer repeats and smaller batches")
