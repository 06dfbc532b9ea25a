"""Growth exact in the thickness: ``G^T G`` equal to the target shell metric at every Z.

The paper's ``Eq:GT1`` and ``Eq:GT2`` are first order in Z.  The reference shell
``X = s + Z n`` and the target shell ``x + Z n_t`` are linear in Z, so their Jacobians are
``J_X = X0 + Z X1`` and ``J_x = x0 + Z x1`` exactly, and the pulled-back target metric

    C(Z) = J_X^-T J_x^T J_x J_X^-1

is known at every Z; the exact growth is its symmetric root ``G(Z) = sqrt(C(Z))`` (the polar
decomposition of ``J_x J_X^-1``, rotation dropped: an isotropic law sees G only through
``G^T G``).  ``G(0) = G0`` and ``dG/dZ(0) = G1`` are those of the first-order design's
stretch, so ``growth.csv`` keeps its meaning.

Special case (an orthogonal curvature-line net on both sides): ``x,a + Z n_t,a = (1 - Z kappa_t,a) x,a``
and ``s,a + Z n,a = (1 - Z kappa_a) s,a`` (Rodrigues), so each growth function is a rational
function of Z,

    lambda1(Z) = (lambda1_0 + Z (lambda1_1 - kappa1 lambda1_0)) / (1 - kappa1 Z),

(the same for lambda2 with kappa2), which expands to ``lambda1_0 + Z lambda1_1 + O(Z^2)``
(``Eq:GF1``, ``Eq:GF3``); :func:`exact_special_functions` gives them symbolically and
:func:`exact_special_tensor` the Cartesian ``G(theta, Z)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import sympy

from growshell.expressions import Z
from growshell.geometry import ParametricSurface
from growshell.growth.metric_design import shell_jacobians

__all__ = ["ExactGrowth", "exact_stretch_function", "first_order_stretch_function", "exact_growth_of_surfaces",
           "exact_special_functions", "exact_special_tensor",
           "metric_through_thickness", "shell_metric", "THICKNESS_ORDERS"]

#: ``[design] thickness_order``: the paper's first order, or exact at every Z.
THICKNESS_ORDERS = ("first", "exact")


@dataclass(frozen=True)
class ExactGrowth:
    """The exact-in-thickness growth of a design.

    Attributes
    ----------
    kind : str
        ``"symbolic"`` (special case: rational in Z) or ``"numeric"`` (the root of ``C(Z)``).
    G : callable
        ``(theta1, theta2, Z) -> (..., 3, 3)``.
    tensor : sympy.Matrix or None
        Cartesian ``G(theta1, theta2, Z)`` (special case).
    functions : dict of str to sympy.Expr
        ``lambda1(Z)``, ``lambda2(Z)`` (special case), for ``summary.json``.
    first_order : callable or None
        ``G(0) + Z dG/dZ(0)`` at any points, the growth of a shell thickened for the growth
        path (``path_thickness_factor``): the exact growth of a ``c`` times thicker shell is the
        root of the metric of ``x + c Z n_t``, which folds where ``c 2h |kappa_t| >= 1``.
    """

    kind: str
    G: Callable
    tensor: sympy.Matrix | None = None
    functions: dict | None = None
    first_order: Callable | None = None


def shell_metric(X0, X1, x0, x1, Zv) -> np.ndarray:
    """``C(Z) = J_X^-T J_x^T J_x J_X^-1`` with ``J = J0 + Z J1``; ``Zv`` a number or an array of the points' shape."""
    Zv = np.asarray(Zv, float)[..., None, None]
    JX, Jx = X0 + Zv * X1, x0 + Zv * x1
    B = np.linalg.inv(JX)
    return np.swapaxes(B, -1, -2) @ np.swapaxes(Jx, -1, -2) @ Jx @ B


def _root(C: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (C + np.swapaxes(C, -1, -2)))
    return (V * np.sqrt(np.where(w > 0, w, np.nan))[..., None, :]) @ np.swapaxes(V, -1, -2)


def exact_stretch_function(reference: ParametricSurface, target: ParametricSurface) -> Callable:
    """``G(theta1, theta2, Z) = sqrt(C(Z))`` at any points (numeric; NaN where ``C`` is singular)."""

    def G(t1, t2, Zv):
        t1, t2, Zv = np.broadcast_arrays(*(np.asarray(a, float) for a in (t1, t2, Zv)))
        X0, X1 = shell_jacobians(reference.evaluate(t1, t2))
        x0, x1 = shell_jacobians(target.evaluate(t1, t2))
        return _root(shell_metric(X0, X1, x0, x1, Zv))

    return G


def first_order_stretch_function(reference: ParametricSurface, target: ParametricSurface) -> Callable:
    """``U0 + Z U1``, the expansion of :func:`exact_stretch_function` to first order in Z."""
    from growshell.growth.metric_design import metric_of_jacobians, stretch_of_metric

    def G(t1, t2, Zv):
        t1, t2, Zv = np.broadcast_arrays(*(np.asarray(a, float) for a in (t1, t2, Zv)))
        U0, U1 = stretch_of_metric(*metric_of_jacobians(*shell_jacobians(reference.evaluate(t1, t2)),
                                                        *shell_jacobians(target.evaluate(t1, t2))))
        return U0 + Zv[..., None, None] * U1

    return G


def first_order_tensor(tensor: sympy.Matrix) -> sympy.Matrix:
    """``G(0) + Z dG/dZ(0)`` of a Cartesian tensor in Z."""
    return tensor.subs(Z, 0) + Z * sympy.diff(tensor, Z).subs(Z, 0)


