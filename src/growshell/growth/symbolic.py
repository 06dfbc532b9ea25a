"""Symbolic helpers: simplification that knows the parameter domain.

SymPy cannot know that ``cos(9*pi/40*(theta2 - 2))`` is positive on ``0 <= theta2 <= 4``,
so ``sqrt(E)`` stays ``8*Abs(cos(...))``.  :func:`refine_on_domain` decides the sign of
every ``Abs`` argument by sampling it over the domain (edges included) and removes the
``Abs`` where the sign is constant, which gives the paper's printed forms (``Eq:ExampleSphere``).
"""

from __future__ import annotations

import numpy as np
import sympy

from growshell.expressions import THETA, numeric_function
from growshell.geometry.simplification import simplify_within

__all__ = ["refine_on_domain", "simplify_growth_function", "lambdify_scalar", "evaluate_with_limits"]


def lambdify_scalar(expr: sympy.Expr, symbols=THETA):
    """Vectorised NumPy function of ``expr`` broadcasting constants to the input shape."""
    function = numeric_function(symbols, expr)

    def evaluate(*args):
        args = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in args))
        with np.errstate(all="ignore"):
            value = np.asarray(function(*args))
        if np.iscomplexobj(value):
            value = np.where(np.abs(value.imag) > 0, np.nan, value.real)
        return np.broadcast_to(value.astype(float), args[0].shape).copy()

    return evaluate


def _constant_sign(expr: sympy.Expr, samples: tuple[np.ndarray, np.ndarray], symbols) -> int:
    """+1 or -1 if ``expr`` has one sign on the samples (zeros allowed), else 0."""
    values = lambdify_scalar(expr, symbols)(*samples)
    if not np.all(np.isfinite(values)):
        return 0
    scale = float(np.max(np.abs(values))) if values.size else 0.0
    slack = 1e-12 * scale
    if np.all(values >= -slack):
        return 1
    if np.all(values <= slack):
        return -1
    return 0


def refine_on_domain(
    expr: sympy.Expr, samples: tuple[np.ndarray, np.ndarray], symbols=THETA, rounds: int = 4
) -> sympy.Expr:
    """Replace ``Abs(a)`` by ``a`` or ``-a`` and ``sign(a)`` by ``+-1`` where ``a`` keeps its sign.

    Parameters
    ----------
    expr : sympy.Expr
        Expression in ``symbols``.
    samples : tuple of two ndarrays of equal shape
        Parameter values covering the domain, edges included.
    """
    for _ in range(rounds):
        replacements = {}
        for node in expr.atoms(sympy.Abs, sympy.sign):
            (arg,) = node.args
            if not arg.free_symbols <= set(symbols):
                continue
            sign = _constant_sign(arg, samples, symbols)
            if sign:
                replacements[node] = sign * arg if isinstance(node, sympy.Abs) else sympy.Integer(sign)
        if not replacements:
            break
        expr = expr.xreplace(replacements)
    return expr


def simplify_growth_function(
    expr: sympy.Expr, samples: tuple[np.ndarray, np.ndarray], max_ops: int = 600
) -> sympy.Expr:
    """Simplify a growth function for printing: domain-aware ``Abs`` removal, then ``simplify``.

    Large expressions (more than ``max_ops`` operations) are only refined, not simplified,
    and a simplification that takes too long is given up (:func:`simplify_within`), so
    that the design stays fast for complicated targets.
    """
    expr = refine_on_domain(sympy.sympify(expr), samples)
    if expr.count_ops() <= max_ops:
        expr = simplify_within(expr)
        expr = refine_on_domain(expr, samples)
    return expr


def evaluate_with_limits(function, theta1: np.ndarray, theta2: np.ndarray, step: float) -> np.ndarray:
    """Evaluate ``function(theta1, theta2)``, replacing removable singularities by limits.

    Where the value is not finite (e.g. ``sin(pi*t)/sin(pi*t/2)`` at ``t = 0``), the
    limit is taken as the mean of the values at ``theta +- step`` along theta2, then
    theta1 (second-order accurate for a smooth continuation).  Points that stay
    non-finite are left NaN for the caller to report.
    """
    value = function(theta1, theta2)
    bad = ~np.isfinite(value)
    for offset in ((0.0, step), (step, 0.0), (step, step)):
        if not bad.any():
            break
        t1, t2 = theta1[bad], theta2[bad]
        plus = function(t1 + offset[0], t2 + offset[1])
        minus = function(t1 - offset[0], t2 - offset[1])
        value[bad] = 0.5 * (plus + minus)
        bad = ~np.isfinite(value)
    return value
