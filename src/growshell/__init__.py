"""growshell: shape-programming of thin hyperelastic shells through differential growth.

Design the growth tensor field that makes a thin shell grow, stress-free, from a reference
shell into a target surface (Li, Wang, Hossain, Kadapa, IJSS 2023), check it, and verify it
with a nonlinear finite-element simulation of the growth.

Heavy parts (the symbolic design, plotting, the NGSolve simulation) are imported lazily.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = [
    "load_case",
    "parse_case",
    "design",
    "GrowthDesign",
    "ParametricSurface",
    "GrowshellError",
    "__version__",
]

_LAZY = {
    "load_case": "growshell.case",
    "parse_case": "growshell.case",
    "design": "growshell.growth.design",
    "GrowthDesign": "growshell.growth.design",
    "ParametricSurface": "growshell.geometry.surface",
    "GrowshellError": "growshell.errors",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'growshell' has no attribute {name!r}")
