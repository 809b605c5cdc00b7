"""Self-contained interactive HTML reports of an output directory (issue 16).

A report reads what `smarthand reproduce`, `smarthand study` or `smarthand grasp` wrote and never simulates.

One job per module, in the order the data flows:

- `reading`: an output directory (``metrics.json``, ``study.json`` or ``grasp.json``, ``runs/*.csv`` or
  ``grasp.csv`` (`GraspSeries`), a study's tables) into an `OutputDirectory`, with the scenario rebuilt from
  its record;
- `animation`: link-frame positions over time (`LinkMotion`, planar or spatial) and the Plotly figure
  replaying them side by side, desired and actual (a hand's five fingers in one 3-D scene per panel, its
  palm through the mounts, `palm_outline`; a grasp's object and contact forces as `MovingShape` polylines);
- `figures`: the interactive figures (tracking, comparison, workspace, study spreads and heat maps, a
  grasp's forces, displacement and joint errors);
- `sections`: the text (headline, metrics, checks, scenario, provenance; a grasp's headline, metrics and
  plant) as HTML;
- `assets`: the page's style sheet and script; `document`: the page itself (`build_report`), with
  Plotly's JavaScript embedded from its wheel.

Plotly is an optional dependency (``pip install 'smarthand[report]'``), imported only when a report is built.
Writing the page is the command line's job (``smarthand report DIR``), through its atomic writers.
"""

from smarthand.report.animation import (
    LinkMotion,
    MovingShape,
    animation_figure,
    palm_outline,
    planar_link_motion,
    spatial_link_motion,
)
from smarthand.report.document import Report, build_report, render_report, require_plotly
from smarthand.report.reading import (
    GraspSeries,
    OutputDirectory,
    ReportInputError,
    RunSeries,
    read_output_directory,
    scenario_from_record,
)

__all__ = [
    "GraspSeries",
    "LinkMotion",
    "MovingShape",
    "OutputDirectory",
    "Report",
    "ReportInputError",
    "RunSeries",
    "animation_figure",
    "build_report",
    "palm_outline",
    "planar_link_motion",
    "read_output_directory",
    "render_report",
    "require_plotly",
    "scenario_from_record",
    "spatial_link_motion",
]
