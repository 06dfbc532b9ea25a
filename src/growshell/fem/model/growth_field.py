"""The growth tensor field G(theta1, theta2, Z): symbolic (compiled), tabulated (splines), or a
numeric function (the exact-in-thickness root of :mod:`growshell.growth.exact_thickness`)."""

from __future__ import annotations

import numpy as np
import sympy

from growshell.fem.model.coefficients import TableInterpolant, lambdify_matrix, matrix_to_cf

__all__ = ["GrowthField"]


class GrowthField:
    """``G`` as a numpy function and, for symbolic designs, as an NGSolve coefficient function."""

    def __init__(self, symbolic=None, table=None, numeric=None, thickened=None):
        if symbolic is None and table is None and numeric is None:
            raise ValueError("a growth field needs a symbolic tensor, a table or a function")
        self.symbolic = None if symbolic is None else sympy.Matrix(symbolic)  # symbols: GrowthProblem
        self.table = table
        if numeric is not None:   # (theta1, theta2, Z) -> (..., 3, 3), e.g. the exact-in-thickness root
            self._numeric = numeric
            self.kind = "exact"
        elif self.symbolic is not None:
            self._numeric = lambdify_matrix(self.symbolic)
            self.kind = "symbolic"
        else:
            self._numeric = TableInterpolant(*table)
            self.kind = "table"
        self._thickened = thickened or self._numeric

    @classmethod
    def from_problem(cls, problem) -> "GrowthField":
        thickened = problem.growth_thickened
        if problem.growth_exact is not None:
            return cls(numeric=problem.growth_exact, thickened=thickened)
        if problem.growth_symbolic is not None:
            return cls(symbolic=problem.growth_symbolic, thickened=thickened)
        return cls(table=problem.growth_table, thickened=thickened)

    def __call__(self, t1, t2, Zv) -> np.ndarray:
        """G at points -> (..., 3, 3)."""
        return self._numeric(t1, t2, Zv)

    def thickened(self, t1, t2, Zv) -> np.ndarray:
        """G of the shell thickened for the growth path at points -> (..., 3, 3):
        ``problem.growth_thickened`` (an exact design's first-order expansion) or G itself."""
        return self._thickened(t1, t2, Zv)

    def coefficient(self):
        """An NGSolve (3, 3) CoefficientFunction of the parameter-box coordinates, or None."""
        if self.symbolic is None:
            return None
        return matrix_to_cf(self.symbolic)
