"""Forward verification of a growth design by 3D nonlinear finite elements (NGSolve).

The shell ``X = s(theta) + Z n(theta)``, ``0 <= Z <= 2h``, is meshed as the parameter box
``Omega_r x [0, 2h]`` with structured hexahedra; the energy per parameter volume is
``det(G gradX) W(grad(phi) (G gradX)^-1)`` with the exact reference map ``X`` (section 2.1,
``Eq:Energyphi``), so the geometry is exact at any polynomial order.  The growth is applied
in load steps ``G_s = I + s (G - I)``, ``0 <= s <= 1``, solved with a trust-region Newton
method, and the grown base surface is compared with the target by a best rigid motion.

Modules: ``simulation_plan`` (what a run will do, no NGSolve), ``phases`` (one unit per phase),
``solver`` (Newton, load stepping), ``report`` (post-processing, summary), ``outputs``
(files), ``model``, ``mesh``, ``coefficients``, ``postprocess``, ``shape_error``.

This package does not import NGSolve on import: :func:`simulate_growth` and the NGSolve
helpers load it on first use, so the rest of growshell works without the ``fem`` extra.

Public API
----------
``GrowthProblem``, ``SimulationSettings``, ``Simulation`` (alias ``SimulationResult``),
``ShapeError``, ``settings_from_case``, ``plan``, ``simulate_growth``, ``resolve_on_mesh``,
``problem_from_design``, ``write_outputs``, ``Z`` (the thickness symbol), ``kabsch``,
``shape_error``.
"""

from __future__ import annotations

import importlib

from growshell.expressions import THETA1, THETA2, Z
from growshell.fem.pipeline.plan import SimulationPlan, StepControl, plan
from growshell.fem.problem import GrowthProblem, MeshSimulation, ShapeError, Simulation, SimulationResult
from growshell.fem.measurement.shape_error import kabsch, shape_error
from growshell.settings import DEFAULTS, SimulationSettings, settings_from_case

__all__ = [
    "THETA1", "THETA2", "Z",
    "DEFAULTS", "GrowthProblem", "SimulationSettings", "Simulation", "SimulationResult", "ShapeError",
    "SimulationPlan", "StepControl", "plan", "settings_from_case",
    "simulate_growth", "resolve_on_mesh", "write_outputs", "problem_from_design", "problem_of", "kabsch",
    "shape_error", "MeshSimulation",
]

_LAZY = {
    "simulate_growth": "growshell.fem.pipeline.simulate",
    "resolve_on_mesh": "growshell.fem.pipeline.simulate",
    "problem_from_design": "growshell.fem.pipeline.simulate",
    "problem_of": "growshell.fem.pipeline.simulate",
    "write_outputs": "growshell.fem.outputs.formula",
}


def __getattr__(name):  # NGSolve is imported only when a simulation is asked for
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
