"""Plotting: figures 4-8 from results (the only stage that imports Matplotlib)."""

from smarthand.plotting.figures import plot_tracking, plot_workspace, workspace_overlap

__all__ = ["plot_tracking", "plot_workspace", "workspace_overlap"]
