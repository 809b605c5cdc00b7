"""The report page, read as text: self-contained, small enough to send, naming no place on the machine, and
saying what the study found.

Oracles: the recorded files (the metrics and checks shown are those of metrics.json; the displayed curves are
the CSVs' samples), the size limit of issue 16, and the machine's own paths (none may appear).
"""

import hashlib
import json
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("plotly", reason="the report needs Plotly: pip install 'smarthand[report]'")

from smarthand.report import build_report, read_output_directory
from smarthand.report.figures import comparison_figure, display_indices, tracking_figure

MAX_BYTES = 10 * 10**6  # issue 16: at most 10 MB for the paper's study


@pytest.fixture(scope="module")
def paper_report(paper_dir):
    return build_report(paper_dir)


def test_the_paper_report_is_small_enough_to_send(paper_report):
    assert paper_report.size_bytes <= MAX_BYTES
    assert paper_report.animated and paper_report.notes == ()
    assert paper_report.figures == (
        "fig-comparison",
        "fig-animation",
        *(f"fig-run-{i}" for i in range(6)),
        "fig-workspace",
    )


def test_it_loads_nothing_from_anywhere(paper_report):
    import plotly.offline

    bundle = plotly.offline.get_plotlyjs()
    assert paper_report.html.count(bundle) == 1  # Plotly's JavaScript, from its wheel, embedded once
    page = paper_report.html.replace(bundle, "")  # the bundle's own strings name plotly.com: the rest may not
    assert not re.search(r"<script[^>]*\bsrc=", page) and "<link" not in page and "<iframe" not in page
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)  # no remote resource in the markup
    assert "cdn.plot.ly" not in page and "mathjax" not in page.lower()


def test_it_names_no_place_on_this_machine(paper_report, paper_dir):
    page = paper_report.html
    places = {
        str(paper_dir),
        str(paper_dir.parent),
        os.getcwd(),
        str(Path.home()),
        sys.prefix,
        sys.base_prefix,
        str(Path(np.__file__).parent),
        str(Path(__file__).parent),
    }
    for place in places:
        assert place not in page, place
    assert not re.search(r"(/tmp/|/home/|/root/|/Users/|[A-Z]:\\\\)", page)


def test_it_is_deterministic(paper_dir, paper_report):
    assert build_report(paper_dir).html == paper_report.html


def test_the_csvs_are_never_touched(paper_dir):
    digest = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (paper_dir / "runs").iterdir()}
    build_report(paper_dir, max_points=50)
    assert digest == {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (paper_dir / "runs").iterdir()}


def test_it_shows_the_recorded_metrics_and_checks(paper_dir, paper_report):
    page = paper_report.html
    record = json.loads((paper_dir / "metrics.json").read_text())
    for key in record["runs"]:
        assert f"<td>{key}</td>" in page
    pid_over = record["runs"]["pid/thumb"]["overshoot_pct"][0]
    assert f"{pid_over:.4g} %" in page  # the headline's PID overshoot
    assert f"{record['checks']['pid_closed_form']['overshoot_pct']:.6g} %" in page
    q = record["checks"]["weights"]["index"]["Q"]
    assert q["definiteness"] == "indefinite" and f"{q['min_eigenvalue']:.6g}" in page
    assert "the paper&#x27;s indefinite Q" in page
    assert f"{record['checks']['riccati']['index']['min_eigenvalue_P']:.6g}" in page
    for w in record["warnings"]:
        assert w.replace("'", "&#x27;") in page
    assert "0.04, 0.04, 0.03" in page  # the index finger's link lengths [m], from the scenario


def test_displayed_curves_are_the_csv_samples_in_degrees(paper_dir):
    run = read_output_directory(paper_dir).runs["pid/index"]
    fig = tracking_figure(run, max_points=300)
    idx = display_indices(2001, 300)
    assert len(idx) <= 301 and idx[-1] == 2000
    q2 = next(tr for tr in fig.data if tr.name == "q2 actual")
    np.testing.assert_allclose(q2.y, np.degrees(run.q[idx, 1]), rtol=1e-6)
    np.testing.assert_allclose(q2.x, run.t[idx], rtol=1e-6)
    assert "deg" in q2.hovertemplate and " s" in q2.hovertemplate
    tau = next(tr for tr in fig.data if tr.name == "tau3")
    assert "N m" in tau.hovertemplate
    assert {ax.title.text for ax in (fig.layout.yaxis, fig.layout.yaxis2, fig.layout.yaxis3)} == {
        "q [deg]",
        "e [deg]",
        "tau [N m]",
    }


def test_the_comparison_puts_every_controller_against_the_desired(paper_dir):
    runs = list(read_output_directory(paper_dir).runs.values())
    fig = comparison_figure(runs)
    assert [tr.name for tr in fig.data if tr.showlegend] == [
        "desired",
        "PID",
        "finite-time LQR",
        "ANFIS + finite-time LQR",
    ]
    assert len(fig.data) == (2 + 3) * (1 + 3)  # per joint of both fingers: desired and three controllers


def test_a_study_report_shows_its_summary_and_says_why_it_has_no_animation(sweep_dir, robustness_dir):
    sweep, rob = build_report(sweep_dir), build_report(robustness_dir)
    assert sweep.figures == ("fig-sweep-0",) and rob.figures == ("fig-robustness",)
    assert not sweep.animated and any("a study records no time series" in n for n in sweep.notes)
    assert "ise_rad2_s" in sweep.html and "overshoot_pct_median" in rob.html
    assert sweep.size_bytes < MAX_BYTES and rob.size_bytes < MAX_BYTES


def test_without_plotly_the_message_says_how_to_install_it(paper_dir, monkeypatch):
    from smarthand._validation import SmarthandError

    monkeypatch.setitem(sys.modules, "plotly", None)  # `import plotly` now raises ImportError
    with pytest.raises(SmarthandError, match=r"the report needs Plotly: pip install 'smarthand\[report\]'"):
        build_report(paper_dir)


def test_many_runs_share_the_display_budget_and_stay_small(paper_dir):
    from dataclasses import replace

    from smarthand.report import render_report
    from smarthand.report.document import DISPLAY_BUDGET, points_per_curve

    out = read_output_directory(paper_dir)
    assert points_per_curve(list(out.runs.values())) == 1001  # the paper's study: the full display
    # five controllers' worth of runs (the paper's, relabelled): 30 runs of 2 or 3 joints
    runs = {f"{c}/{r.finger}#{k}": replace(r, key=f"{c}/{r.finger}", controller=c)
            for c in ("pid", "lqr", "lqr_inf", "pd", "pid_torque") for k, r in out.runs.items()}  # fmt: skip
    many = replace(out, runs=runs, record={**out.record, "runs": {}})
    n = points_per_curve(list(runs.values()))
    assert 201 <= n < 1001 and n * sum(5 * r.n_joints + 1 for r in runs.values()) <= DISPLAY_BUDGET * 1.1
    report = render_report(many)
    assert report.size_bytes <= MAX_BYTES and len(report.figures) == 30 + 3