def exact_growth_of_surfaces(reference: ParametricSurface, target: ParametricSurface) -> "ExactGrowth":
    """The numeric exact growth of two surfaces and its first-order expansion."""
    return ExactGrowth("numeric", exact_stretch_function(reference, target),
                       first_order=first_order_stretch_function(reference, target))


def exact_special_functions(reference: ParametricSurface, functions) -> dict[str, sympy.Expr]:
    """``lambda1(Z)``, ``lambda2(Z)`` of the special case, exact in Z (module docstring)."""
    E_r, _, G_r = reference.first_fundamental_form
    L_r, _, N_r = reference.second_fundamental_form
    kappa1, kappa2 = sympy.simplify(L_r / E_r), sympy.simplify(N_r / G_r)
    lam1 = (functions.lambda1_0 + Z * (functions.lambda1_1 - kappa1 * functions.lambda1_0)) / (1 - kappa1 * Z)
    lam2 = (functions.lambda2_0 + Z * (functions.lambda2_1 - kappa2 * functions.lambda2_0)) / (1 - kappa2 * Z)
    return {"lambda1(Z)": sympy.simplify(lam1), "lambda2(Z)": sympy.simplify(lam2)}


def exact_special_tensor(reference: ParametricSurface, exact: dict[str, sympy.Expr]) -> sympy.Matrix:
    """Cartesian ``G(theta1, theta2, Z)`` of ``Eq:GT1`` with the exact growth functions."""
    E_r, _, G_r = reference.first_fundamental_form
    g1, g2 = reference.tangents
    n = reference.normal
    return (exact["lambda1(Z)"] / sympy.sqrt(E_r) * (g1 * g1.T / E_r)
            + exact["lambda2(Z)"] / sympy.sqrt(G_r) * (g2 * g2.T / G_r) + n * n.T)


def metric_through_thickness(G: Callable, reference: ParametricSurface, target: ParametricSurface,
                             theta1: np.ndarray, theta2: np.ndarray, Zs, mask=None) -> dict:
    """Largest relative residual of ``G^T G = C(Z)`` over the grid at each of the ``Zs``."""
    T1, T2 = np.meshgrid(theta1, theta2, indexing="ij")
    X0, X1 = shell_jacobians(reference.evaluate(T1, T2))
    x0, x1 = shell_jacobians(target.evaluate(T1, T2))
    out = {}
    for Zv in Zs:
        C = shell_metric(X0, X1, x0, x1, np.full(T1.shape, Zv))
        Gz = G(T1, T2, np.full(T1.shape, Zv))
        res = np.linalg.norm(np.swapaxes(Gz, -1, -2) @ Gz - C, axis=(-2, -1)) / np.maximum(
            1.0, np.linalg.norm(C, axis=(-2, -1)))
        if mask is not None:
            res = np.where(mask, res, np.nan)
        out[f"{Zv:.6g}"] = float(np.nanmax(res))
    return out


def _lambdify_tensor(tensor: sympy.Matrix) -> Callable:
    from growshell.expressions import THETA1, THETA2

    entries = [sympy.lambdify((THETA1, THETA2, Z), e, "numpy") for e in tensor]

    def G(t1, t2, Zv):
        t1, t2, Zv = np.broadcast_arrays(*(np.asarray(a, float) for a in (t1, t2, Zv)))
        with np.errstate(all="ignore"):
            out = [np.broadcast_to(np.asarray(f(t1, t2, Zv), float), t1.shape) for f in entries]
        return np.stack(out, axis=-1).reshape(t1.shape + (3, 3))

    return G


def z_values(thickness: float, samples: int) -> np.ndarray:
    """``samples`` values of Z evenly over ``[0, 2h]`` (0, h and 2h among them for odd counts)."""
    return np.linspace(0.0, thickness, samples)


def attach_exact(design):
    """A first-order :class:`~growshell.growth.result.Design` with its exact-in-thickness growth
    (``exact``) and the check ``metric_exact`` (``G^T G = C(Z)`` at 0, h, 2h and the
    ``z_samples``)."""
    from dataclasses import replace

    from growshell.growth.validity import report_failed_checks, verdict

    case = design.case
    if design.functions is not None:
        functions = exact_special_functions(design.reference, design.functions)
        tensor = exact_special_tensor(design.reference, functions)
        exact = ExactGrowth("symbolic", _lambdify_tensor(tensor), tensor, functions,
                            first_order=_lambdify_tensor(first_order_tensor(tensor)))
    else:
        exact = exact_growth_of_surfaces(design.reference, design.target)
    Zs = sorted(set(np.round(np.concatenate([z_values(case.thickness, case.z_samples),
                                             [0.0, case.thickness / 2, case.thickness]]), 15)))
    T1, T2 = design.grid
    area = design.target.evaluate(T1, T2).area_element
    finite = np.all(np.isfinite(design.G0), axis=(-2, -1)) & (area > 1e-6 * np.nanmax(area))  # poles skipped
    residuals = metric_through_thickness(exact.G, design.reference, design.target, design.theta1, design.theta2,
                                         Zs, mask=finite)
    checks = {**design.checks, "metric_exact": verdict({f"Z={k}": v for k, v in residuals.items()})}
    report_failed_checks(case.name, {"metric_exact": checks["metric_exact"]})
    return replace(design, exact=exact, checks=checks)
