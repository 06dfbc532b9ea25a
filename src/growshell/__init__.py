"""growshell: shape-programming of thin hyperelastic shells through differential growth.

Design the growth tensor field that makes a thin shell grow, stress-free, from a reference
shell into a target surface (Li, Wang, Hossain, Kadapa, IJSS 2023), check it, and verify it
with a nonlinear finite-element simulation of the growth::

    import growshell as gs
    design = gs.design(gs.load_example("sweet-melon"), grid=(41, 41))
    sim = gs.simulate(design, elements=(6, 3, 1), order=3)
    print(sim.passed, sim.shape_error.rms)

Every public name is imported on first use (module ``__getattr__``), so ``import growshell``
stays fast; SymPy, the plotting stack and NGSolve load only when needed.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: public name -> the module that defines it
_LAZY = {
    "load_case": "growshell.api",
    "load_example": "growshell.api",
    "bundled_examples": "growshell.api",
    "design": "growshell.api",
    "read_design": "growshell.api",
    "save_design": "growshell.api",
    "example_names": "growshell.api",
    "MeshCase": "growshell.mesh_case",
    "MeshDesign": "growshell.growth.mesh_design",
    "TriangleMesh": "growshell.geometry.triangle_mesh",
    "simulate": "growshell.api",
    "compensate": "growshell.api",
    "fabricate": "growshell.api",
    "Fabrication": "growshell.fabrication.fabricate",
    "parse_case": "growshell.case",
    "Case": "growshell.case",
    "Design": "growshell.growth.design",
    "GrowthDesign": "growshell.growth.design",
    "history_of": "growshell.growth.history",
    "GrowthHistory": "growshell.growth.history",
    "DesignProtocol": "growshell.growth.validity",
    "Simulation": "growshell.fem.problem",
    "MeshSimulation": "growshell.fem.problem",
    "Compensation": "growshell.fem.compensation.compensate",
    "SimulationSettings": "growshell.settings",
    "Supports": "growshell.loads",
    "Loads": "growshell.loads",
    "ParametricSurface": "growshell.geometry.surface",
    "GrowshellError": "growshell.errors",
}

__all__ = sorted(_LAZY) + ["__version__"]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'growshell' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
