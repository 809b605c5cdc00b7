"""Benchmark the spatial hand (issue 13, "Performance"): dynamics per evaluation, and a 20-joint hand end to end.

Rows (medians of repeats after warm-up; compilation is excluded by the warm-up; the repeats of smarthand and of
its baselines are interleaved, so that all see the same load of the shared machine):

* **M(q) and b(q, dq) = C dq + G of a four-joint finger**, the anatomical hand's ring finger (MCP abduction,
  MCP flexion, PIP, DIP; the DIP's coupling to the PIP is ignored here: all four joints are free coordinates,
  q in R^4, a 4 x 4 M), per evaluation:

  - smarthand's engine dynamics, ``compiled_spatial_dynamics(4).mass_matrix_and_bias(q, dq, p, M, N)`` (the
    traced straight-line code the compiled engine calls), and the loop kernels
    ``spatial_kernels().mass_matrix_and_bias_kernel``, each called from a ``numba.njit`` loop over a table of
    (q, dq) samples, as the engine calls them (no Python in the timing);
  - the baseline, Pinocchio's C++ ``pinocchio::crba`` + ``pinocchio::nonLinearEffects`` on the model that
    ``pinocchio::urdf::buildModel`` builds from the URDF smarthand exports (``finger_to_urdf``, mimic off),
    timed in C++ with ``std::chrono`` over the same samples (``benchmarks/pinocchio_dynamics.cpp``, compiled
    here with ``g++ -std=c++17 -O2`` against the headers and libraries of the installed ``pin`` wheel, Eigen from
    ``cmeel-eigen`` and URDF headers from ``cmeel-urdfdom-headers``). Two builds: the algorithms as the wheel's
    ``libpinocchio_default.so`` instantiates them (``PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION``, the wheel's own
    compiler flags), and instantiated from the headers in the program itself at ``-O2``; the faster is the
    baseline. The program prints M and b at every sample, and they are checked against smarthand's
    (<= 1e-10 relative), so both sides do the same work;
  - Pinocchio's Python bindings, ``pin.crba`` + ``pin.nonLinearEffects``, in a Python loop.

* **The anatomical hand, 20 joints, end to end**: from ``load_scenario(None, preset="anatomical")`` with the
  every memo of the preparation emptied before every repeat (``_common.forget_preparation``, as ``bench_user.py``
  does: the call pays for the inverse kinematics along the paths and the Riccati solve; the compiled code is
  loaded from the on-disk cache), all five fingers under the finite-time LQR, 20 s, the default RK4 1 ms:
  (a) one ``simulate_batch``, (b) five ``simulate_compiled`` calls; with a breakdown (scenario, reference,
  Riccati, loop, other). The baseline, written as a user would, per finger, end to end as well: the
  joint reference (`user_reference`: the paper's cubic written out, ``scipy.optimize.least_squares`` per node
  on Pinocchio's fingertip position, bounded by the limits and warm-started, the rates from Pinocchio's frame
  Jacobian and classical acceleration, cubic Hermite splines), the DRE solved by ``solve_ivp`` backwards (RK45,
  rtol 1e-8, atol 1e-10, dense output), tau = M(q)(ddq_d - u) + b by ``pin.crba`` / ``pin.nonLinearEffects``
  on the exported URDF, the plant ``ddq = M^-1 (tau - b)`` by ``solve_ivp`` LSODA at rtol 1e-8, atol 1e-10;
  its largest joint-angle difference from smarthand's result is printed. A third row compares with the same
  baseline borrowing smarthand's reference (not end to end: the user's IK left out), and says so.

Run::

    python benchmarks/bench_hand.py [--quick]
"""

from __future__ import annotations

import cProfile
import hashlib
import os
import pstats
import re
import statistics
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import Row, fmt, forget_preparation, machine, markdown_table, median_time, steal_fraction  # noqa: E402

from smarthand.control import lqr_riccati  # noqa: E402
from smarthand.models import load_scenario  # noqa: E402
from smarthand.models.urdf import finger_to_urdf  # noqa: E402
from smarthand.simulation import scenario_reference  # noqa: E402
from smarthand.simulation.compiled import BatchRun, simulate_batch, simulate_compiled  # noqa: E402

PRESET = "anatomical"
FINGER = "ring"  # the four-joint finger of the dynamics rows
SAMPLES = 100  # (q, dq) samples the timing loops cycle through
CXX = os.environ.get("CXX", "g++")
CXX_FLAGS = ("-std=c++17", "-O2", "-DNDEBUG")
SOURCE = HERE / "pinocchio_dynamics.cpp"
AGREEMENT = 1e-10  # relative: smarthand's M, b against the C++ program's


def _relative(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300))


# --- Pinocchio in C++ ---------------------------------------------------------------------------------------


def _cmeel_prefix() -> Path | None:
    try:
        import pinocchio
    except ImportError:
        return None
    for parent in Path(pinocchio.__file__).resolve().parents:
        if parent.name == "cmeel.prefix":
            return parent
    return None


