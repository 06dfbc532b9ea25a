"""The exact reference map ``X(theta1, theta2, Z) = s + Z n`` (``Eq:2``) and its Jacobian."""

from __future__ import annotations

from dataclasses import dataclass

import sympy

from growshell.expressions import THETA1, THETA2, Z
from growshell.geometry.surface import ParametricSurface

__all__ = ["ReferenceMap", "reference_map", "rename_symbols"]


def rename_symbols(expr):
    """Replace symbols named theta1, theta2, Z (any assumptions) by the growshell ones."""
    table = {"theta1": THETA1, "theta2": THETA2, "Z": Z}
    expr = sympy.sympify(expr)
    sub = {s: table[s.name] for s in expr.free_symbols if s.name in table and s != table[s.name]}
    return expr.xreplace(sub) if sub else expr


@dataclass(frozen=True)
class ReferenceMap:
    """Symbolic ``s``, ``n``, ``X = s + Z n`` and ``gradX = dX/d(theta1, theta2, Z)``."""

    s: sympy.Matrix
    n: sympy.Matrix
    X: sympy.Matrix
    gradX: sympy.Matrix

    def numeric_position(self):
        """numpy ``X(t1, t2, Z) -> (..., 3)``."""
        from growshell.fem.model.coefficients import lambdify_matrix

        f = lambdify_matrix(self.X)
        return lambda t1, t2, z: f(t1, t2, z)[..., 0]


def reference_map(reference) -> ReferenceMap:
    """The shell map of the base surface ``s(theta1, theta2)`` with the unit normal
    ``n = s,1 x s,2 / |s,1 x s,2|`` of :class:`growshell.geometry.ParametricSurface`."""
    surface = ParametricSurface(tuple(rename_symbols(c) for c in reference))
    s, n = surface.r, surface.normal
    X = s + Z * n
    gradX = sympy.Matrix.hstack(X.diff(THETA1), X.diff(THETA2), X.diff(Z))
    return ReferenceMap(s=s, n=n, X=X, gradX=gradX)
