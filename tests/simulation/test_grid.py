"""The step grids: uniform, and graded over the initial transient (issue 12)."""

import math

import numpy as np
import pytest

from smarthand import SmarthandError
from smarthand.models.conditions import Conditions, Sampling
from smarthand.simulation.grid import check_graded, run_step_grid, step_grid


def test_graded_grid_starts_at_dt_initial_and_grows_at_a_fifth_of_the_rate():
    dt, h0, rate = 0.01, 5e-4, 99.0
    g = step_grid(0.0, 20.0, dt=dt, dt_out=0.01, dt_initial=h0, rate=rate)
    h = np.diff(g.ts)
    np.testing.assert_array_equal(g.ts[g.out_steps], g.t_out)  # every output time is a step time
    assert h[0] == pytest.approx(h0, rel=1e-12) and g.step == pytest.approx(dt, rel=1e-12)
    assert np.all(h <= dt * (1 + 1e-12)) and np.all(np.diff(h) >= -1e-12 * dt)  # never longer than dt, nor shrinking
    # within each output interval the step is the first of h(t) = h0 exp(rate t / 5) that divides it
    t_start = g.t_out[:-1]
    expected = np.minimum(dt, h0 * np.exp(rate * t_start / 5))
    per = np.diff(g.out_steps)
    np.testing.assert_array_equal(per, np.maximum(1, np.ceil(0.01 / expected - 1e-9)).astype(int))
    # the grid reaches dt once h0 exp(rate t / 5) does: t = 5 ln(dt / h0) / rate = 0.151 s
    reach = 5 * math.log(dt / h0) / rate
    assert np.all(h[g.ts[:-1] >= reach + 0.01] == pytest.approx(dt, rel=1e-9))
    assert np.all(h[g.ts[1:] <= reach - 0.01] < dt)
    assert 2000 < g.n_steps < 2200  # a uniform grid of h0 would take 40 000


def test_graded_grid_without_growth_is_uniform_at_dt_initial():
    g = step_grid(0.0, 1.0, dt=0.01, dt_out=0.01, dt_initial=2.5e-3, rate=0.0)
    np.testing.assert_allclose(np.diff(g.ts), 2.5e-3, rtol=1e-9)
    assert g.n_steps == 400
    same = step_grid(0.0, 1.0, dt=0.01, dt_out=0.01, dt_initial=0.01, rate=50.0)
    np.testing.assert_array_equal(same.ts, step_grid(0.0, 1.0, dt=0.01, dt_out=0.01).ts)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"dt_initial": 0.02}, r"`dt_initial` must be at most `dt` = 0.01 s, got 0.02"),
        ({"dt_initial": -1e-3}, r"`dt_initial` must be a positive number \[s\], got -0.001"),
        ({"dt_initial": 1e-3, "rate": -1.0}, r"`rate` must be a finite number >= 0 \[1/s\], got -1.0"),
        ({"dt_initial": 1e-3, "rate": math.inf}, r"`rate` must be a finite number >= 0 \[1/s\], got inf"),
        ({"dt_initial": 1e-12}, r"`dt_initial` must give at most"),
    ],
)
def test_graded_grid_refuses_bad_input(kwargs, message):
    with pytest.raises(SmarthandError, match=message):
        step_grid(0.0, 20.0, dt=0.01, dt_out=0.01, **kwargs)


def test_a_control_rate_cannot_be_graded():
    sampled = Conditions(control=Sampling(rate=1000.0))
    with pytest.raises(SmarthandError, match=r"`dt_initial` grades .* conditions.control.rate = 1000 Hz"):
        run_step_grid(0.0, 1.0, step=1e-3, dt_out=0.01, conditions=sampled, dt_initial=1e-4, rate=99.0)
    check_graded(Conditions())  # continuous control: no error
    uniform = run_step_grid(0.0, 1.0, step=1e-3, dt_out=0.01, conditions=sampled)
    assert uniform.n_steps == 1000