def _definitions(prefix: Path, targets: tuple[str, ...]) -> list[str]:
    """The compile definitions the wheel's CMake targets export (generator expressions left out)."""
    path = prefix / "lib" / "cmake" / "pinocchio" / "pinocchioTargets.cmake"
    text = path.read_text(encoding="utf-8")
    out: list[str] = []
    for target in targets:
        block = re.search(
            rf"set_target_properties\(pinocchio::{target} PROPERTIES(.*?)\n\)", text, flags=re.S
        )  # fmt: skip
        if block is None:
            continue
        found = re.search(r'INTERFACE_COMPILE_DEFINITIONS "([^"]*)"', block.group(1))
        if found:
            out += [d for d in found.group(1).split(";") if d and not d.startswith("$<") and d not in out]
    return out


def build_pinocchio_programs() -> tuple[dict[str, Path], str]:
    """Compile `SOURCE` twice (wheel-instantiated algorithms; header-instantiated at -O2); programs and a note.

    Returns the programs that built, by label, and a line saying what was used or why a build is missing.
    The executables are kept in a temporary directory keyed by the source, flags and versions.
    """
    prefix = _cmeel_prefix()
    if prefix is None:
        return {}, "no C++ row: Pinocchio (the `pin` wheel) is not installed"
    include = prefix / "include"
    eigen = next((p for p in (include / "eigen3", Path("/usr/include/eigen3")) if (p / "Eigen").is_dir()), None)
    urdf_headers = next(
        (p for p in (include / "urdfdom_headers", include, Path("/usr/include")) if (p / "urdf_model").is_dir()), None
    )  # fmt: skip
    if eigen is None:
        return {}, "no C++ row: Eigen headers not found (pip install cmeel-eigen, or apt-get install libeigen3-dev)"
    if urdf_headers is None:
        return {}, "no C++ row: urdfdom headers not found (pip install cmeel-urdfdom-headers)"
    headers = _definitions(prefix, ("pinocchio_headers",))
    parsers = [
        d for d in _definitions(prefix, ("pinocchio_parsers",)) if d != "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"
    ]
    variants = {
        "wheel's libpinocchio_default.so": ["-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"],
        "header-instantiated, -O2": [],
    }
    lib = prefix / "lib"
    common = [
        *CXX_FLAGS, *(f"-D{d}" for d in headers + parsers),
        f"-I{include}", f"-I{include / 'pinocchio' / 'deprecated'}", f"-I{eigen}", f"-I{urdf_headers}",
        f"-I{include / 'urdfdom'}",
    ]  # fmt: skip
    link = [f"-L{lib}", f"-Wl,-rpath,{lib}", "-lpinocchio_parsers", "-lpinocchio_default", "-lurdfdom_model"]
    versions = {d: metadata.version(d) for d in ("pin", "cmeel-eigen", "cmeel-urdfdom-headers") if _has(d)}
    try:
        compiler = subprocess.run([CXX, "--version"], capture_output=True, text=True, check=True).stdout.splitlines()[0]
    except (OSError, subprocess.CalledProcessError) as exc:
        return {}, f"no C++ row: no C++ compiler ({CXX}: {exc})"
    key = hashlib.sha256(
        (SOURCE.read_text(encoding="utf-8") + repr(common) + repr(link) + repr(versions) + compiler).encode()
    ).hexdigest()[:16]
    build = Path(tempfile.gettempdir()) / f"smarthand-bench-hand-{key}"
    build.mkdir(exist_ok=True)
    procs = {}
    for label, extra in variants.items():
        exe = build / ("pinocchio_dynamics_" + ("lib" if extra else "hdr"))
        if not exe.exists():
            cmd = [CXX, *common, *extra, str(SOURCE), "-o", str(exe) + ".tmp", *link]
            procs[label] = (exe, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
        else:
            procs[label] = (exe, None)
    programs, failures = {}, []
    for label, (exe, proc) in procs.items():
        if proc is not None:
            out, _ = proc.communicate()
            if proc.returncode != 0:
                first = next((line for line in out.splitlines() if "error" in line), out.strip()[:200])
                failures.append(f"{label}: compilation failed ({first})")
                continue
            os.replace(str(exe) + ".tmp", exe)
        programs[label] = exe
    note = (
        f"{compiler}; {' '.join(CXX_FLAGS)}; " + ", ".join(f"{d} {v}" for d, v in versions.items())
        + (f"; {'; '.join(failures)}" if failures else "")
    )  # fmt: skip
    return programs, note


def _has(dist: str) -> bool:
    try:
        metadata.version(dist)
    except metadata.PackageNotFoundError:
        return False
    return True


def run_pinocchio_program(exe: Path, urdf: Path, g, q, dq, evaluations: int, repeats: int):
    """Run the C++ program: its M and b at every sample, and its ns per evaluation of each repeat."""
    states = "\n".join(" ".join(repr(float(x)) for x in np.concatenate([a, b])) for a, b in zip(q, dq))
    proc = subprocess.run(
        [str(exe), str(urdf), *(repr(float(x)) for x in g), str(evaluations), str(repeats)],
        input=states, capture_output=True, text=True, check=True,
    )  # fmt: skip
    lines = proc.stdout.splitlines()
    n = q.shape[1]
    Ms = np.array([np.array(line.split()[1:], dtype=float).reshape(n, n) for line in lines if line.startswith("M ")])
    bs = np.array([np.array(line.split()[1:], dtype=float) for line in lines if line.startswith("b ")])
    ns = [float(line.split()[1]) for line in lines if line.startswith("ns_per_evaluation")]
    return Ms, bs, ns


# --- smarthand's compiled dynamics, from compiled loops ---------------------------------------------------


def _timing_loops():
    """Numba loops that call the engine's dynamics `reps` times over a table of samples (built on first use)."""
    import numba

    from smarthand.dynamics.spatial import spatial_kernels
    from smarthand.dynamics.spatial_codegen import compiled_spatial_dynamics

    traced = compiled_spatial_dynamics(4).mass_matrix_and_bias
    kernel = spatial_kernels().mass_matrix_and_bias_kernel

    @numba.njit
    def loop_traced(reps, Q, DQ, p, M, N):  # pragma: no cover - compiled
        s = 0.0
        k = 0
        for _ in range(reps):
            traced(Q[k], DQ[k], p, M, N)
            s += M[0, 0] + N[0]
            k += 1
            if k == Q.shape[0]:
                k = 0
        return s

    @numba.njit
    def loop_kernel(reps, R, T, A, m, h, J, Q, DQ, g, M, N):  # pragma: no cover - compiled
        s = 0.0
        k = 0
        for _ in range(reps):
            kernel(R, T, A, m, h, J, Q[k], DQ[k], g, M, N)
            s += M[0, 0] + N[0]
            k += 1
            if k == Q.shape[0]:
                k = 0
        return s

    return traced, loop_traced, loop_kernel


def bench_dynamics(quick: bool) -> list[Row]:
    import pinocchio as pin

    from smarthand.dynamics.spatial import spatial_kernels, spatial_model
    from smarthand.dynamics.spatial_codegen import spatial_parameters

    sc = load_scenario(None, preset=PRESET)
    f = sc.fingers[FINGER].finger
    g = np.ascontiguousarray(sc.gravity_vector(FINGER), dtype=float)
    n = f.n_joints
    rng = np.random.default_rng(13)
    lower, upper = f.limits_array.T
    Q = rng.uniform(lower, upper, (SAMPLES, n))
    DQ = rng.uniform(-3.0, 3.0, (SAMPLES, n))
    p = spatial_parameters(f, g)
    arrays = spatial_model(f).arrays
    M, N = np.empty((n, n)), np.empty(n)
    evaluations = 100_000 if quick else 1_000_000
    calls = 5_000 if quick else 20_000  # Python-binding calls per repeat
    repeats = 3 if quick else 9

    start = time.perf_counter()
    traced, loop_traced, loop_kernel = _timing_loops()
    loop_traced(10, Q, DQ, p, M, N)
    loop_kernel(10, *arrays, Q, DQ, g, M, N)
    warm = time.perf_counter() - start

    # what each side computes, at every sample
    ours_M, ours_b = np.empty((SAMPLES, n, n)), np.empty((SAMPLES, n))
    kern_M, kern_b = np.empty((SAMPLES, n, n)), np.empty((SAMPLES, n))
    for k in range(SAMPLES):
        traced(Q[k], DQ[k], p, ours_M[k], ours_b[k])
        spatial_kernels().mass_matrix_and_bias_kernel(*arrays, Q[k], DQ[k], g, kern_M[k], kern_b[k])

    rows = []
    programs, note = build_pinocchio_programs()
    with tempfile.TemporaryDirectory() as tmp:
        urdf = Path(tmp) / f"{FINGER}.urdf"
        urdf.write_text(finger_to_urdf(f), encoding="utf-8")
        model = pin.buildModelFromUrdf(str(urdf))  # mimic off: 4 free joints
        model.gravity.linear = g
        data = model.createData()
        assert model.nq == n, model.nq
        M_py = np.array([pin.crba(model, data, q).copy() for q in Q])
        M_py = np.triu(M_py) + np.transpose(np.triu(M_py, 1), (0, 2, 1))
        b_py = np.array([pin.nonLinearEffects(model, data, q, v).copy() for q, v in zip(Q, DQ)])

        def py_loop(reps):
            k = 0
            for _ in range(reps):
                pin.crba(model, data, Q[k])
                pin.nonLinearEffects(model, data, Q[k], DQ[k])
                k = k + 1 if k + 1 < SAMPLES else 0

        def ns_of(fn, count):
            t = time.perf_counter()
            fn(count)
            return (time.perf_counter() - t) / count * 1e9

        timers = {
            "traced": (lambda r: loop_traced(r, Q, DQ, p, M, N), evaluations),
            "kernels": (lambda r: loop_kernel(r, *arrays, Q, DQ, g, M, N), evaluations),
            "python": (py_loop, calls),
        }
        for fn, count in timers.values():
            fn(count // 10)  # warm-up
        times: dict[str, list[float]] = {k: [] for k in (*timers, *programs)}
        errors: dict[str, tuple[float, float]] = {}
        failed = []
        # the repeats interleave every contender, so that all see the same load of the shared machine
        for _ in range(repeats):
            for label, (fn, count) in timers.items():
                times[label].append(ns_of(fn, count))
            for label, exe in programs.items():
                if label in failed:
                    continue
                try:
                    Ms, bs, ns = run_pinocchio_program(exe, urdf, g, Q, DQ, evaluations, 1)
                except (OSError, subprocess.CalledProcessError) as exc:
                    note += f"; {label}: the run failed ({exc})"
                    failed.append(label)
                    continue
                times[label] += ns
                errors[label] = (_relative(ours_M, Ms), _relative(ours_b, bs))
    med = {k: statistics.median(v) for k, v in times.items() if v}
    low = {k: min(v) for k, v in times.items() if v}

    def spread(k):
        return f"median {med[k]:.0f} ns, min {low[k]:.0f} (repeats {', '.join(f'{x:.0f}' for x in times[k])})"

    print(
        f"  smarthand, {FINGER} ({n} joints): traced code {spread('traced')}; loop kernels {spread('kernels')}; "
        f"loading and compiling the timing loops {warm:.1f} s (excluded); traced vs loop kernels: M "
        f"{_relative(ours_M, kern_M):.1e}, b {_relative(ours_b, kern_b):.1e}",
        flush=True,
    )
    print(
        f"  Pinocchio Python bindings: {spread('python')}; agreement with smarthand: M {_relative(ours_M, M_py):.1e}, "
        f"b {_relative(ours_b, b_py):.1e}",
        flush=True,
    )
    cxx = [k for k in programs if k in med]
    for label in cxx:
        print(
            f"  Pinocchio C++ ({label}): {spread(label)}; agreement with smarthand: M {errors[label][0]:.1e}, "
            f"b {errors[label][1]:.1e}",
            flush=True,
        )
    print(f"  C++ build: {note}", flush=True)

    common_note = (
        f"median of {repeats} x {evaluations:,} evaluations over {SAMPLES} seeded (q, dq) samples (q within the "
        "joint limits, |dq| <= 3 rad/s), repeats interleaved with the baselines', after warm-up; compile excluded"
    )
    if cxx:
        best = min(cxx, key=lambda k: med[k])
        t_cxx = med[best]
        worst = max(max(e) for e in errors.values())
        agree = worst <= AGREEMENT
        others = "; ".join(f"{k}: {fmt(med[k])} ns" for k in cxx if k != best)
        for key, label in (
            ("traced", "traced straight-line code (what the engine calls)"),
            ("kernels", "loop kernels"),
        ):
            t = med[key]
            rows.append(
                Row(
                    f"M(q) and b = C dq + G, {PRESET} {FINGER} finger, 4 free joints, smarthand {label}, "
                    "from a compiled loop",
                    t,
                    "ns",
                    "<= 2x Pinocchio C++ crba + nonLinearEffects; M, b within 1e-10",
                    met=t <= 2 * t_cxx and agree,
                    baseline_name=f"Pinocchio C++ timed in C++ ({best})",
                    baseline=t_cxx,
                    note=f"smarthand/Pinocchio-C++ = {t / t_cxx:.2f} (of the minima: {low[key] / low[best]:.2f}); M, b "
                    f"agree to {worst:.1e} relative at {SAMPLES} states; other C++ build: {others or '-'}; "
                    f"{common_note}; {note}",
                )
            )
    else:
        rows.append(
            Row(
                f"M(q) and b, {PRESET} {FINGER} finger, smarthand traced code (no C++ baseline)",
                med["traced"],
                "ns",
                "<= 2x Pinocchio C++",
                met=None,
                note=f"{note}; loop kernels {med['kernels']:.1f} ns; {common_note}",
            )
        )
    rows.append(
        Row(
            f"M(q) and b, {PRESET} {FINGER} finger: Pinocchio's Python bindings (pin.crba + pin.nonLinearEffects)",
            med["python"],
            "ns",
            "",
            baseline_name="smarthand traced code, compiled loop",
            baseline=med["traced"],
            note=f"one Python call pair per evaluation; median of {repeats} x {calls:,}; ratio < 1: slower "
            "than smarthand",
        )
    )
    return rows


# --- the whole hand, end to end ------------------------------------------------------------------------------


def _hand_batch():
    forget_preparation()
    sc = load_scenario(None, preset=PRESET)
    return simulate_batch([BatchRun(sc, name, "lqr") for name in sc.fingers])


def _hand_serial():
    forget_preparation()
    sc = load_scenario(None, preset=PRESET)
    return [simulate_compiled(sc, name, "lqr") for name in sc.fingers]


def user_reference(scenario, finger_name, model, data, *, nodes: int = 401):
    """The joint reference as a user writes it: the paper's cubic, IK per node, rates from Pinocchio, splines.

    The fingertip's cubic (eqs. 1-7, at rest at both ends) written out; at each of `nodes` times,
    `scipy.optimize.least_squares` (bounded by the joint limits, warm-started from the previous node) on
    Pinocchio's fingertip position; the rates from Pinocchio's frame Jacobian and classical acceleration
    (eqs. 14-15, least squares); C1 cubic Hermite splines of q (with dq) and of dq (with ddq) in between.
    """
    import pinocchio as pin
    from scipy.interpolate import CubicHermiteSpline
    from scipy.optimize import least_squares

    setup = scenario.fingers[finger_name]
    finger, path = setup.finger, setup.path
    if any(path.start_velocity) or any(path.end_velocity):
        raise ValueError("the user's cubic here is the rest-to-rest one")
    S = finger.coupling_matrix
    tip = model.getFrameId(f"{finger_name}_tip")
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    T = scenario.tf - scenario.t0
    t = np.linspace(scenario.t0, scenario.tf, nodes)
    s = (t - scenario.t0) / T
    d = np.asarray(path.end) - np.asarray(path.start)
    pos = np.asarray(path.start) + np.outer(3 * s**2 - 2 * s**3, d)
    vel = np.outer((6 * s - 6 * s**2) / T, d)
    acc = np.outer((6 - 12 * s) / T**2, d)
    box = finger.independent_limits
    lo, hi = np.maximum(box[:, 0], -np.pi), np.minimum(box[:, 1], np.pi)

    def tip_position(theta):
        pin.framesForwardKinematics(model, data, S @ theta)
        return data.oMf[tip].translation.copy()

    theta = np.linalg.lstsq(S, np.asarray(setup.initial_q, dtype=float), rcond=None)[0]
    theta = np.clip(theta, lo, hi)
    Q, DQ, DDQ = (np.empty((nodes, finger.n_joints)) for _ in range(3))
    for i in range(nodes):
        theta = least_squares(
            lambda th, i=i: tip_position(th) - pos[i], theta, bounds=(lo, hi), xtol=1e-15, ftol=1e-15, gtol=1e-15
        ).x
        q = S @ theta
        J = pin.computeFrameJacobian(model, data, q, tip, world)[:3] @ S
        dq = S @ np.linalg.lstsq(J, vel[i], rcond=None)[0]
        pin.forwardKinematics(model, data, q, dq, np.zeros_like(q))
        bias = pin.getFrameClassicalAcceleration(model, data, tip, world).linear
        Q[i], DQ[i], DDQ[i] = q, dq, S @ np.linalg.lstsq(J, acc[i] - bias, rcond=None)[0]
    q_spline, dq_spline = CubicHermiteSpline(t, Q, DQ), CubicHermiteSpline(t, DQ, DDQ)
    ddq_spline = dq_spline.derivative()
    return lambda tt: (q_spline(tt), dq_spline(tt), ddq_spline(tt))


def user_lsoda_pinocchio(scenario, finger_name, *, rtol=1e-8, atol=1e-10, own_reference: bool = False):
    """What a user writes for one finger: DRE by solve_ivp backwards, Pinocchio dynamics, LSODA on the plant.

    With `own_reference`, the joint reference too (`user_reference`): the end-to-end baseline; else
    smarthand's `scenario_reference` (the row says so).

    Returns the joint angles on the scenario's output grid, and the number of right-hand-side evaluations.
    """
    import pinocchio as pin
    from scipy.integrate import solve_ivp

    setup = scenario.fingers[finger_name]
    n = setup.finger.n_joints
    w = scenario.lqr[finger_name]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), np.zeros((n, n))]])
    B = np.vstack([np.zeros((n, n)), np.eye(n)])
    Rinv_Bt = np.linalg.solve(w.R, B.T)
    S = B @ Rinv_Bt

    def dre(_t, p):
        P = p.reshape(2 * n, 2 * n)
        return (-(P @ A) - A.T @ P - w.Q + P @ S @ P).ravel()

    ric = solve_ivp(dre, (scenario.tf, scenario.t0), np.asarray(w.F).ravel(), rtol=rtol, atol=atol, dense_output=True)
    model = pin.buildModelFromXML(finger_to_urdf(setup.finger))  # mimic off: every joint free
    model.gravity.linear = np.asarray(scenario.gravity_vector(finger_name), dtype=float)
    data = model.createData()
    if own_reference:
        reference = user_reference(scenario, finger_name, model, data)
    else:
        reference = scenario_reference(scenario, finger_name)  # smarthand's joint reference (IK along the path)
    iu = np.tril_indices(n, -1)

    def rhs(t, y):
        q, dq = y[:n], y[n:]
        q_d, dq_d, ddq_d = reference(t)
        K = Rinv_Bt @ ric.sol(t).reshape(2 * n, 2 * n)
        u = -K @ np.concatenate([q_d - q, dq_d - dq])
        M = pin.crba(model, data, q)
        M[iu] = M.T[iu]
        b = pin.nonLinearEffects(model, data, q, dq)
        tau = M @ (ddq_d - u) + b
        return np.concatenate([dq, np.linalg.solve(M, tau - b)])

    t_out = np.linspace(scenario.t0, scenario.tf, int(round((scenario.tf - scenario.t0) / scenario.dt_out)) + 1)
    y0 = np.concatenate([setup.initial_q, setup.initial_dq])
    sol = solve_ivp(rhs, (scenario.t0, scenario.tf), y0, method="LSODA", rtol=rtol, atol=atol, t_eval=t_out)
    return sol.y[:n].T, sol.nfev, ric.nfev


