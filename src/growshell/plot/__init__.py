"""Matplotlib figures of growshell (Agg canvas, no pyplot): growth functions over the
parameter domain, 3D surfaces with their coordinate nets, parameter domains, residuals
(:mod:`~growshell.plot.figures`, which also draws a mesh design's stretches); the figures of a
simulation (:mod:`~growshell.plot.simulation`) and of a compensation
(:mod:`~growshell.plot.compensation`).  Nothing here imports the rest of growshell: a figure
takes arrays, dicts or the result it draws.
"""

from growshell.plot.figures import (
    plot_change_of_variables,
    plot_check_residuals,
    plot_growth_functions,
    plot_parameter_domains,
    plot_surfaces_3d,
)

__all__ = [
    "plot_change_of_variables",
    "plot_check_residuals",
    "plot_growth_functions",
    "plot_parameter_domains",
    "plot_surfaces_3d",
]
