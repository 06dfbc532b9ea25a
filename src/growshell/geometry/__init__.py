"""Parametric surfaces, fundamental forms, curvatures and their validity checks."""

from growshell.geometry.surface import ParametricSurface, SurfaceSample

__all__ = ["ParametricSurface", "SurfaceSample"]
