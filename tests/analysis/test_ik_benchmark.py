"""The inverse-kinematics comparison table."""

import numpy as np

from smarthand.analysis.ik_benchmark import benchmark_ik, held_out_targets
from smarthand.kinematics import forward_kinematics, make_ik_solver
from smarthand.models import paper_index


def test_held_out_targets_are_seeded_and_inside_the_limits():
    f = paper_index()
    q, p = held_out_targets(f, 50, rng=1)
    q2, _ = held_out_targets(f, 50, rng=1)
    np.testing.assert_array_equal(q, q2)
    assert np.all(f.within_limits(q))
    np.testing.assert_allclose(p, forward_kinematics(f, q))


def test_rows_report_what_each_method_did():
    f = paper_index()
    rows = benchmark_ik(f, {"newton": lambda: make_ik_solver("newton", f)}, n_targets=40, rng=2)
    (row,) = rows
    assert row.method == "newton" and row.n_targets == 40 and row.reached_fraction == 1.0
    assert row.position_max_m < 1e-12 and row.joint_max_rad < 1e-9
    assert row.time_per_target_s > 0 and set(row.as_dict()) >= {"position_rms_m", "setup_time_s"}
