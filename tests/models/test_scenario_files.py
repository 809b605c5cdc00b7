"""Tests of scenario files: the packaged presets (the paper's Table 1 and section 4), reading TOML, merging."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from smarthand.models.scenario import ScenarioError
from smarthand.models.scenario_files import (
    PRESETS,
    default_scenario,
    default_scenario_text,
    load_scenario,
    preset_mapping,
)
from smarthand.models.scenario_validation import _default_mapping

DEG = math.pi / 180.0
#: Table 1 values are decimal literals read from TOML: equal to the float literal exactly.
EXACT = dict(rtol=0, atol=0)
#: Degrees to radians: one rounding of the conversion [rad].
RAD_ATOL = 1e-15


@pytest.fixture(scope="module")
def paper():
    return default_scenario()


# --- closed forms: Table 1 and section 4 ---------------------------------------------------------


def test_table1_time_span(paper):
    assert (paper.t0, paper.tf) == (0.0, 20.0)


def test_table1_thumb(paper):
    s = paper.fingers["thumb"]
    f = s.finger
    np.testing.assert_allclose(f.lengths, [0.040, 0.040], **EXACT)
    np.testing.assert_allclose(f.masses, [0.043, 0.031], **EXACT)
    np.testing.assert_allclose(f.inertias, [6.002e-6, 4.327e-6], **EXACT)
    np.testing.assert_allclose(f.limits_array, [[0, 90 * DEG], [-80 * DEG, 0]], rtol=0, atol=RAD_ATOL)
    assert s.path.start == (0.035, 0.060) and s.path.end == (0.0495, 0.060)
    assert s.path.start_velocity == (0.0, 0.0) and s.path.end_velocity == (0.0, 0.0)
    assert s.initial_q == (0.0, 0.0) and s.initial_dq == (0.0, 0.0)
    assert s.ik == "analytic"


def test_table1_index(paper):
    s = paper.fingers["index"]
    f = s.finger
    np.testing.assert_allclose(f.lengths, [0.040, 0.040, 0.030], **EXACT)
    np.testing.assert_allclose(f.masses, [0.045, 0.025, 0.017], **EXACT)
    np.testing.assert_allclose(f.inertias, [9.375e-6, 3.333e-6, 1.125e-6], **EXACT)
    lim = [[0, 90 * DEG], [0, 110 * DEG], [0, 80 * DEG]]
    np.testing.assert_allclose(f.limits_array, lim, rtol=0, atol=RAD_ATOL)
    np.testing.assert_array_equal(f.coupling_matrix, [[1, 0], [0, 1], [0, 0.7]])  # q3 = 0.7 q2
    assert s.path.start == (0.065, 0.080) and s.path.end == (0.010, 0.060)
    assert s.path.start_velocity == (0.0, 0.0) and s.path.end_velocity == (0.0, 0.0)
    assert s.initial_q == (0.0, 0.0, 0.0)
    assert s.ik == "newton"


def test_section4_controller_settings(paper):
    assert (paper.pid.kp, paper.pid.ki, paper.pid.kd) == (100.0, 100.0, 100.0)
    assert paper.object_side == 0.010
    for name, n in (("thumb", 2), ("index", 3)):
        w = paper.lqr[name]
        # R = I/30 written as a 20-digit decimal: equal to 1/30 within one rounding (1e-17 absolute)
        np.testing.assert_allclose(w.R, np.eye(n) / 30, rtol=0, atol=1e-17)
        np.testing.assert_array_equal(w.F, np.eye(2 * n))
    assert paper.allow_indefinite_q is True


Q11 = np.array([[10, 2], [2, 10]])
Q22 = 30 * np.eye(2)
Q33 = np.array([[20, 1], [1, 20]])
Q12 = Q13 = np.array([[-4, 4], [3, -6]])
Q23 = np.array([[-4, 3], [4, -6]])


def test_lqr_q_is_the_symmetric_completion_of_the_paper_blocks(paper):
    thumb = np.block([[Q11, Q12], [Q12.T, Q22]])
    index = np.block([[Q11, Q12, Q13], [Q12.T, Q22, Q23], [Q13.T, Q23.T, Q33]])
    np.testing.assert_array_equal(paper.lqr["thumb"].Q, thumb)
    np.testing.assert_array_equal(paper.lqr["index"].Q, index)


def test_lqr_q_definiteness(paper):
    # the index finger's Q is indefinite: smallest eigenvalue -1.2261 (stated to 4 digits, 1e-3 absolute)
    lam_index = np.linalg.eigvalsh(paper.lqr["index"].Q)
    assert lam_index[0] == pytest.approx(-1.226, abs=1e-3)
    assert np.count_nonzero(lam_index < 0) == 1
    # the thumb's is positive definite (smallest eigenvalue about 5.0)
    assert np.linalg.eigvalsh(paper.lqr["thumb"].Q)[0] > 1.0


def test_default_gravity_and_integrator_settings(paper):
    assert paper.gravity == 9.81 and paper.rtol > 0 and paper.atol > 0
    assert 0 < paper.dt_out <= paper.tf - paper.t0


# --- presets -------------------------------------------------------------------------------------


def test_the_default_text_is_the_mapping_every_scenario_is_merged_over():
    assert tomllib.loads(default_scenario_text()) == _default_mapping()
    assert preset_mapping("paper") == {} and PRESETS == ("paper", "realistic", "five-finger", "anatomical")


def test_realistic_preset_sets_noise_limits_and_sampling():
    c = load_scenario(None, preset="realistic").conditions
    assert not c.ideal
    assert (c.sensor.q_noise, c.actuator.torque_limit, c.control.rate, c.control.delay) == (1e-3, 0.015, 1000.0, 1e-3)
    assert load_scenario(None, preset="realistic").gravity == 0.0


def test_user_file_merges_over_preset(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[conditions.actuator]\ntorque_limit = 0.05\n[simulation]\ngravity = 9.81\n")
    sc = load_scenario(path, preset="realistic")
    assert sc.conditions.actuator.torque_limit == 0.05  # the file wins
    assert sc.conditions.control.rate == 1000.0  # the preset's other values stay
    assert sc.gravity == 9.81


def test_unknown_preset_is_refused():
    expected = r"preset: must be one of \['paper', 'realistic', 'five-finger', 'anatomical'\], got 'real'"
    with pytest.raises(ScenarioError, match=expected):
        load_scenario(None, preset="real")


def test_inf_limits_parse_from_toml(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[conditions.actuator]\ntorque_limit = inf\nrate_limit = 2.5\n[conditions.control]\nrate = 500\n")
    c = load_scenario(path).conditions
    assert c.actuator.torque_limit == math.inf and c.actuator.rate_limit == 2.5 and c.control.period == 0.002


# --- reading files --------------------------------------------------------------------------------


def test_load_default_text_round_trips(tmp_path, paper):
    path = tmp_path / "paper.toml"
    path.write_text(default_scenario_text(), encoding="utf-8")
    sc = load_scenario(path)
    assert sc.fingers == paper.fingers
    assert sc.raw == paper.raw
    for name in ("thumb", "index"):
        np.testing.assert_array_equal(sc.lqr[name].Q, paper.lqr[name].Q)


def test_load_partial_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[simulation]\ntf = 2.0\ngravity = 0.0\n", encoding="utf-8")
    sc = load_scenario(str(path))
    assert (sc.tf, sc.gravity) == (2.0, 0.0)


def test_unreadable_file(tmp_path):
    missing = tmp_path / "missing.toml"
    with pytest.raises(ScenarioError, match=r"cannot read scenario file '.*missing\.toml': No such file or directory"):
        load_scenario(missing)
    with pytest.raises(ScenarioError, match=r"cannot read scenario file"):
        load_scenario(tmp_path)  # a directory


def test_invalid_toml(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("schema_version = 1\n[simulation\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"scenario file '.*bad\.toml' is not valid TOML: Expected"):
        load_scenario(path)


def test_file_not_utf8_is_a_scenario_error(tmp_path):
    # "Raises ScenarioError if the file cannot be read": a Latin-1 file cannot be read as UTF-8
    path = tmp_path / "latin1.toml"
    path.write_bytes("# r\xe9glages\nschema_version = 1\n".encode("latin-1"))
    with pytest.raises(ScenarioError, match=r"latin1\.toml"):
        load_scenario(path)


# --- a scenario file is read with a size bound (smarthand._limits.MAX_SCENARIO_BYTES) ---------------------------


def test_a_scenario_file_larger_than_the_limit_is_refused_unread(tmp_path):
    big = tmp_path / "big.toml"
    big.write_bytes(b"# padding\n" * (2**20 // 10 + 1))
    with pytest.raises(ScenarioError) as info:
        load_scenario(big)
    assert info.value.errors == [
        f"scenario file {str(big)!r} must hold at most 1048576 bytes (the limit MAX_SCENARIO_BYTES), got 1048580 bytes"
    ]


def _feed_forever(fifo, stop):
    """Write to `fifo` until its reader closes it or `stop` is set: an endless file, like /dev/zero."""
    import errno
    import os
    import time

    deadline = time.monotonic() + 60
    fd = None
    while fd is None and not stop.is_set() and time.monotonic() < deadline:
        try:
            fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        except OSError as exc:  # ENXIO: no reader yet
            if exc.errno != errno.ENXIO:
                raise
            time.sleep(0.01)
    if fd is None:
        return
    os.set_blocking(fd, True)
    try:
        while not stop.is_set():
            os.write(fd, b"\0" * 65536)
    except BrokenPipeError:
        pass
    finally:
        os.close(fd)


def test_an_endless_scenario_file_is_cut_off_under_a_memory_limit(tmp_path):
    # `--config /dev/zero` read it whole and ended in a MemoryError; an endless FIFO stands in for the device
    import os
    import threading

    from limited import assert_refused, run_limited

    fifo = tmp_path / "endless.toml"
    os.mkfifo(fifo)
    stop = threading.Event()
    writer = threading.Thread(target=_feed_forever, args=(str(fifo), stop), daemon=True)
    writer.start()
    try:
        proc = run_limited(["equations", "--finger", "thumb", "--config", str(fifo)], cwd=tmp_path, timeout=60)
    finally:
        stop.set()
        writer.join(timeout=10)
    assert_refused(proc, r"scenario file '.*endless\.toml' must hold at most 1048576 bytes .*got more$")
