"""sympy expressions and growth tables as NGSolve coefficient functions.

The mesh of the simulation is the parameter box ``Omega_r x [0, 2h]``, so its coordinates
``x, y, z`` are ``theta1, theta2, Z``; symbols are matched by *name* (``theta1``,
``theta2``, ``Z``), whatever their assumptions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import sympy

from growshell.errors import ExpressionError
from growshell.expressions import numeric_function
from growshell.fem.model.symbols import COORDINATE_OF

__all__ = ["sympy_to_cf", "matrix_to_cf", "coordinate_cfs", "TableInterpolant", "lambdify_matrix"]


def coordinate_cfs() -> dict:
    """Symbol name -> ngsolve coordinate function of the parameter box."""
    import ngsolve as ngs

    coords = (ngs.x, ngs.y, ngs.z)
    return {name: coords[i] for name, i in COORDINATE_OF.items()}


class _Converter:
    def __init__(self, variables: Mapping[str, object]):
        import ngsolve as ngs

        self.ngs = ngs
        self.variables = dict(variables)
        self.cache: dict = {}
        f = ngs
        self.functions = {
            sympy.sin: f.sin, sympy.cos: f.cos, sympy.tan: f.tan, sympy.exp: f.exp,
            sympy.log: f.log, sympy.asin: f.asin, sympy.acos: f.acos, sympy.atan: f.atan,
            sympy.sinh: f.sinh, sympy.cosh: f.cosh, sympy.asinh: self._asinh,
            sympy.acosh: self._acosh, sympy.tanh: self._tanh, sympy.atanh: self._atanh,
            sympy.Abs: self._abs, sympy.sign: self._sign, sympy.sec: lambda a: 1 / f.cos(a),
            sympy.csc: lambda a: 1 / f.sin(a), sympy.cot: lambda a: f.cos(a) / f.sin(a),
            sympy.erf: f.erf, sympy.floor: f.floor, sympy.ceiling: f.ceil,
        }

    # functions NGSolve lacks, written with the ones it has
    def _asinh(self, a):
        return self.ngs.log(a + self.ngs.sqrt(a * a + 1))

    def _acosh(self, a):
        return self.ngs.log(a + self.ngs.sqrt(a * a - 1))

    def _tanh(self, a):
        return self.ngs.sinh(a) / self.ngs.cosh(a)

    def _atanh(self, a):
        return 0.5 * self.ngs.log((1 + a) / (1 - a))

    def _abs(self, a):
        return self.ngs.IfPos(a, a, -a)

    def _sign(self, a):
        return self.ngs.IfPos(a, 1.0, self.ngs.IfPos(-a, -1.0, 0.0))

    def _pow(self, base, exponent: sympy.Expr):
        ngs = self.ngs
        if exponent.is_Integer:
            n = int(exponent)
            if n == 0:
                return ngs.CoefficientFunction(1.0)
            b = self(base)
            if abs(n) <= 8:  # repeated squaring: exact and cheap
                result, power, k = None, b, abs(n)
                while k:
                    if k & 1:
                        result = power if result is None else result * power
                    k >>= 1
                    if k:
                        power = power * power
                return result if n > 0 else 1 / result
            return b ** float(n) if n > 0 else 1 / (b ** float(-n))
        if exponent == sympy.Rational(1, 2):
            return ngs.sqrt(self(base))
        if exponent == sympy.Rational(-1, 2):
            return 1 / ngs.sqrt(self(base))
        if exponent.is_Rational and exponent.q == 2:
            return self._pow(base, sympy.Integer(exponent.p // 2)) * ngs.sqrt(self(base)) if exponent > 0 \
                else 1 / self._pow(base, -exponent)
        if base == sympy.E:
            return ngs.exp(self(exponent))
        if exponent.is_number:
            return self(base) ** float(exponent)
        return ngs.exp(self(exponent) * ngs.log(self(base)))

    def __call__(self, expr):
        expr = sympy.sympify(expr)
        key = expr
        if key in self.cache:
            return self.cache[key]
        cf = self._convert(expr)
        self.cache[key] = cf
        return cf

    def _convert(self, expr):
        ngs = self.ngs
        if expr.is_Number or expr.is_NumberSymbol or (expr.is_number and not expr.free_symbols):
            value = complex(sympy.N(expr, 17))
            if abs(value.imag) > 1e-14 * max(1.0, abs(value.real)) or not math.isfinite(value.real):
                raise ExpressionError(f"expression {expr} is not a finite real number")
            return ngs.CoefficientFunction(value.real)
        if expr.is_Symbol:
            if expr.name not in self.variables:
                raise ExpressionError(f"unknown symbol {expr.name!r} in a growth expression")
            return self.variables[expr.name]
        if expr.is_Add:
            terms = [self(a) for a in expr.args]
            out = terms[0]
            for t in terms[1:]:
                out = out + t
            return out
        if expr.is_Mul:
            num, den = [], []
            for a in expr.args:
                if a.is_Pow and a.exp.is_Integer and a.exp < 0:
                    den.append(a.base ** (-a.exp))
                else:
                    num.append(a)
            out = None
            for a in num:
                out = self(a) if out is None else out * self(a)
            if out is None:
                out = ngs.CoefficientFunction(1.0)
            if den:
                d = None
                for a in den:
                    d = self(a) if d is None else d * self(a)
                out = out / d
            return out
        if expr.is_Pow:
            return self._pow(expr.base, expr.exp)
        if isinstance(expr, sympy.Piecewise):
            return self._piecewise(expr.args)
        if isinstance(expr, (sympy.Max, sympy.Min)):
            args = [self(a) for a in expr.args]
            out = args[0]
            for a in args[1:]:
                out = ngs.IfPos(out - a, out, a) if isinstance(expr, sympy.Max) else ngs.IfPos(out - a, a, out)
            return out
        if isinstance(expr, sympy.atan2):
            return ngs.atan2(self(expr.args[0]), self(expr.args[1]))
        func = self.functions.get(expr.func)
        if func is not None and len(expr.args) == 1:
            return func(self(expr.args[0]))
        raise ExpressionError(f"cannot compile {expr.func.__name__} ({expr}) into a coefficient function")

    def _piecewise(self, pieces):
        ngs = self.ngs
        (value, cond), rest = pieces[0], pieces[1:]
        if cond is sympy.true or cond == True:  # noqa: E712
            return self(value)
        if not rest:
            raise ExpressionError(f"Piecewise without an otherwise branch: {pieces}")
        other = self._piecewise(rest)
        if isinstance(cond, (sympy.StrictGreaterThan, sympy.GreaterThan)):
            return ngs.IfPos(self(cond.lhs - cond.rhs), self(value), other)
        if isinstance(cond, (sympy.StrictLessThan, sympy.LessThan)):
            return ngs.IfPos(self(cond.rhs - cond.lhs), self(value), other)
        raise ExpressionError(f"cannot compile the condition {cond}")


def sympy_to_cf(expr, variables: Mapping[str, object] | None = None, *, _converter=None):
    """An NGSolve CoefficientFunction equal to the sympy expression ``expr``.

    ``variables`` maps symbol names to coefficient functions (default: theta1 -> x,
    theta2 -> y, Z -> z of the parameter box).  Supports numbers, ``pi``, ``E``, + - * /,
    powers (integer powers by repeated products, half-integer powers by ``sqrt``), sin cos
    tan exp log asin acos atan atan2 sinh cosh tanh asinh acosh atanh Abs sign Min Max
    Piecewise.  Raises :class:`growshell.errors.ExpressionError` for anything else.
    """
    conv = _converter or _Converter(variables if variables is not None else coordinate_cfs())
    return conv(expr)


def matrix_to_cf(matrix, variables: Mapping[str, object] | None = None):
    """A (rows x cols) matrix-valued CoefficientFunction of a sympy Matrix (shared subterms)."""
    import ngsolve as ngs

    M = sympy.Matrix(matrix)
    conv = _Converter(variables if variables is not None else coordinate_cfs())
    comps = tuple(conv(M[i, j]) for i in range(M.rows) for j in range(M.cols))
    return ngs.CoefficientFunction(comps, dims=(M.rows, M.cols))


def lambdify_matrix(matrix, names=("theta1", "theta2", "Z")):
    """A numpy function ``f(t1, t2, Z) -> (..., rows, cols)`` of a sympy Matrix."""
    M = sympy.Matrix(matrix)
    by_name = {s.name: s for s in M.free_symbols}
    syms = [by_name.get(n, sympy.Symbol(n)) for n in names]
    comps = [[numeric_function(syms, M[i, j]) for j in range(M.cols)] for i in range(M.rows)]

    def evaluate(t1, t2, Zv):
        t1, t2, Zv = np.broadcast_arrays(np.asarray(t1, float), np.asarray(t2, float), np.asarray(Zv, float))
        out = np.empty(t1.shape + M.shape)
        for i in range(M.rows):
            for j in range(M.cols):
                out[..., i, j] = np.broadcast_to(comps[i][j](t1, t2, Zv), t1.shape)
        return out

    return evaluate


class TableInterpolant:
    """Bicubic spline interpolation of a growth table ``G = G0 + Z G1`` on a theta grid.

    Parameters
    ----------
    theta1 (n1,), theta2 (n2,), G0 (n1, n2, 3, 3), G1 (n1, n2, 3, 3)
    """

    def __init__(self, theta1, theta2, G0, G1):
        from scipy.interpolate import RectBivariateSpline

        self.theta1 = np.asarray(theta1, float)
        self.theta2 = np.asarray(theta2, float)
        k1 = min(3, self.theta1.size - 1)
        k2 = min(3, self.theta2.size - 1)
        self._splines = []
        for table in (np.asarray(G0, float), np.asarray(G1, float)):
            self._splines.append([[RectBivariateSpline(self.theta1, self.theta2, table[:, :, i, j], kx=k1, ky=k2)
                                   for j in range(3)] for i in range(3)])

    def __call__(self, t1, t2, Zv) -> np.ndarray:
        """G at the points (arrays of one shape) -> (..., 3, 3)."""
        t1, t2, Zv = np.broadcast_arrays(np.asarray(t1, float), np.asarray(t2, float), np.asarray(Zv, float))
        a = np.clip(t1.ravel(), self.theta1[0], self.theta1[-1])
        b = np.clip(t2.ravel(), self.theta2[0], self.theta2[-1])
        out = np.empty((a.size, 3, 3))
        z = Zv.ravel()
        for i in range(3):
            for j in range(3):
                out[:, i, j] = self._splines[0][i][j].ev(a, b) + z * self._splines[1][i][j].ev(a, b)
        return out.reshape(t1.shape + (3, 3))
