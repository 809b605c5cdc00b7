"""The generated C as text and as an object file: the API the issue fixes, portable C99, nothing mutable.

Oracles: the C compiler and ``nm`` (what the object defines and calls), the issue's API text, the
package's own gains and counts computed independently of the generator.
"""

import re
import subprocess

import numpy as np
import pytest

from smarthand.control.gains import lqr_infinite_gain
from smarthand.export.c_build import build_shared_library, host_compiler, write_sources
from smarthand.export.c_code import C_CONTROLLERS, PRECISIONS, export_c
from smarthand.export.gain_table import gain_schedule_table


@pytest.mark.parametrize("precision", list(PRECISIONS))
@pytest.mark.parametrize("controller", C_CONTROLLERS)
def test_the_api_is_the_issues(paper, controller, precision):
    ex = export_c(paper, "index", controller, precision=precision)
    real = "double" if precision == "float64" else "float"
    assert "#define SMARTHAND_INDEX_N 3" in ex.header
    assert "void smarthand_index_init(smarthand_index_state *s);" in ex.header
    signature = (
        f"void smarthand_index_step(smarthand_index_state *s, {real} t, {real} dt, const {real} *q, "
        f"const {real} *dq, const {real} *q_des, const {real} *dq_des, const {real} *ddq_des, {real} *tau);"
    )
    assert signature in " ".join(ex.header.split())
    other = "float" if real == "double" else "double"
    assert not re.search(rf"\b{other}\b", ex.source + ex.header)  # one precision throughout
    includes = re.findall(r"#include\s*(\S+)", ex.source + ex.header)
    assert includes == ["<math.h>", '"smarthand_index.h"']
    assert not re.search(r"\b(malloc|calloc|realloc|free|alloca)\b", ex.source)


def _nm(obj):
    return subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout.splitlines()


@pytest.mark.skipif(host_compiler() is None, reason="no C compiler (cc or gcc) on the PATH")
@pytest.mark.parametrize("precision", list(PRECISIONS))
@pytest.mark.parametrize("controller", C_CONTROLLERS)
def test_the_object_has_no_mutable_globals_and_calls_only_the_math_library(paper, tmp_path, controller, precision):
    ex = export_c(paper, "thumb", controller, precision=precision)
    _, c = write_sources(ex, tmp_path)
    obj = tmp_path / "x.o"
    subprocess.run([host_compiler(), "-std=c99", "-pedantic", "-Werror", "-Wall", "-O2", "-c", str(c), "-o", str(obj)],
                   check=True)  # fmt: skip
    symbols = [line.split() for line in _nm(obj)]
    kinds = {s[-2]: s[-1] for s in symbols}
    mutable = [s[-1] for s in symbols if s[-2] in "DdBbCGgSs"]
    assert mutable == [], f"mutable data {mutable}"
    exported = sorted(s[-1] for s in symbols if s[-2] == "T")
    assert exported == ["smarthand_thumb_init", "smarthand_thumb_step"]
    called = {s[-1] for s in symbols if s[-2] == "U"}
    suffix = "f" if precision == "float32" else ""
    # GCC may merge a sin and a cos of the same angle into the GNU sincos
    assert called and called <= {f"cos{suffix}", f"sin{suffix}", f"sincos{suffix}"}, kinds
    assert build_shared_library(ex, tmp_path / "lib").exists()  # strict flags, every warning an error


def test_constants_are_the_packages_to_the_last_bit(paper):
    ex = export_c(paper, "thumb", "lqr_inf")
    K = lqr_infinite_gain(paper, "thumb")
    block = ex.source.split("static const double K[2][4] = {")[1].split("};")[0]
    got = np.array([float(v) for v in re.findall(r"-?\d[\d.e+-]*", block)]).reshape(K.shape)
    assert np.array_equal(got, K)
    ex32 = export_c(paper, "thumb", "lqr_inf", precision="float32")
    block = ex32.source.split("static const float K[2][4] = {")[1].split("};")[0]
    got = np.array([np.float32(v) for v in re.findall(r"-?\d[\d.e+-]*(?=f)", block)]).reshape(K.shape)
    assert np.array_equal(got, K.astype(np.float32))


def test_the_lqr_table_is_the_schedule_and_its_size_is_reported(paper):
    full = gain_schedule_table(paper, "index")
    ex = export_c(paper, "index", "lqr")
    m = len(full.t)
    assert ex.table_nodes == m and f"static const double T_NODES[{m}]" in ex.source
    assert f"static const double K_NODES[{m}][3][18]" in ex.source
    assert ex.table_bytes == 8 * (m + m * 3 * 18)
    assert export_c(paper, "index", "lqr", precision="float32").table_bytes == ex.table_bytes // 2
    thin = export_c(paper, "index", "lqr", gain_tol=1e-6)
    assert thin.table_nodes < m / 5 and thin.gain_tol == 1e-6
    assert "quintic Hermite (order 5)" in ex.interpolation and "order 5" in ex.source + ex.header
    assert export_c(paper, "index", "pd").table_nodes == 0


