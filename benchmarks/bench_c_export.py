"""Benchmark the generated C controllers (issue 15): time per step, operations, sizes on the M4, the LQR table.

Figures, all measured in one run:

* ns per controller step on this machine: the generated C (``-O2``, timed in a C loop of 10^6 steps at a
  drifting state, no Python in the timing), float64 and float32, each controller, thumb and index; against
  the package's Python controller (``make_controller(...).torque``) and the compiled Numba torque of the
  engine (``kernels.torque_loop``: feedback linearization + gain read from the precomputed schedule);
* floating-point operations per step, counted in the generated code, and the estimated step time on a
  168 MHz Cortex-M4F under the stated cycle assumptions (`M4_CYCLES`);
* ``.text``/``.rodata``/``.data``/``.bss`` of each object for the Cortex-M4F (``arm-none-eabi-gcc -mcpu=cortex-m4
  -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16 -O2``), and what float64 pulls in from the run-time library
  (a minimal ``main`` linked against newlib); skipped without the toolchain;
* the LQR gain table against the exact K(t): nodes, bytes and error at each ``gain_tol``;
* the closed loop of the generated C in float32 against float64 (sampled at 1 kHz, 20 s): the float32 bound;
* finite-time table against infinite-time gain on the paper's runs (20 s) and at a 1 s closing time: the
  closed-loop difference, the tracking error, the memory and the time per step;
* the spatial fingers of the five-finger and anatomical hands: operations per step and M4 sizes.

Run::

    python benchmarks/bench_c_export.py [--quick]
"""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Row, median_time, standalone  # noqa: E402

from smarthand.control import make_controller  # noqa: E402
from smarthand.dynamics.codegen import compiled_dynamics, dynamics_parameters  # noqa: E402
from smarthand.export.c_build import (  # noqa: E402
    arm_toolchain,
    build_shared_library,
    cross_compile,
    host_step_time,
    link_for_m4,
    load_controller,
)
from smarthand.export.c_code import C_CONTROLLERS, PRECISIONS, export_c  # noqa: E402
from smarthand.export.gain_table import gain_schedule_table, schedule_error  # noqa: E402
from smarthand.models import default_scenario  # noqa: E402
from smarthand.simulation import scenario_reference  # noqa: E402
from smarthand.simulation.compiled import prepare_run  # noqa: E402
from smarthand.simulation.metrics import tracking_metrics  # noqa: E402

FINGERS = ("thumb", "index")
#: Cycle assumptions of the 168 MHz Cortex-M4F estimate. float32 (FPv4-SP, hard float): an add or multiply
#: issues in 1 cycle, and on average one load or store (1-2 cycles) goes with each: 2 cycles per add/mul; VDIV
#: 14 cycles; newlib's sinf/cosf about 100 cycles each (range reduction and polynomial). float64 (software,
#: libgcc's __aeabi_d*): about 60 cycles per add, 50 per multiply, 200 per divide; newlib's sin/cos about 1000
#: cycles each. Flash wait states and interrupts are not counted.
M4_CYCLES = {
    "float32": {"add": 2, "mul": 2, "div": 14, "trig": 100},
    "float64": {"add": 60, "mul": 50, "div": 200, "trig": 1000},
}
M4_HZ = 168e6
DT = 1e-3


def m4_estimate_us(ops, precision: str) -> float:
    """Estimated step time [us] on the 168 MHz M4 from the operation count and `M4_CYCLES`."""
    c = M4_CYCLES[precision]
    cycles = c["add"] * ops.add + c["mul"] * ops.mul + c["div"] * ops.div + c["trig"] * ops.trig
    return cycles / M4_HZ * 1e6


