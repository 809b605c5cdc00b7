"""Generated, compiled dynamics: agreement with the lambdified route, and the on-disk cache's behaviour."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from smarthand import SmarthandError, _cache
from smarthand.dynamics import codegen
from smarthand.dynamics.codegen import (
    CacheWarning,
    cache_key,
    cache_key_parts,
    clear_cache,
    compiled_dynamics,
    dynamics_parameters,
    generate_dynamics_source,
)
from smarthand.dynamics.numeric import mass_matrix_and_bias
from smarthand.models import Finger

RTOL = 1e-13  # relative to the largest entry of M, resp. N


def random_finger(n: int, rng: np.random.Generator) -> Finger:
    lengths = rng.uniform(0.01, 0.06, n)
    return Finger(
        name=f"random{n}",
        lengths=lengths,
        masses=rng.uniform(0.005, 0.06, n),
        inertias=rng.uniform(1e-7, 2e-5, n),
        com=lengths * rng.uniform(0.0, 1.0, n),
        joint_limits=[(-np.pi, np.pi)] * n,
    )


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_generated_equals_lambdified(n):
    rng = np.random.default_rng(n)
    cd = compiled_dynamics(n)
    for _ in range(20):
        finger = random_finger(n, rng)
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-5.0, 5.0, n)
        g = rng.uniform(0.0, 10.0)
        M0, N0 = mass_matrix_and_bias(finger, q, dq, g=g)
        M1, N1 = cd(finger, q, dq, g=g)
        M2, N2 = np.empty((n, n)), np.empty(n)
        cd.py_func(q, dq, dynamics_parameters(finger, g=g), M2, N2)
        for M, N in ((M1, N1), (M2, N2)):
            assert np.max(np.abs(M - M0)) <= RTOL * np.max(np.abs(M0))
            assert np.max(np.abs(N - N0)) <= RTOL * np.max(np.abs(N0))
        np.testing.assert_array_equal(M1, M1.T)


@pytest.mark.parametrize("n", [2, 3])
def test_pair_equals_two_single_evaluations(n):
    # The engine's uncertain-plant path: the model's and the plant's M, N from one call.
    rng = np.random.default_rng(10 + n)
    module = sys.modules[compiled_dynamics(n).module_name]
    for _ in range(10):
        p, pp = (dynamics_parameters(random_finger(n, rng), g=9.81) for _ in range(2))
        q, dq = rng.uniform(-np.pi, np.pi, n), rng.uniform(-5.0, 5.0, n)
        out = [np.empty((n, n)), np.empty(n), np.empty((n, n)), np.empty(n)]
        module.mass_matrix_and_bias_pair(q, dq, p, out[0], out[1], pp, out[2], out[3])
        for params, M, N in ((p, out[0], out[1]), (pp, out[2], out[3])):
            M0, N0 = np.empty((n, n)), np.empty(n)
            module.mass_matrix_and_bias(q, dq, params, M0, N0)
            assert np.max(np.abs(M - M0)) <= RTOL * np.max(np.abs(M0))
            assert np.max(np.abs(N - N0)) <= RTOL * np.max(np.abs(N0))


def test_generated_source_is_plain_scalar_python():
    src = generate_dynamics_source(2)
    assert "from math import cos, sin" in src
    assert "numpy" not in src and "sympy" not in src
    namespace = {}
    exec(compile(src, "<generated>", "exec"), namespace)
    assert namespace["N_JOINTS"] == 2 and namespace["N_PARAMETERS"] == 9


def test_parameter_order_is_the_symbolic_one():
    from smarthand.dynamics.symbolic import derive_dynamics

    names = [str(s) for s in derive_dynamics(2).parameters]
    assert names == ["L1", "L2", "m1", "m2", "I1", "I2", "r1", "r2", "g"]
    finger = random_finger(2, np.random.default_rng(0))
    p = dynamics_parameters(finger, g=9.81)
    np.testing.assert_array_equal(p, [*finger.lengths, *finger.masses, *finger.inertias, *finger.com, 9.81])


# --- the cache ---------------------------------------------------------------------------


def test_key_changes_with_everything_that_determines_the_source(monkeypatch):
    base = cache_key_parts(2)
    key = cache_key(base)
    assert cache_key(dict(base)) == key  # deterministic
    assert cache_key(cache_key_parts(3)) != key
    for field, value in (("derivation_sha256", "0" * 64), ("codegen_sha256", "1" * 64), ("numba", "0.0.0")):
        assert cache_key({**base, field: value}) != key, field
    monkeypatch.setattr(codegen, "CODEGEN_VERSION", codegen.CODEGEN_VERSION + 1)
    assert cache_key(cache_key_parts(2)) != key


def test_code_fingerprints_follow_the_source_files():
    import inspect

    from smarthand.dynamics import symbolic

    parts = cache_key_parts(1)
    assert parts["derivation_sha256"] == _cache._sha256(inspect.getsource(symbolic))
    assert parts["codegen_sha256"] == _cache._sha256(inspect.getsource(codegen))


@pytest.fixture()
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SMARTHAND_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_second_load_uses_the_cached_file(fresh_cache):
    first = compiled_dynamics.__wrapped__(1)
    assert not first.from_cache and first.path.parent == fresh_cache and first.path.exists()
    mtime = first.path.stat().st_mtime_ns
    second = compiled_dynamics.__wrapped__(1)
    assert second.from_cache and second.path == first.path and second.path.stat().st_mtime_ns == mtime


def test_a_new_codegen_version_names_a_new_module(fresh_cache, monkeypatch):
    old = compiled_dynamics.__wrapped__(1)
    monkeypatch.setattr(codegen, "CODEGEN_VERSION", codegen.CODEGEN_VERSION + 1)
    new = compiled_dynamics.__wrapped__(1)
    assert not new.from_cache and new.path != old.path and old.path.exists()


def test_a_damaged_module_is_regenerated(fresh_cache):
    path = compiled_dynamics.__wrapped__(1).path
    path.write_text(path.read_text().replace("cos(", "sin(", 1))
    again = compiled_dynamics.__wrapped__(1)
    assert not again.from_cache
    assert _cache._intact(path)


def test_unwritable_cache_dir_falls_back_with_a_warning(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("SMARTHAND_CACHE_DIR", str(blocker / "cache"))  # cannot be created, even by root
    with pytest.warns(CacheWarning, match="not writable"):
        cd = compiled_dynamics.__wrapped__(1)
    assert not str(cd.path).startswith(str(blocker))
    M, N = cd(random_finger(1, np.random.default_rng(1)), [0.3], [0.1], g=9.81)
    assert np.isfinite(M).all() and np.isfinite(N).all()


def _machine_code(cache):
    return [p for d in _cache._machine_code_dirs(cache) for p in d.iterdir() if p.name.startswith("smarthand_")]


def test_clear_cache_removes_modules_and_machine_code(fresh_cache):
    cd = compiled_dynamics.__wrapped__(1)
    cd.mass_matrix_and_bias(np.zeros(1), np.zeros(1), np.ones(5), np.empty((1, 1)), np.empty(1))
    assert _machine_code(fresh_cache)
    removed = clear_cache()
    assert removed >= 2
    assert not any(p.name.startswith("smarthand_") for p in fresh_cache.rglob("*"))
    assert not _machine_code(fresh_cache)
    compiled_dynamics(2)  # the in-process memo was cleared too: this regenerates
    assert (fresh_cache / compiled_dynamics(2).path.name).exists()
    compiled_dynamics.cache_clear()


def test_a_second_process_neither_derives_nor_compiles(fresh_cache):
    script = textwrap.dedent(
        """
        import numpy as np
        from smarthand.dynamics import symbolic
        from smarthand.dynamics.codegen import compiled_dynamics
        cd = compiled_dynamics(2)
        cd.mass_matrix_and_bias(np.zeros(2), np.zeros(2), np.ones(9), np.empty((2, 2)), np.empty(2))
        hits = sum(cd.mass_matrix_and_bias.stats.cache_hits.values())
        print(cd.from_cache, symbolic.derive_dynamics.cache_info().misses, hits)
        """
    )
    env = {**os.environ, "SMARTHAND_CACHE_DIR": str(fresh_cache)}
    runs = [
        subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
        for _ in range(2)
    ]
    assert runs[0].stdout.split() == ["False", "1", "0"]  # derived, generated, compiled
    assert runs[1].stdout.split() == ["True", "0", "1"]  # nothing derived; machine code loaded from disk


def test_errors_name_the_argument():
    with pytest.raises(SmarthandError, match="`n` must be a positive integer, got 0"):
        cache_key_parts(0)
    with pytest.raises(SmarthandError, match="`finger` must have 3 joints"):
        compiled_dynamics(3)(random_finger(2, np.random.default_rng(0)), [0, 0], [0, 0], g=9.81)
    with pytest.raises(SmarthandError, match="`prefix` must be an identifier starting with 'smarthand_'"):
        _cache.cached_module("other", {}, lambda: "")


def test_no_module_is_keyed_for_more_than_five_links():
    with pytest.raises(SmarthandError, match=r"^`n` must be at most 5 links \(the limit MAX_LINKS\), got 6$"):
        cache_key_parts(6)
