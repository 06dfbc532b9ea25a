"""The symbols of growth expressions: theta1, theta2 (from growshell.expressions) and Z."""

from __future__ import annotations

import sympy

try:  # the case-file parser owns the theta symbols; equal symbols if it is absent
    from growshell.expressions import THETA1, THETA2
except ImportError:  # pragma: no cover - only before growshell.expressions exists
    THETA1 = sympy.Symbol("theta1", real=True)
    THETA2 = sympy.Symbol("theta2", real=True)

#: The thickness coordinate, 0 <= Z <= 2h, along the reference normal.
Z = sympy.Symbol("Z", real=True)

#: Symbol names and the parameter-box coordinate each one is mapped to (x, y, z of the mesh).
COORDINATE_OF = {"theta1": 0, "theta2": 1, "Z": 2}