def sampled_loop(scenario, finger_name, controller):
    """The C `controller` (a `CController`) sampled every `DT`, torque held, plant by one RK4 step a period."""
    setup = scenario.fingers[finger_name]
    n = setup.finger.n_joints
    steps = int(round((scenario.tf - scenario.t0) / DT))
    ts = scenario.t0 + DT * np.arange(steps + 1)
    qd, dqd, ddqd = scenario_reference(scenario, finger_name)(ts)
    mab = compiled_dynamics(n).mass_matrix_and_bias
    p = dynamics_parameters(setup.finger, g=scenario.gravity)
    M, N = np.empty((n, n)), np.empty(n)

    def f(q, dq, tau):
        mab(q, dq, p, M, N)
        return dq, np.linalg.solve(M, tau - N)

    q, dq = np.array(setup.initial_q, dtype=float), np.array(setup.initial_dq, dtype=float)
    Q, TAU = np.empty((steps + 1, n)), np.empty((steps + 1, n))
    controller.init()
    for k in range(steps + 1):
        Q[k] = q
        tau = controller.step(ts[k], DT, q, dq, qd[k], dqd[k], ddqd[k])
        TAU[k] = tau
        if k == steps:
            break
        k1 = f(q, dq, tau)
        k2 = f(q + 0.5 * DT * k1[0], dq + 0.5 * DT * k1[1], tau)
        k3 = f(q + 0.5 * DT * k2[0], dq + 0.5 * DT * k2[1], tau)
        k4 = f(q + DT * k3[0], dq + DT * k3[1], tau)
        q = q + (DT / 6.0) * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        dq = dq + (DT / 6.0) * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return ts, Q, qd - Q, TAU


def numba_step_ns(prep, reps: int) -> float:
    """ns per call of the engine's compiled torque (``kernels.torque_loop``) at t = 1 s, as bench_engine times it."""
    k, n = prep.kernels, prep.n
    R = np.array(prep.reference(1.0))
    q = R[0] - 0.01
    dq = R[1] + 0.02
    z = np.zeros(n)
    args = (q, dq, z, 0, R, prep.outer.gain_at([1.0]).reshape(1, -1), prep.outer.K_I, prep.pm)
    k.torque_loop(10, *args)
    t, _ = median_time(lambda: k.torque_loop(reps, *args), repeats=5)
    return t / reps * 1e9


def python_step_ns(law, q, dq, ref_t) -> float:
    """ns per call of a Python law's ``torque`` at t = 1 s."""
    z = np.zeros(law.n_internal)
    t, _ = median_time(lambda: [law.torque(1.0, q, dq, ref_t, z) for _ in range(200)], repeats=5)
    return t / 200 * 1e9


def bench_steps(sc, work: Path, quick: bool) -> list[Row]:
    reps = 200_000 if quick else 1_000_000
    rows = []
    for finger in FINGERS:
        # the Numba torque of the engine, and the Python controller, at t = 1 s
        prep = prepare_run(
            sc,
            finger,
            "lqr",
            dt=1e-3,
            reference=None,
            ik=None,
            dt_out=None,
            sampling="stage",
            plant=None,
            plant_gravity=None,
            max_torque=1e3,
            conditions=None,
            dt_initial=None,
        )
        numba_ns = numba_step_ns(prep, reps)
        ref_t = tuple(np.array(prep.reference(1.0)))
        q = ref_t[0] - 0.01
        dq = ref_t[1] + 0.02
        for controller in C_CONTROLLERS:
            py_ns = python_step_ns(make_controller(controller, sc, finger), q, dq, ref_t)
            for precision in PRECISIONS:
                ex = export_c(sc, finger, controller, precision=precision)
                c_ns = min(host_step_time(ex, work / "timing", reps=reps) for _ in range(3))
                est = m4_estimate_us(ex.operations, precision)
                print(
                    f"  {finger} {controller} {precision}: C {c_ns:.0f} ns, Python {py_ns / 1e3:.1f} us, "
                    f"Numba (lqr, gain from schedule) {numba_ns:.0f} ns; {ex.operations.flops} flops, "
                    f"{ex.operations.trig} sin/cos -> M4 168 MHz ~{est:.1f} us"
                )
                rows.append(
                    Row(
                        f"one step, {finger}, {controller}, C {precision} (host)",
                        c_ns,
                        "ns",
                        baseline_name="Python controller",
                        baseline=py_ns,
                        note=f"Numba torque (lqr, schedule read) {numba_ns:.0f} ns; {ex.operations.flops} flops "
                        f"+ {ex.operations.trig} sin/cos; M4F 168 MHz estimate {est:.2f} us",
                    )
                )
    return rows