def _hand_user(own_reference: bool = False):
    forget_preparation()
    sc = load_scenario(None, preset=PRESET)
    return {name: user_lsoda_pinocchio(sc, name, own_reference=own_reference) for name in sc.fingers}


#: Parts of a call found in a cProfile by function name (and a substring of its file name, if not None).
PROFILED_PARTS = {
    "load_scenario": (("load_scenario",), None),
    "scenario_reference (5 fingers)": (("scenario_reference",), None),
    "Riccati solve": (("solve_riccati_fast",), None),
    "compiled loop (engine kernel)": (("run_batch", "run"), "smarthand_engine"),
}


def _named(file: str, func: str, names: tuple[str, ...], where: str | None) -> bool:
    return func in names and (where is None or where in file)


def _profiled_parts(call, repeats: int) -> dict[str, float]:
    """Medians over `repeats` profiled calls of `call` of the cumulative time of each of `PROFILED_PARTS` [s]."""
    found: dict[str, list[float]] = {k: [] for k in PROFILED_PARTS}
    totals = []
    for _ in range(repeats):
        prof = cProfile.Profile()
        t = time.perf_counter()
        prof.enable()
        call()
        prof.disable()
        totals.append(time.perf_counter() - t)
        stats = pstats.Stats(prof).stats
        for label, (names, where) in PROFILED_PARTS.items():
            cum = 0.0
            for (file, _line, func), (_cc, _nc, _tt, ct, callers) in stats.items():
                # once however deep it recurses: only the calls from outside the named functions
                if _named(file, func, names, where) and not any(_named(c[0], c[2], names, where) for c in callers):
                    cum += ct
            found[label].append(cum)
    out = {k: statistics.median(v) for k, v in found.items()}
    out["total under the profiler"] = statistics.median(totals)
    return out


