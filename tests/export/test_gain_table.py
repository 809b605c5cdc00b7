"""The LQR gain table: the fast solver's nodes, thinned to a tolerance, measured against the exact K(t).

Oracles: the exact one-step Hamiltonian map (`exact_gain`, `scipy.linalg.expm`), the adaptive DOP853 solution
at its own steps (rtol 1e-12), and the scalar closed form K(t) of the integrator.
"""

import numpy as np
import pytest

from smarthand.control.gains import lqr_riccati
from smarthand.export.gain_table import exact_gain, gain_schedule_table, schedule_error, thin_schedule


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_the_exact_gain_agrees_with_the_adaptive_solver_at_its_steps(paper, finger):
    # DOP853 at rtol 1e-12 is accurate at its steps (its dense output between them is not: 1.5e-6, thumb)
    ref = lqr_riccati(paper, finger, solver="dop853")
    K = exact_gain(paper, finger, ref.t)
    assert np.max(np.abs(K - ref.K)) <= 1e-8 * np.max(np.abs(ref.K))


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_the_full_table_is_exact_to_1e_10_and_a_thinned_one_to_its_tolerance(paper, finger):
    full = gain_schedule_table(paper, finger)
    err = schedule_error(paper, finger, full, samples=2001)
    assert err.nodes == len(full.t) and err.max_rel <= 1e-10
    for tol in (1e-4, 1e-6, 1e-8):
        thin = thin_schedule(full, tol=tol)
        e = schedule_error(paper, finger, thin, samples=2001)
        assert e.max_rel <= 1.05 * tol + err.max_rel, (tol, e)
        assert e.nodes < err.nodes and thin.t[0] == full.t[0] and thin.t[-1] == full.t[-1]
        # kept nodes keep their exact values
        idx = np.searchsorted(full.t, thin.t)
        np.testing.assert_array_equal(thin.P, full.P[idx])


def test_thinning_is_monotone_in_the_tolerance(paper):
    full = gain_schedule_table(paper, "index")
    sizes = [len(thin_schedule(full, tol=t).t) for t in (1e-3, 1e-5, 1e-7, 1e-9)]
    assert sizes == sorted(sizes) and sizes[0] < sizes[-1] < len(full.t)


def test_bad_tolerances_and_samples_are_refused(paper):
    from smarthand._validation import SmarthandError

    full = gain_schedule_table(paper, "thumb")
    with pytest.raises(SmarthandError, match=r"^`tol` must be a number in \[1e-12, 1e-2\], got 0$"):
        thin_schedule(full, tol=0)
    with pytest.raises(SmarthandError, match=r"^`samples` must be an integer >= 2, got 1$"):
        schedule_error(paper, "thumb", full, samples=1)
