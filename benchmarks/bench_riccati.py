"""Benchmark the fast Riccati solver (6 states, 20 s horizon) against `solve_ivp`, measured in the same run.

* `smarthand.control.riccati_fast.solve_riccati_fast` on the paper's index
  finger (6 states, 20 s, indefinite Q as in the paper), median of repeats;
  its P(t0) against a tight reference (`solve_ivp` DOP853, rtol 1e-13, atol 1e-14);
* baselines: the package's adaptive route `solve_differential_riccati`
  (`solve_ivp` DOP853, rtol 1e-12, with dense output) and the tight reference itself;
* the gain schedule on the compiled engine's grid (every RK4 stage time at
  1 ms: 40 001 times), against sampling the adaptive route's dense output there.

Run::

    python benchmarks/bench_riccati.py [--quick]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Row, median_time, standalone  # noqa: E402

from smarthand.control import error_dynamics, solve_differential_riccati  # noqa: E402
from smarthand.control.riccati_fast import solve_riccati_fast  # noqa: E402
from smarthand.models import default_scenario  # noqa: E402
from smarthand.simulation.compiled import step_grid  # noqa: E402


def tight(A, B, Q, R, F, t0, tf):
    s = A.shape[0]
    S = B @ np.linalg.solve(R, B.T)

    def rhs(_t, y):
        P = y.reshape(s, s)
        PA = P @ A
        return (-(PA + PA.T) - Q + P @ S @ P).ravel()

    return solve_ivp(rhs, (tf, t0), F.ravel(), method="DOP853", rtol=1e-13, atol=1e-14)


def run(quick: bool = False) -> list[Row]:
    sc = default_scenario()
    w = sc.lqr["index"]
    A, B = error_dynamics(3)
    args = (A, B, w.Q, w.R, w.F, sc.t0, sc.tf)
    t_fast, _ = median_time(lambda: solve_riccati_fast(*args), repeats=20 if quick else 100, warmup=2)
    sol = solve_riccati_fast(*args)
    t_ivp, _ = median_time(lambda: solve_differential_riccati(*args), repeats=3 if quick else 10, warmup=1)
    t_tight, _ = median_time(lambda: tight(*args), repeats=3 if quick else 5, warmup=0)
    ref = tight(*args)
    P0 = ref.y[:, -1].reshape(6, 6)
    err = float(np.max(np.abs(sol.P[0] - P0)) / np.max(np.abs(P0)))
    ivp = solve_differential_riccati(*args)
    err_ivp = float(np.max(np.abs(ivp.P[0] - P0)) / np.max(np.abs(P0)))
    print(
        f"  fast Riccati: {t_fast * 1e3:.3f} ms ({len(sol.t)} exact nodes), P(t0) error {err:.1e}; "
        f"solve_ivp DOP853 rtol 1e-12: {t_ivp * 1e3:.1f} ms (error {err_ivp:.1e}); rtol 1e-13: {t_tight * 1e3:.1f} ms"
    )
    grid = step_grid(sc.t0, sc.tf, dt=1e-3, dt_out=sc.dt_out).stage_times
    t_sched, _ = median_time(lambda: sol.gain_schedule(grid), repeats=5 if quick else 20, warmup=1)
    t_dense, _ = median_time(lambda: ivp.K_at(grid), repeats=3, warmup=1)
    print(
        f"  gain schedule on {len(grid)} stage times: {t_sched * 1e3:.2f} ms; "
        f"adaptive dense output there: {t_dense * 1e3:.1f} ms"
    )
    return [
        Row(
            "Riccati solve, 6 states, 20 s horizon",
            t_fast * 1e3,
            "ms",
            "<= 2 ms; P(t0) within 1e-9",
            met=t_fast <= 2e-3 and err <= 1e-9,
            baseline_name="solve_ivp DOP853 rtol 1e-12",
            baseline=t_ivp * 1e3,
            note=f"P(t0) error {err:.1e} (solve_ivp rtol 1e-12: {err_ivp:.1e}); {len(sol.t)} exact nodes; "
            f"tight reference rtol 1e-13 takes {t_tight * 1e3:.0f} ms",
        ),
        Row(
            f"LQR gain schedule on the RK4 1 ms stage grid ({len(grid)} times)",
            t_sched * 1e3,
            "ms",
            "",
            baseline_name="adaptive dense output",
            baseline=t_dense * 1e3,
            note="quintic Hermite between exact nodes, compiled",
        ),
    ]


if __name__ == "__main__":
    standalone(__doc__, run, quick_help="fewer repeats")
