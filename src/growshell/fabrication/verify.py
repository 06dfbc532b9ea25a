"""The verification simulation of a layered program (NGSolve, imported on first use).

The program's growth is piecewise constant through the thickness: in layer ``k``,
``G = a d (x) d + c d_perp (x) d_perp + n (x) n`` (:meth:`LayerProgram.tensors`; the
normal stretch 1: each layer is programmed in its plane, and the near-incompressible
material takes up the thickness change itself).  The simulation is the existing pipeline
(:func:`growshell.fem.pipeline.simulate.simulate_growth`) with

- a formula case: its :class:`~growshell.fem.problem.GrowthProblem` with ``growth_exact`` the
  program (:func:`formula_growth`: the layer of each point's Z, the layer's tensor
  interpolated bilinearly between the grid points in theta, ``n (x) n`` at the point's own
  normal), and ``elements[2]`` a multiple of the layers;
- a mesh case: :class:`LayeredMeshShell`, the mesh shell whose prisms take the program per
  face and layer (:class:`~growshell.fem.discretisations.regions.PrismRegion`'s
  ``growth_override``), ``layers`` a multiple of the program's.

The element or prism layers end on the program's layer bounds, so each integration point lies
in one layer.  The growth path is the case's, without the thickened start shell
(``path_thickness_factor = 1``: a program is defined at the real thickness) and, for the
paths of a growth history (``"designed"``, ``"blend"``), the compressible start.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from growshell.fabrication.program import LayerProgram
from growshell.fem.discretisations.shells import FormulaShell, MeshShell

__all__ = ["formula_growth", "LayeredMeshShell", "verification_settings", "program_shell", "set_program",
           "program_growth_at", "simulate_program"]

#: The most prism layers of a mesh case (``[simulation] layers``).
MAX_PRISM_LAYERS = 16


def formula_growth(program: LayerProgram, reference):
    """``(theta1, theta2, Z) -> (..., 3, 3)``: the program of a formula case at any points
    (module docstring); ``reference`` the case's :class:`~growshell.geometry.ParametricSurface`."""
    from scipy.interpolate import RegularGridInterpolator

    n1, n2 = program.where["shape"]
    t1 = program.where["theta1"].reshape(n1, n2)[:, 0]
    t2 = program.where["theta2"].reshape(n1, n2)[0, :]
    n = program.normal[None]
    in_plane = program.tensors() - (n[..., :, None] * n[..., None, :])        # (L, P, 3, 3)
    tables = [RegularGridInterpolator((t1, t2), A.reshape(n1, n2, 9), bounds_error=False, fill_value=None)
              for A in in_plane]

    def G(theta1, theta2, Zv):
        theta1, theta2, Zv = np.broadcast_arrays(*(np.asarray(a, float) for a in (theta1, theta2, Zv)))
        shape = theta1.shape
        points = np.stack([np.clip(theta1.ravel(), t1[0], t1[-1]), np.clip(theta2.ravel(), t2[0], t2[-1])], axis=1)
        layer = program.layer_of(Zv.ravel())
        out = np.empty((points.shape[0], 9))
        for k, table in enumerate(tables):
            mask = layer == k
            if np.any(mask):
                out[mask] = table(points[mask])
        normal = np.asarray(reference.evaluate(theta1.ravel(), theta2.ravel()).n, float)
        normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
        out = out.reshape(-1, 3, 3) + normal[:, :, None] * normal[:, None, :]
        return out.reshape(shape + (3, 3))

    return G


class LayeredMeshShell(MeshShell):
    """A mesh case's shell grown by a layered program: per face and layer the program's
    tensor at every integration point (the face's, the layer of the point's Z)."""

    def __init__(self, design, program: LayerProgram):
        super().__init__(design)
        self.set_program(program)

    def set_program(self, program: LayerProgram) -> None:
        """Grow by ``program`` from now on (the same layers and faces; an optimised program)."""
        self.program = program
        self._tensors = program.tensors()                    # (L, nf, 3, 3)

    def growth(self, faces: np.ndarray, Zp: np.ndarray) -> np.ndarray:
        """The program's growth ``(N, 3, 3)`` at points of ``faces`` (N,) and thickness coordinates ``Zp``."""
        return self._tensors[self.program.layer_of(Zp), np.asarray(faces)]

    def region(self, elements):
        region = super().region(elements)
        region.growth_override = self.growth
        return region


def _multiple(n: int, layers: int) -> int:
    return int(layers * math.ceil(max(int(n), 1) / layers))


def verification_settings(design, program: LayerProgram, settings):
    """The case's simulation settings for a program (module docstring): layers aligned, no
    thickened start shell, no growth history."""
    from growshell.fem.discretisations.shells import shell_of
    from growshell.fem.pipeline.simulate import problem_from_design
    from growshell.settings import settings_from_case

    changes: dict = {"path_thickness_factor": 1.0}
    if settings.path in ("designed", "blend"):
        changes["path"] = "compressible-start"
    if design.kind == "mesh":
        layers = _multiple(settings.layers, program.layers)
        changes["layers"] = layers if layers <= MAX_PRISM_LAYERS else program.layers
    else:
        shell = shell_of(problem_from_design(design.case, design))
        n1, n2, n3 = shell.final_elements(settings)
        changes["elements"] = (n1, n2, _multiple(n3, program.layers))
        if settings.path_elements:
            p1, p2, p3 = settings.path_elements
            changes["path_elements"] = (p1, p2, _multiple(p3, program.layers))
    return settings_from_case(settings, **changes)


def program_shell(design, program: LayerProgram, settings):
    """``(shell, settings)``: the shell of ``design``'s case grown by ``program`` (a
    :class:`LayeredMeshShell` or the :class:`FormulaShell` of the growth problem whose
    ``growth_exact`` is the program) and the simulation settings of :func:`verification_settings`."""
    from growshell.fem.pipeline.simulate import problem_from_design

    chosen = verification_settings(design, program, settings)
    if design.kind == "mesh":
        return LayeredMeshShell(design, program), chosen
    problem = problem_from_design(design.case, design)
    problem = replace(problem, growth_symbolic=None, growth_table=None, history=None,
                      growth_exact=formula_growth(program, design.reference), growth_thickened=None)
    return FormulaShell(problem), chosen


def set_program(shell, program: LayerProgram, reference) -> None:
    """Make ``shell`` (of :func:`program_shell`) grow by ``program`` (same layers and points)."""
    if isinstance(shell, LayeredMeshShell):
        shell.set_program(program)
    else:
        shell.problem = replace(shell.problem, growth_exact=formula_growth(program, reference))


def program_growth_at(model, program: LayerProgram, reference) -> np.ndarray:
    """The growth ``(N, 3, 3)`` of ``program`` at the integration points of a model of its shell
    (:func:`program_shell`): per face and layer (mesh) or :func:`formula_growth` at the points'
    ``(theta1, theta2, Z)`` (formula), as the shell gives it when the model is built."""
    if program.kind == "mesh":
        region = model.region
        return program.tensors()[program.layer_of(region.Z_ip), region.face_ip]
    ip = model.ip
    return formula_growth(program, reference)(ip[:, 0], ip[:, 1], ip[:, 2])


def simulate_program(design, program: LayerProgram, settings, progress=None):
    """The :class:`~growshell.fem.problem.Simulation` of ``design``'s case grown by ``program``
    instead of the design (``settings``: the case's simulation settings)."""
    from growshell.fem.pipeline.simulate import simulate_growth

    shell, chosen = program_shell(design, program, settings)
    return simulate_growth(shell, chosen, progress=progress)
