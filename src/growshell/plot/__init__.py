"""Matplotlib figures of growshell (Agg canvas, no pyplot): growth functions over the
parameter domain, 3D surfaces with their coordinate nets, parameter domains, residuals.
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