def bench_sizes(sc, work: Path) -> list[Row]:
    if arm_toolchain() is None:
        print(
            "  (no arm-none-eabi toolchain: sizes skipped; apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"
        )
        return []
    rows = []
    print("  finger controller precision: .text .rodata .data .bss [bytes]")
    for finger in FINGERS:
        for controller in C_CONTROLLERS:
            for precision in PRECISIONS:
                ex = export_c(sc, finger, controller, precision=precision)
                s = cross_compile(ex, work / "m4")
                print(f"  {finger} {controller} {precision}: {s.text} {s.rodata} {s.data} {s.bss}")
                rows.append(
                    Row(
                        f"M4 object, {finger}, {controller}, {precision}: .text + .rodata",
                        s.text + s.rodata,
                        "B",
                        note=f".text {s.text}, .rodata {s.rodata}, .data {s.data}, .bss {s.bss}",
                    )  # fmt: skip
                )
        d = link_for_m4(export_c(sc, finger, "lqr_inf"), work / "link64")
        f = link_for_m4(export_c(sc, finger, "lqr_inf", precision="float32"), work / "link32")
        soft = [(k, v) for k, v in d.library_bytes if "__aeabi_d" in k or "df" in k]
        libm64 = sum(v for k, v in d.library_bytes if (k, v) not in soft)
        libm32 = sum(v for k, v in f.library_bytes)
        print(
            f"  {finger} lqr_inf linked with a minimal main: float64 .text {d.sizes.text} B, float32 {f.sizes.text} B"
        )
        print(f"    float64 calls {list(d.undefined)}; float32 calls {list(f.undefined)}")
        print(f"    software double routines: {d.soft_double_bytes} B: {soft}")
        print(f"    the rest (libm's sin/cos and what they need, newlib's start-up): float64 {libm64} B, "
              f"float32 {libm32} B")  # fmt: skip
        rows.append(
            Row(
                f"M4 image (minimal main + lqr_inf), {finger}, float64 .text",
                d.sizes.text,
                "B",
                baseline_name="float32",
                baseline=f.sizes.text,
                note=f"software doubles {d.soft_double_bytes} B ({', '.join(d.undefined)})",
            )
        )
    return rows


def bench_table(sc) -> list[Row]:
    rows = []
    for finger in FINGERS:
        for tol in (None, 1e-9, 1e-6, 1e-4):
            table = gain_schedule_table(sc, finger, tol=tol)
            err = schedule_error(sc, finger, table, samples=4001)
            ex = export_c(sc, finger, "lqr", gain_tol=tol)
            print(
                f"  {finger} gain_tol {tol}: {err.nodes} nodes, {ex.table_bytes} B float64 "
                f"({ex.table_bytes // 2} B float32); max |K - K_exact| = {err.max_rel:.2e} of max|K| at t = "
                f"{err.worst_time:.3f} s"
            )
            rows.append(
                Row(
                    f"LQR table, {finger}, gain_tol {tol}: nodes",
                    err.nodes,
                    "",
                    note=f"{ex.table_bytes} B float64, {ex.table_bytes // 2} B float32; error {err.max_rel:.2e}",
                )  # fmt: skip
            )
    return rows


def bench_float32(sc, work: Path, quick: bool) -> list[Row]:
    worst = (0.0, "")
    worst_tau = 0.0
    for finger in FINGERS if not quick else ("index",):
        for controller in C_CONTROLLERS:
            runs = {}
            for precision in PRECISIONS:
                ex = export_c(sc, finger, controller, precision=precision)
                c = load_controller(build_shared_library(ex, work / f"lib_{finger}_{controller}_{precision}"), ex)
                runs[precision] = sampled_loop(sc, finger, c)
            t, q64, e64, tau64 = runs["float64"]
            _, q32, e32, tau32 = runs["float32"]
            dq = float(np.max(np.abs(q32 - q64)))
            dtau = float(np.max(np.abs(tau32 - tau64)) / np.max(np.abs(tau64)))
            os32 = tracking_metrics(t, e32, tau32).overshoot_pct
            os64 = tracking_metrics(t, e64, tau64).overshoot_pct
            print(
                f"  {finger} {controller}: float32 closed loop {dq:.2e} rad from float64, torque {dtau:.2e} "
                f"relative; overshoot float32 {np.round(os32, 4).tolist()} %, float64 {np.round(os64, 4).tolist()} %"
            )
            if dq > worst[0]:
                worst = (dq, f"{finger} {controller}")
            worst_tau = max(worst_tau, dtau)
    return [
        Row(
            "float32 closed loop vs float64, 1 kHz, 20 s, max |dq|",
            worst[0],
            "rad",
            note=f"worst: {worst[1]}; torque at most {worst_tau:.2e} of its largest",
        )  # fmt: skip
    ]


