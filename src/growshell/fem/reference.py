"""The exact reference map ``X(theta1, theta2, Z) = s + Z n`` (``Eq:2``) and its Jacobian."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy

from growshell.fem.symbols import THETA1, THETA2, Z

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
        f = sympy.lambdify((THETA1, THETA2, Z), list(self.X), modules="numpy")

        def evaluate(t1, t2, z):
            t1, t2, z = np.broadcast_arrays(np.asarray(t1, float), np.asarray(t2, float), np.asarray(z, float))
            return np.stack([np.broadcast_to(np.asarray(v, float), t1.shape) for v in f(t1, t2, z)], axis=-1)

        return evaluate


def reference_map(reference) -> ReferenceMap:
    """The shell map of the base surface ``s(theta1, theta2)``; ``n = s,1 x s,2 / |s,1 x s,2|``."""
    s = sympy.Matrix([rename_symbols(c) for c in reference])
    s1 = s.diff(THETA1)
    s2 = s.diff(THETA2)
    c = s1.cross(s2)
    norm2 = sympy.expand(c.dot(c))
    simpler = sympy.trigsimp(norm2)
    if sympy.count_ops(simpler) < sympy.count_ops(norm2):
        norm2 = simpler
    n = c / sympy.sqrt(norm2)
    X = s + Z * n
    gradX = sympy.Matrix.hstack(X.diff(THETA1), X.diff(THETA2), X.diff(Z))
    return ReferenceMap(s=s, n=n, X=X, gradX=gradX)
