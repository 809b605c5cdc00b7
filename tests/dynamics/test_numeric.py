"""Random valid fingers keep a symmetric positive definite M(q) and finite forward dynamics.

Oracle: physics. For any finger with positive lengths, masses and inertias and centres of mass on the links,
the kinetic energy 1/2 dq' M dq is positive for dq != 0, so M(q) is symmetric positive definite at every q
(Cholesky succeeds), and ddq = M^-1 (tau - N) is finite for finite q, dq, tau. The ranges are wider than the
dynamics oracle tests' (inertias independent of masses, 1e-9..1e-3 kg m^2; angles up to 20 rad) but keep
cond(M) below ~1e11, where double precision still decides definiteness.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smarthand import Finger
from smarthand.dynamics import forward_dynamics, inverse_dynamics, kinetic_energy, mass_matrix, mass_matrix_and_bias


@st.composite
def fingers(draw) -> Finger:
    n = draw(st.integers(1, 4))

    def each(lo, hi):
        return draw(st.lists(st.floats(lo, hi), min_size=n, max_size=n))

    lengths = each(1e-3, 0.2)  # m
    masses = each(1e-3, 1.0)  # kg
    inertias = each(1e-9, 1e-3)  # kg m^2, independent of the masses
    fractions = draw(st.lists(st.one_of(st.sampled_from([0.0, 0.5, 1.0]), st.floats(0, 1)), min_size=n, max_size=n))
    return Finger(
        name=f"random{n}",
        lengths=tuple(lengths),
        masses=tuple(masses),
        inertias=tuple(inertias),
        com=tuple(min(f * L, L) for f, L in zip(fractions, lengths)),
        joint_limits=((-np.pi, np.pi),) * n,
        base=(draw(st.floats(-0.1, 0.1)), draw(st.floats(-0.1, 0.1))),
    )


def _vector(n: int, bound: float):
    return st.lists(st.floats(-bound, bound), min_size=n, max_size=n).map(np.array)


@settings(derandomize=True, deadline=None, max_examples=200)
@given(f=fingers(), data=st.data())
def test_mass_matrix_is_symmetric_positive_definite(f, data):
    n = f.n_joints
    q = data.draw(_vector(n, 20.0), label="q")  # several turns: M depends on q only through cosines
    M = mass_matrix(f, q)
    assert M.shape == (n, n) and np.all(np.isfinite(M))
    assert np.abs(M - M.T).max() <= 1e-15 * np.abs(M).max()
    L = np.linalg.cholesky(M)  # raises LinAlgError unless positive definite
    assert np.all(np.diag(L) > 0)
    # and the kinetic energy of any motion is positive
    dq = data.draw(_vector(n, 10.0).filter(lambda v: np.abs(v).max() > 1e-3), label="dq")
    assert kinetic_energy(f, q, dq) > 0


@settings(derandomize=True, deadline=None, max_examples=150)
@given(f=fingers(), data=st.data(), g=st.sampled_from([0.0, 9.81]) | st.floats(0, 20))
def test_forward_dynamics_is_finite_and_inverts_inverse_dynamics(f, data, g):
    n = f.n_joints
    q = data.draw(_vector(n, 20.0), label="q")
    dq = data.draw(_vector(n, 50.0), label="dq")
    tau = data.draw(_vector(n, 10.0), label="tau")
    ddq = forward_dynamics(f, q, dq, tau, g=g)
    assert ddq.shape == (n,) and np.all(np.isfinite(ddq)), ddq
    # backward stable round trip: tau again, to rounding of the terms summed
    M, N = mass_matrix_and_bias(f, q, dq, g=g)
    scale = np.abs(tau).max() + np.abs(N).max() + np.abs(M).max() * np.abs(ddq).max()
    assert np.abs(inverse_dynamics(f, q, dq, ddq, g=g) - tau).max() <= 1e-12 * scale
