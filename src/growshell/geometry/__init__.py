"""Parametric surfaces, fundamental forms, curvatures and their validity checks; triangle meshes
and their files (:mod:`growshell.geometry.mesh_files`)."""

from growshell.geometry.surface import ParametricSurface, SurfaceSample

__all__ = ["ParametricSurface", "SurfaceSample"]