def bench_finite_vs_infinite(sc, work: Path) -> list[Row]:
    rows = []
    for label, scenario in (("paper, 20 s", sc), ("1 s closing", replace(sc, tf=1.0))):
        for finger in FINGERS:
            runs = {}
            for name, controller, tol in (
                ("lqr", "lqr", None),
                ("lqr 1e-6", "lqr", 1e-6),
                ("lqr_inf", "lqr_inf", None),
            ):
                ex = export_c(scenario, finger, controller, precision="float32", gain_tol=tol)
                c = load_controller(build_shared_library(ex, work / f"fvi_{label[:5]}_{finger}_{name}"), ex)
                runs[name] = (sampled_loop(scenario, finger, c), ex)
            (t, q_l, e_l, tau_l), ex_l = runs["lqr"]
            (_, q_t, e_t, tau_t), ex_t = runs["lqr 1e-6"]
            (_, q_i, e_i, tau_i), _ = runs["lqr_inf"]
            m_l, m_i = tracking_metrics(t, e_l, tau_l), tracking_metrics(t, e_i, tau_i)
            diff = float(np.max(np.abs(q_l - q_i)))
            thin = float(np.max(np.abs(q_t - q_l)))
            print(
                f"  {label}, {finger} (float32 C, 1 kHz): max |q_lqr - q_lqr_inf| = {diff:.3e} rad; "
                f"RMS error lqr {np.round(m_l.rms_error_rad, 6).tolist()}, lqr_inf "
                f"{np.round(m_i.rms_error_rad, 6).tolist()} rad; final error lqr "
                f"{np.round(m_l.final_error_rad, 6).tolist()}, lqr_inf {np.round(m_i.final_error_rad, 6).tolist()}; "
                f"table {ex_l.table_nodes} nodes {ex_l.table_bytes} B (1e-6: {ex_t.table_nodes} nodes "
                f"{ex_t.table_bytes} B, {thin:.1e} rad from the full table)"
            )
            rows.append(
                Row(
                    f"finite vs infinite LQR, {label}, {finger}: max |q_lqr - q_lqr_inf|",
                    diff,
                    "rad",
                    note=f"table {ex_l.table_nodes} nodes, {ex_l.table_bytes} B float32; at gain_tol 1e-6 "
                    f"{ex_t.table_nodes} nodes, {ex_t.table_bytes} B ({thin:.1e} rad from the full table)",
                )  # fmt: skip
            )
    return rows


def bench_spatial(work: Path) -> list[Row]:
    """The spatial fingers of the hand presets: operations per step and, with the toolchain, sizes on the M4."""
    from smarthand.export.c_code import export_hand_c

    rows = []
    for preset, fingers in (("five-finger", ("thumb", "index", "middle")), ("anatomical", ("thumb", "index"))):
        for finger in fingers:
            for controller in ("lqr_inf", "lqr"):
                ex = export_hand_c(preset, finger, controller, precision="float32")
                ops = ex.operations
                sizes = ""
                if arm_toolchain() is not None:
                    s = cross_compile(ex, work / "m4_spatial")
                    sizes = f"; M4 float32 .text {s.text} B, .rodata {s.rodata} B"
                est = m4_estimate_us(ops, "float32")
                print(
                    f"  {preset} {finger} ({ex.n} joints) {controller}: {ops.flops} flops, {ops.trig} sin/cos, "
                    f"M4F ~{est:.1f} us{sizes}"
                )
                rows.append(
                    Row(
                        f"spatial {preset} {finger} {controller} float32: flops per step",
                        ops.flops,
                        "",
                        note=f"M4F 168 MHz estimate {est:.1f} us{sizes}",
                    )  # fmt: skip
                )
    return rows


def run(quick: bool = False) -> list[Row]:
    sc = default_scenario()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        print("== one step on this machine: C vs Python vs Numba; operations and the M4 estimate")
        rows = bench_steps(sc, work, quick)
        print("== sizes on the Cortex-M4F")
        rows += bench_sizes(sc, work)
        print("== the LQR gain table against the exact K(t)")
        rows += bench_table(sc)
        print("== float32 against float64, closed loop")
        rows += bench_float32(sc, work, quick)
        print("== finite-time table against infinite-time gain")
        rows += bench_finite_vs_infinite(sc, work)
        print("== the spatial fingers of the hand presets")
        rows += bench_spatial(work)
    return rows


if __name__ == "__main__":
    standalone(__doc__, run, quick_help="fewer repeats; float32 loops of the index finger only")
