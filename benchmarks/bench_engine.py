"""Benchmark the compiled simulation engine against SciPy baselines measured in the same run.

Figures (medians of repeats, after warm-up, on whatever cores the machine gives us):

* one 20 s closed-loop run, index finger, finite-time LQR, nonlinear plant, by
  `simulate_compiled` (RK4, 1 ms default step; also 5 ms and 10 ms), end to
  end from a built `JointReference` (reference tables, Riccati solve, gain
  schedule and the compiled loop are all inside the timing), and the compiled
  loop alone; its joint angles against a tight adaptive reference (DOP853,
  rtol 1e-12, atol 1e-14);
* baselines: (a) a typical SciPy script, `solve_ivp` RK45 with a NumPy
  right-hand side (the package's lambdified M, N, reference and Riccati dense
  output) at rtol 1e-8, atol 1e-10 (tight enough to be within 1e-6 rad); (b) the
  best SciPy configuration, LSODA with scalar closed-form dynamics (the
  generated source run as plain Python) at the same tolerances. The
  baselines' Riccati solve is *not* timed (it is in ours);
* one controller step (feedback linearization + LQR gain + torque), compiled,
  against the package's Python controller;
* batch throughput, thumb + index, PID and LQR mixed, Monte Carlo over
  plant masses and inertias (10 % spread), on all cores, and on one core;
* peak memory (RSS) of a process running a 10 000-run batch that returns summary metrics.

Run::

    python benchmarks/bench_engine.py [--quick]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dataclasses import replace  # noqa: E402

from _common import Row, median_time, standalone  # noqa: E402

from smarthand.analysis.robustness import perturbed_runs  # noqa: E402
from smarthand.control import gains, lqr_riccati, make_controller  # noqa: E402
from smarthand.dynamics.codegen import compiled_dynamics, dynamics_parameters  # noqa: E402
from smarthand.dynamics.numeric import mass_matrix_and_bias  # noqa: E402
from smarthand.models import default_scenario, scenario_from_dict  # noqa: E402
from smarthand.simulation import scenario_reference, simulate_scenario  # noqa: E402
from smarthand.simulation.compiled import prepare_run, simulate_batch, simulate_compiled  # noqa: E402
from smarthand.simulation.compiled.kernel_module import kernels  # noqa: E402

BASELINE_RTOL = 1e-8
BASELINE_ATOL = 1e-10


def scipy_baseline(scenario, finger_name, reference, riccati, *, method, scalar, rtol, atol):
    """A user's closed-loop script: solve_ivp on the computed-torque loop with the package's building blocks."""
    setup = scenario.fingers[finger_name]
    finger, g = setup.finger, scenario.gravity
    n = finger.n_joints
    t_out = np.linspace(scenario.t0, scenario.tf, int(round((scenario.tf - scenario.t0) / scenario.dt_out)) + 1)
    y0 = np.concatenate([setup.initial_q, setup.initial_dq])
    if scalar:
        dyn = compiled_dynamics(n).py_func  # plain-Python scalar closed form
        p = dynamics_parameters(finger, g=g)
        M, N = np.empty((n, n)), np.empty(n)

        def rhs(t, y):
            q, dq = y[:n], y[n:]
            q_d, dq_d, ddq_d = reference(t)
            x = np.concatenate([q_d - q, dq_d - dq])
            dyn(q, dq, p, M, N)
            tau = M @ (ddq_d + riccati.K_at(t) @ x) + N
            return np.concatenate([dq, np.linalg.solve(M, tau - N)])
    else:

        def rhs(t, y):
            q, dq = y[:n], y[n:]
            q_d, dq_d, ddq_d = reference(t)
            u = -riccati.K_at(t) @ np.concatenate([q_d - q, dq_d - dq])
            M, N = mass_matrix_and_bias(finger, q, dq, g=g)
            tau = M @ (ddq_d - u) + N
            return np.concatenate([dq, np.linalg.solve(M, tau - N)])

    sol = solve_ivp(rhs, (scenario.t0, scenario.tf), y0, method=method, rtol=rtol, atol=atol, t_eval=t_out)
    return sol.y[:n].T, sol.nfev


def bench_single(quick: bool) -> tuple[list[Row], dict]:
    sc = default_scenario()
    finger = "index"
    ref = scenario_reference(sc, finger)
    ric = lqr_riccati(sc, finger)
    tight_sc = scenario_from_dict({"simulation": {"rtol": 1e-12, "atol": 1e-14}})
    print("  tight adaptive reference (DOP853, rtol 1e-12, atol 1e-14) ...", flush=True)
    tight = simulate_scenario(tight_sc, finger, "lqr", reference=ref).q
    reps = 5 if quick else 15

    def ours(dt):
        def go():
            gains._riccati.cache_clear()  # time the Riccati solve too
            return simulate_compiled(sc, finger, "lqr", reference=ref, dt=dt)

        return go

    out = {}
    for dt in (1e-3, 5e-3, 1e-2):
        t, _ = median_time(ours(dt), repeats=reps, warmup=2)
        err = float(np.max(np.abs(ours(dt)().q - tight)))
        out[dt] = (t, err)
        print(f"  compiled RK4 dt = {dt * 1e3:g} ms: {t * 1e3:.3f} ms, max |q - q_tight| = {err:.2e} rad", flush=True)

    def reused():  # the engine memoises the Riccati solution per weights: a second run of the scenario
        return simulate_compiled(sc, finger, "lqr", reference=ref, dt=1e-2)

    t10_memo, _ = median_time(reused, repeats=reps, warmup=2)
    print(f"  compiled RK4 dt = 10 ms, Riccati solution reused: {t10_memo * 1e3:.3f} ms", flush=True)
    prep = prepare_run(
        sc,
        finger,
        "lqr",
        dt=1e-3,
        reference=ref,
        ik=None,
        dt_out=None,
        sampling="stage",
        plant=None,
        plant_gravity=None,
        max_torque=1e3,
        conditions=None,
    )
    assert prep.kernels is kernels(prep.n, conditions=False)  # the paper's ideal case runs the ideal kernel
    full = replace(prep, kernels=kernels(prep.n, conditions=True))  # today's kernel with every condition compiled in
    t_loop, _ = median_time(prep.run, repeats=reps, warmup=1)
    t_full, _ = median_time(full.run, repeats=reps, warmup=1)
    same = all(np.array_equal(a, b) for a, b in zip(prep.run()[1:4], full.run()[1:4]))
    per_eval = t_loop / (4 * prep.grid.n_steps)
    per_full = t_full / (4 * prep.grid.n_steps)
    print(
        f"  compiled loop alone, dt = 1 ms: ideal kernel {t_loop * 1e3:.3f} ms ({per_eval * 1e9:.0f} ns per stage), "
        f"kernel with conditions {t_full * 1e3:.3f} ms ({per_full * 1e9:.0f} ns); bit-identical results: {same}"
    )
    base = {}
    for label, method, scalar, r in (("RK45, NumPy rhs", "RK45", False, 3), ("LSODA, scalar rhs", "LSODA", True, 5)):

        def go(method=method, scalar=scalar):
            return scipy_baseline(
                sc, finger, ref, ric, method=method, scalar=scalar, rtol=BASELINE_RTOL, atol=BASELINE_ATOL
            )

        t, _ = median_time(go, repeats=2 if quick else r, warmup=0)
        q, nfev = go()
        err = float(np.max(np.abs(q - tight)))
        base[label] = (t, err, nfev)
        print(f"  baseline {label} (rtol {BASELINE_RTOL:g}): {t * 1e3:.1f} ms, {nfev} rhs calls, error {err:.2e} rad")
    t1, e1 = out[1e-3]
    t5, e5 = out[5e-3]
    rk45, lsoda = base["RK45, NumPy rhs"], base["LSODA, scalar rhs"]
    rows = [
        Row(
            "single run, index, LQR, 20 s, RK4 1 ms (default), reference reused (Riccati solve included)",
            t1 * 1e3,
            "ms",
            "<= 2 ms; >= 50x RK45",
            met=t1 <= 2e-3 and rk45[0] / t1 >= 50,
            baseline_name="RK45 NumPy",
            baseline=rk45[0] * 1e3,
            note=f"error {e1:.1e} rad; loop alone {t_loop * 1e3:.2f} ms = {per_eval * 1e9:.0f} ns per stage x 80 000",
        ),
        Row(
            "single run, index, LQR, 20 s, RK4 1 ms, vs LSODA",
            t1 * 1e3,
            "ms",
            ">= 4x LSODA",
            met=lsoda[0] / t1 >= 4,
            baseline_name="LSODA scalar",
            baseline=lsoda[0] * 1e3,
            note=f"LSODA: {lsoda[2]} rhs calls, error {lsoda[1]:.1e} rad",
        ),
        Row(
            "single run, index, LQR, 20 s, RK4 5 ms, reference reused (Riccati solve included)",
            t5 * 1e3,
            "ms",
            "<= 2 ms; >= 50x RK45; >= 4x LSODA; <= 1e-6 rad",
            met=t5 <= 2e-3 and rk45[0] / t5 >= 50 and lsoda[0] / t5 >= 4 and e5 <= 1e-6,
            baseline_name="RK45 NumPy",
            baseline=rk45[0] * 1e3,
            note=f"error {e5:.1e} rad; {lsoda[0] / t5:.0f}x LSODA",
        ),
        Row(
            "single run, index, LQR, 20 s, RK4 10 ms, reference reused (Riccati solve included)",
            out[1e-2][0] * 1e3,
            "ms",
            "<= 2 ms; >= 50x RK45; >= 4x LSODA; <= 1e-6 rad",
            met=out[1e-2][0] <= 2e-3
            and rk45[0] / out[1e-2][0] >= 50
            and lsoda[0] / out[1e-2][0] >= 4
            and out[1e-2][1] <= 1e-6,
            baseline_name="RK45 NumPy",
            baseline=rk45[0] * 1e3,
            note=f"error {out[1e-2][1]:.1e} rad; {lsoda[0] / out[1e-2][0]:.0f}x LSODA",
        ),
        Row(
            "single run, index, LQR, 20 s, RK4 10 ms, reference and Riccati solution reused",
            t10_memo * 1e3,
            "ms",
            "<= 2 ms; >= 50x RK45; >= 4x LSODA; <= 1e-6 rad",
            met=t10_memo <= 2e-3 and rk45[0] / t10_memo >= 50 and lsoda[0] / t10_memo >= 4 and out[1e-2][1] <= 1e-6,
            baseline_name="RK45 NumPy",
            baseline=rk45[0] * 1e3,
            note=f"error {out[1e-2][1]:.1e} rad; {lsoda[0] / t10_memo:.0f}x LSODA; "
            f"with the Riccati solve: {out[1e-2][0] * 1e3:.2f} ms",
        ),
        Row(
            "compiled loop per RK4 stage, index, LQR, ideal conditions: ideal kernel vs kernel with conditions",
            per_eval * 1e9,
            "ns",
            "<= kernel with conditions; bit-identical",
            met=per_eval <= per_full and same,
            baseline_name="kernel with conditions",
            baseline=per_full * 1e9,
            note="the same run on both kernels in this process; before the conditions existed: 73 ns (docs)",
        ),
        Row(
            "joint-angle error vs tight adaptive reference, RK4 1 ms",
            e1,
            "rad",
            "<= 1e-6 rad",
            met=e1 <= 1e-6,
            baseline_name="RK45 rtol 1e-8",
            baseline=rk45[1],
            note="DOP853 rtol 1e-12 atol 1e-14 reference",
        ),
    ]
    return rows, {"lsoda_s": lsoda[0], "prep": prep, "scenario": sc, "reference": ref}


def bench_controller_step(ctx: dict, quick: bool) -> list[Row]:
    prep, sc = ctx["prep"], ctx["scenario"]
    k = prep.kernels
    n = prep.n
    R = np.array(prep.reference(1.0))  # t = 1 s: q_d, dq_d, ddq_d and the gain there
    Kt = prep.outer.gain_at([1.0]).reshape(1, -1)
    q = R[0] - 0.01
    dq = R[1] + 0.02
    z = np.zeros(n)
    reps = 200_000 if quick else 1_000_000
    k.torque_loop(10, q, dq, z, 0, R, Kt, prep.outer.K_I, prep.pm)

    def go():
        return k.torque_loop(reps, q, dq, z, 0, R, Kt, prep.outer.K_I, prep.pm)

    t, _ = median_time(go, repeats=5, warmup=1)
    per = t / reps
    ctrl = make_controller("lqr", sc, "index")
    ref_t = tuple(R)

    def py():
        for _ in range(500):
            ctrl.torque(1.0, q, dq, ref_t, z)

    tp, _ = median_time(py, repeats=5, warmup=1)
    tp /= 500
    print(f"  one controller step: compiled {per * 1e9:.0f} ns, Python controller {tp * 1e6:.1f} us")
    return [
        Row(
            "one controller step (feedback linearization + LQR gain + torque), compiled",
            per * 1e9,
            "ns",
            "<= 1 us",
            met=per <= 1e-6,
            baseline_name="Python controller",
            baseline=tp * 1e9,
            note="index finger; gain read from the precomputed schedule",
        )
    ]


def mixed_runs(scenario, count: int, *, seed: int = 0):
    per = count // 4
    runs = []
    for k, (f, c) in enumerate((("thumb", "pid"), ("thumb", "lqr"), ("index", "pid"), ("index", "lqr"))):
        runs += perturbed_runs(scenario, f, c, count=per, rel_std=0.1, rng=seed + k)
    return runs


def bench_batch(ctx: dict, quick: bool) -> list[Row]:
    import numba

    sc = ctx["scenario"]
    count = 400 if quick else 2000
    runs = mixed_runs(sc, count)
    rows = []
    cores = numba.config.NUMBA_NUM_THREADS
    steps = (
        (1e-3, "default step"),
        (2.5e-3, "largest step within 1e-6 rad on all four runs"),
        (5e-3, "LQR runs within 2e-8 rad, PID runs 1.5e-6 (index) and 4.4e-6 rad (thumb) off"),
    )
    for dt, why in steps:
        simulate_batch(runs[:8], dt=dt)
        rate = {}
        for workers, repeats in ((cores, 3), (1, 1)):
            t, _ = median_time(lambda w=workers, h=dt: simulate_batch(runs, dt=h, workers=w), repeats=repeats, warmup=0)
            rate[workers] = len(runs) / t
        print(
            f"  batch of {len(runs)} mixed Monte Carlo runs, dt = {dt * 1e3:g} ms: {rate[cores]:.0f} runs/s on "
            f"{cores} threads, {rate[1]:.0f} runs/s on 1",
            flush=True,
        )
        rows.append(
            Row(
                f"batch throughput, thumb + index, PID + LQR, Monte Carlo plants, RK4 {dt * 1e3:g} ms",
                rate[cores],
                "runs/s",
                ">= 1000 runs/s on 2 cores",
                met=rate[cores] >= 1000,
                baseline_name="LSODA scalar, serial",
                baseline=1.0 / ctx["lsoda_s"],
                higher_is_better=True,
                note=f"{why}; 1 thread: {rate[1]:.0f} runs/s ({rate[cores] / rate[1]:.2f}x from {cores} threads)",
            )
        )
    return rows


_MEMORY_SCRIPT = textwrap.dedent(
    """
    import json, resource, sys, time
    from smarthand.models import default_scenario
    from smarthand.analysis.robustness import perturbed_runs
    from smarthand.simulation.compiled import simulate_batch
    sc = default_scenario()
    count = int(sys.argv[1])
    runs = []
    for k, (f, c) in enumerate((("thumb", "pid"), ("thumb", "lqr"), ("index", "pid"), ("index", "lqr"))):
        runs += perturbed_runs(sc, f, c, count=max(1, count // 4), rel_std=0.1, rng=k)
    start = time.perf_counter()
    res = simulate_batch(runs)
    elapsed = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps({"runs": len(runs), "ok": int(res.success.sum()), "elapsed_s": elapsed, "peak_mib": peak}))
    """
)


def bench_memory(quick: bool) -> list[Row]:
    count = 2000 if quick else 10_000
    out = {}
    for label, n in (("baseline", 4), ("batch", count)):
        proc = subprocess.run(
            [sys.executable, "-c", _MEMORY_SCRIPT, str(n)], capture_output=True, text=True, check=True, env=os.environ
        )
        out[label] = json.loads(proc.stdout.strip().splitlines()[-1])
    b = out["batch"]
    print(
        f"  {b['runs']}-run batch: peak RSS {b['peak_mib']:.0f} MiB (process with a 4-run batch: "
        f"{out['baseline']['peak_mib']:.0f} MiB), {b['elapsed_s']:.1f} s = {b['runs'] / b['elapsed_s']:.0f} runs/s"
    )
    return [
        Row(
            f"peak memory, {b['runs']}-run batch returning summary metrics (RK4 1 ms)",
            b["peak_mib"],
            "MiB",
            "<= 1024 MiB",
            met=b["peak_mib"] <= 1024 and b["ok"] == b["runs"],
            baseline_name="same process, 4 runs",
            baseline=out["baseline"]["peak_mib"],
            note=f"peak RSS of the whole process; {b['runs'] / b['elapsed_s']:.0f} runs/s over this batch",
        )
    ]


def run(quick: bool = False) -> list[Row]:
    print("single closed-loop run")
    rows, ctx = bench_single(quick)
    print("controller step")
    rows += bench_controller_step(ctx, quick)
    print("batch throughput")
    rows += bench_batch(ctx, quick)
    print("memory")
    rows += bench_memory(quick)
    return rows


if __name__ == "__main__":
    standalone(__doc__, run, quick_help="fewer repeats and smaller batches")