def bench_hand(quick: bool) -> list[Row]:
    import pinocchio  # noqa: F401 - the baseline needs it; fail early with ImportError

    sc = load_scenario(None, preset=PRESET)
    names = tuple(sc.fingers)
    joints = sum(sc.fingers[k].finger.n_joints for k in names)
    reps = 3 if quick else 9
    start = time.perf_counter()
    _hand_batch()  # compiled code loaded (first call of a fresh cache compiles: excluded)
    _hand_serial()
    warm = time.perf_counter() - start
    others_before = steal_fraction(1.0)
    user_reps = 1 if quick else 3
    all_batch, all_serial, user_times = [], [], []
    user = None
    # (a), (b) and the baseline interleaved, so that all see the same load of the shared machine
    for r in range(reps):
        for fn, times in ((_hand_batch, all_batch), (_hand_serial, all_serial)):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        if r % (reps // user_reps) == 0 and len(user_times) < user_reps:
            t = time.perf_counter()
            user = _hand_user()
            user_times.append(time.perf_counter() - t)
    t_batch, t_serial = statistics.median(all_batch), statistics.median(all_serial)
    # components, each timed alone (medians)
    t_load, _ = median_time(lambda: load_scenario(None, preset=PRESET), repeats=reps)
    t_ref, _ = median_time(lambda: (forget_preparation(), [scenario_reference(sc, k) for k in names]), repeats=reps)
    t_ric, _ = median_time(
        lambda: (forget_preparation(), [lqr_riccati(sc, k, solver="fast") for k in names]), repeats=reps
    )
    t_ric1, _ = median_time(lambda: (forget_preparation(), lqr_riccati(sc, names[0], solver="fast")), repeats=reps)
    for k in names:  # memo warm: the batch below reuses every reference and Riccati solution
        scenario_reference(sc, k)
        lqr_riccati(sc, k, solver="fast")
    runs = [BatchRun(sc, k, "lqr") for k in names]
    t_warm_batch, _ = median_time(lambda: simulate_batch(runs), repeats=reps)
    t_warm_serial, _ = median_time(lambda: [simulate_compiled(sc, k, "lqr") for k in names], repeats=reps)
    prof_batch = _profiled_parts(_hand_batch, 3 if quick else 5)
    prof_serial = _profiled_parts(_hand_serial, 3 if quick else 5)
    others_after = steal_fraction(1.0)

    ours = {k: r.q for k, r in zip(names, _hand_serial())}
    batch = simulate_batch([BatchRun(sc, k, "lqr") for k in names], keep_trajectories=True)
    batch_vs_serial = max(float(np.max(np.abs(tr.q - ours[k]))) for k, tr in zip(names, batch.trajectories))

    t_user = statistics.median(user_times)
    err_user = max(float(np.max(np.abs(user[k][0] - ours[k]))) for k in names)
    # the end-to-end baseline: the user's own reference too (IK per node by least squares on Pinocchio's FK)
    e2e_times = []
    for _ in range(1 if quick else 2):
        t = time.perf_counter()
        e2e = _hand_user(own_reference=True)
        e2e_times.append(time.perf_counter() - t)
    t_e2e = statistics.median(e2e_times)
    err_e2e = max(float(np.max(np.abs(e2e[k][0] - ours[k]))) for k in names)
    nfev = {k: user[k][1] for k in names}
    # the user's DRE alone, once per finger, to say how much of their time it is
    t_user_dre, _ = median_time(lambda: _user_dre_only(sc, names), repeats=user_reps, warmup=0)

    print(
        f"  {PRESET} hand, {len(names)} fingers, {joints} joints, LQR, 20 s, RK4 1 ms, fresh scenario; warm-up "
        f"(compiled code loaded) {warm:.1f} s excluded",
        flush=True,
    )
    print(
        f"  (a) simulate_batch: {t_batch * 1e3:.1f} ms (repeats {', '.join(f'{x * 1e3:.0f}' for x in all_batch)}); "
        f"(b) 5 x simulate_compiled: {t_serial * 1e3:.1f} ms ({', '.join(f'{x * 1e3:.0f}' for x in all_serial)})",
        flush=True,
    )
    print(
        f"  parts alone: load_scenario {t_load * 1e3:.1f} ms; 5 references {t_ref * 1e3:.1f} ms; 5 Riccati (fast; "
        f"one solve, the 5 fingers share their weights) {t_ric * 1e3:.2f} ms (one: {t_ric1 * 1e3:.2f}); batch with "
        f"references and Riccati reused {t_warm_batch * 1e3:.1f} ms; 5 simulate_compiled reused "
        f"{t_warm_serial * 1e3:.1f} ms",
        flush=True,
    )
    print(
        f"\n  Where the time goes (ms; medians of {reps}; 'alone' = timed by itself, 'profiled' = cumulative time in "
        "cProfile of a fresh call, which slows the Python parts)\n"
    )
    table = [
        "  | part | (a) simulate_batch | (b) 5 x simulate_compiled |",
        "  |---|---|---|",
        f"  | end to end, fresh scenario (the row) | {t_batch * 1e3:.1f} | {t_serial * 1e3:.1f} |",
        f"  | load_scenario, alone | {t_load * 1e3:.1f} | {t_load * 1e3:.1f} |",
        f"  | 5 x scenario_reference (IK along the paths, rates, accelerations), alone | {t_ref * 1e3:.1f} | "
        f"{t_ref * 1e3:.1f} |",
        f"  | 5 x lqr_riccati (fast; one solve: the five fingers share their weights), alone | {t_ric * 1e3:.2f} | "
        f"{t_ric * 1e3:.2f} |",
        f"  | the call with references and Riccati reused (loop, validation, other), alone | "
        f"{t_warm_batch * 1e3:.1f} | {t_warm_serial * 1e3:.1f} |",
        f"  | remainder (row - parts above) | {(t_batch - t_load - t_ref - t_ric - t_warm_batch) * 1e3:.1f} | "
        f"{(t_serial - t_load - t_ref - t_ric - t_warm_serial) * 1e3:.1f} |",
    ]
    table += [f"  | {k}, profiled | {prof_batch[k] * 1e3:.1f} | {prof_serial[k] * 1e3:.1f} |" for k in prof_batch]
    print("\n".join(table) + "\n")
    print(
        f"  user LSODA + Pinocchio: {t_user:.2f} s (repeats {', '.join(f'{x:.2f}' for x in user_times)}); rhs calls "
        f"{nfev}; their 5 DRE solves {t_user_dre * 1e3:.0f} ms; largest |q_user - q_smarthand| {err_user:.1e} rad; "
        f"batch vs simulate_compiled {batch_vs_serial:.1e} rad",
        flush=True,
    )
    rest_batch = t_batch - t_load - t_ref - t_ric
    breakdown = (
        f"scenario {t_load * 1e3:.1f} + references (IK along the paths) {t_ref * 1e3:.1f} + Riccati {t_ric * 1e3:.1f} "
        f"+ rest {rest_batch * 1e3:.1f} ms (the batch with references and Riccati reused: {t_warm_batch * 1e3:.1f} "
        f"ms, of which the compiled loop (reference and gain evaluated inside) "
        f"~{prof_batch['compiled loop (engine kernel)'] * 1e3:.0f} ms, profiled)"
    )
    load = f"others used {100 * others_before:.0f} % / {100 * others_after:.0f} % of the CPU before / after"
    print(
        f"  user end to end (own reference: least squares IK per node on Pinocchio's FK, Pinocchio rates, cubic "
        f"Hermite splines; own DRE; LSODA + Pinocchio): {t_e2e:.2f} s (repeats "
        f"{', '.join(f'{x:.2f}' for x in e2e_times)}); largest |q_user - q_smarthand| {err_e2e:.1e} rad",
        flush=True,
    )
    base_name = (
        "user SciPy end to end: own reference (least_squares IK on Pinocchio's FK, splines), own DRE, LSODA + Pinocchio"
    )
    partial_name = "user SciPy LSODA + Pinocchio (smarthand's scenario_reference for q_d; own DRE per finger)"
    rows = [
        Row(
            f"{PRESET} hand, {joints} joints, 5 fingers, LQR, 20 s, RK4 1 ms, end to end from a fresh scenario "
            "(compiled code cached): one simulate_batch",
            t_batch * 1e3,
            "ms",
            "<= 100 ms; >= 20x the user's SciPy + Pinocchio, end to end",
            met=t_batch <= 0.1 and t_e2e / t_batch >= 20,
            baseline_name=base_name,
            baseline=t_e2e * 1e3,
            note=f"median of {reps}; {breakdown}; user's error vs smarthand {err_e2e:.1e} rad; {load}",
        ),
        Row(
            f"{PRESET} hand, {joints} joints, LQR, 20 s, RK4 1 ms, end to end from a fresh scenario: five "
            "separate simulate_compiled calls (each pays its own validation and preparation; the whole hand's "
            "call is the batch above)",
            t_serial * 1e3,
            "ms",
            "",
            met=None,
            baseline_name=base_name,
            baseline=t_e2e * 1e3,
            note=f"median of {reps}; with references and Riccati reused {t_warm_serial * 1e3:.1f} ms; same results "
            f"as the batch to {batch_vs_serial:.0e} rad",
        ),
        Row(
            f"{PRESET} hand, one simulate_batch, against a baseline that borrows smarthand's reference (not end to "
            "end: the user's IK left out)",
            t_batch * 1e3,
            "ms",
            "",
            met=None,
            baseline_name=partial_name,
            baseline=t_user * 1e3,
            note=f"user's error vs smarthand {err_user:.1e} rad",
        ),
    ]
    return rows


def _user_dre_only(scenario, names):
    from scipy.integrate import solve_ivp

    for name in names:
        n = scenario.fingers[name].finger.n_joints
        w = scenario.lqr[name]
        A = np.block([[np.zeros((n, n)), np.eye(n)], [np.zeros((n, n)), np.zeros((n, n))]])
        B = np.vstack([np.zeros((n, n)), np.eye(n)])
        S = B @ np.linalg.solve(w.R, B.T)

        def dre(_t, p, A=A, S=S, w=w, n=n):
            P = p.reshape(2 * n, 2 * n)
            return (-(P @ A) - A.T @ P - w.Q + P @ S @ P).ravel()

        solve_ivp(dre, (scenario.tf, scenario.t0), np.asarray(w.F).ravel(), rtol=1e-8, atol=1e-10, dense_output=True)


def run(quick: bool = False) -> list[Row]:
    print("spatial dynamics per evaluation, four-joint finger")
    rows = bench_dynamics(quick)
    print("the anatomical hand, end to end")
    rows += bench_hand(quick)
    return rows


def main() -> None:
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and evaluations")
    args = parser.parse_args()
    info = machine()
    for k, v in info.items():
        print(f"{k}: {v}")
    others_before = steal_fraction()
    print(f"share of the machine's CPU used by others just before the run: {100 * others_before:.0f} %\n")
    rows = run(args.quick)
    others_after = steal_fraction()
    print()
    for row in rows:
        print(row.line())
    print()
    print(markdown_table(rows))
    print(
        f"\nMachine: {info['cpu']}, {info['cores']} cores; Python {info['python']}, NumPy {info['numpy']}, "
        f"SciPy {info['scipy']}, Numba {info['numba']}, pin {metadata.version('pin') if _has('pin') else '-'}. "
        f"CPU used by others around the run: {100 * others_before:.0f} % before, {100 * others_after:.0f} % after."
    )


if __name__ == "__main__":
    main()