def test_operation_counts_follow_the_structure(paper):
    # independent counts of what the outer laws add to the same dynamics: a constant gain costs 2n^2 mul,
    # 2n^2 + n add (u = -K[e; de], a = ddq - u); the PID 4n of each (three gains, a, the integral's update)
    for finger, n in (("thumb", 2), ("index", 3)):
        pd = export_c(paper, finger, "pd").operations
        pid = export_c(paper, finger, "pid").operations
        lqr = export_c(paper, finger, "lqr").operations
        assert (pd.mul - pid.mul, pd.add - pid.add) == (2 * n * n - 4 * n, 2 * n * n + n - 4 * n)
        assert pd.trig == pid.trig == lqr.trig == 2 * n
        assert lqr.div == 1 and pd.div == 0
        w = 2 * n * n
        assert (lqr.mul - pd.mul, lqr.add - pd.add) == (24 * w, 2 + 20 * w)
        assert export_c(paper, finger, "pd", precision="float32").operations == pd


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"controller": "pid_ga"}, r"^`controller` must be one of \['lqr', 'lqr_inf', 'pd', 'pid'\], got 'pid_ga'$"),
        ({"precision": "half"}, r"^`precision` must be one of \['float64', 'float32'\], got 'half'$"),
        ({"finger_name": "pinky"}, r"^`finger` must be one of \['index', 'thumb'\], got 'pinky'$"),
        (
            {"controller": "pd", "gain_tol": 1e-6},
            r"^`gain_tol` applies to the controller 'lqr' only, got it with 'pd'$",
        ),
        ({"gain_tol": 0.5}, r"^`tol` must be a number in \[1e-12, 1e-2\], got 0.5$"),
    ],
)
def test_bad_arguments_are_refused_in_one_line(paper, kwargs, message):
    args = {"finger_name": "thumb", "controller": "lqr", **kwargs}
    from smarthand._validation import SmarthandError

    with pytest.raises(SmarthandError, match=message):
        export_c(paper, args.pop("finger_name"), args.pop("controller"), **args)


def test_a_finger_whose_name_is_no_c_identifier_is_refused(paper):
    from dataclasses import replace

    from smarthand._validation import SmarthandError

    sc = replace(paper, fingers={"my-finger": paper.fingers["thumb"]}, lqr={"my-finger": paper.lqr["thumb"]})
    with pytest.raises(SmarthandError, match=r"^`finger` must be a C identifier .* got 'my-finger'$"):
        export_c(sc, "my-finger", "pd")


@pytest.mark.filterwarnings("ignore:invalid value encountered in multiply:RuntimeWarning")  # inf * 0 in [kp I]
def test_a_non_finite_constant_is_refused(paper):
    from dataclasses import replace

    from smarthand._validation import SmarthandError
    from smarthand.models import PIDGains

    sc = replace(paper, pd=PIDGains(kp=float("inf"), ki=0.0, kd=20.0))
    with pytest.raises(SmarthandError, match=r"^a constant of the controller is not finite: inf$"):
        export_c(sc, "thumb", "pd")


def test_a_spatial_finger_in_a_scenario_is_sent_to_its_hand_preset(paper):
    from dataclasses import replace

    from smarthand._validation import SmarthandError
    from smarthand.models.hand_presets import load_hand_preset

    spatial = load_hand_preset("five-finger").hand.finger("thumb")
    sc = replace(paper, fingers={**paper.fingers, "thumb": replace(paper.fingers["thumb"], finger=spatial)})
    with pytest.raises(SmarthandError, match=r"^`finger` 'thumb' of the scenario is a spatial finger: export it from"):
        export_c(sc, "thumb", "pd")


def test_an_unsolvable_riccati_equation_is_one_line(paper, monkeypatch):
    from dataclasses import replace

    import scipy.linalg

    from smarthand._validation import SmarthandError
    from smarthand.export.c_code import export_hand_c
    from smarthand.export.gain_table import riccati_table
    from smarthand.models.scenario import LQRWeights

    Q = -100.0 * np.eye(2)  # a strongly negative weight: P(t) escapes in finite time
    with pytest.raises(SmarthandError, match=r"^the Riccati equation could not be solved: "):
        riccati_table(1, Q, np.eye(1), np.zeros((2, 2)), 0.0, 20.0)
    w = LQRWeights(-100.0 * np.eye(4), np.eye(2), np.zeros((4, 4)))
    sc = replace(paper, lqr={**paper.lqr, "thumb": w})
    with pytest.raises(SmarthandError, match=r"^the Riccati equation of finger 'thumb' could not be solved: "):
        gain_schedule_table(sc, "thumb")

    def fail(*args, **kwargs):
        raise np.linalg.LinAlgError("no stabilizing solution")

    monkeypatch.setattr(scipy.linalg, "solve_continuous_are", fail)
    with pytest.raises(
        SmarthandError, match=r"^the algebraic Riccati equation of finger 'thumb' has no solution: no st"
    ):
        export_hand_c("five-finger", "thumb", "lqr_inf")


def test_the_build_helpers_say_what_is_missing_or_what_failed(paper, tmp_path, monkeypatch):
    from dataclasses import replace

    from smarthand._validation import SmarthandError
    from smarthand.export import c_build

    ex = export_c(paper, "thumb", "pd")
    if host_compiler() is not None:
        with pytest.raises(SmarthandError, match=r"^(cc|gcc) failed \(1\): .*error"):
            build_shared_library(replace(ex, source="this is not C\n"), tmp_path / "bad")
    monkeypatch.setattr(c_build.shutil, "which", lambda name: None)
    for build in (c_build.build_shared_library, c_build.host_step_time):
        with pytest.raises(SmarthandError, match=r"^no C compiler: `cc` or `gcc` must be on the PATH"):
            build(ex, tmp_path)
    for build in (c_build.cross_compile, c_build.link_for_m4):
        with pytest.raises(SmarthandError, match=r"^the arm-none-eabi toolchain \(gcc, size, nm\) is not on the PATH$"):
            build(ex, tmp_path)


def test_the_package_names_load_on_first_use():
    import smarthand.export

    assert smarthand.export.export_c is export_c
    with pytest.raises(AttributeError, match=r"^module 'smarthand.export' has no attribute 'nope'$"):
        smarthand.export.nope  # noqa: B018
