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

import logging
from dataclasses import dataclass
from typing import Callable

import numpy as np
import sympy

from growshell.expressions import Z
from growshell.geometry import ParametricSurface
from growshell.geometry.simplification import simplify_within
from growshell.growth.metric_design import shell_jacobians
from growshell.settings import DEFAULTS, THICKNESS_ORDERS

log = logging.getLogger(__name__)

__all__ = ["ExactGrowth", "exact_stretch_function", "first_order_stretch_function", "exact_growth_of_surfaces",
           "exact_special_functions", "exact_special_tensor", "symmetric_root",
           "metric_through_thickness", "shell_metric", "THICKNESS_ORDERS", "first_order_misfit",
           "first_order_shape_error", "first_order_remainder", "attach_first_order_estimate", "shape_tolerance_of"]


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


def symmetric_root(C: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(0.5 * (C + np.swapaxes(C, -1, -2)))
    return (V * np.sqrt(np.where(w > 0, w, np.nan))[..., None, :]) @ np.swapaxes(V, -1, -2)


def exact_stretch_function(reference: ParametricSurface, target: ParametricSurface) -> Callable:
    """``G(theta1, theta2, Z) = sqrt(C(Z))`` at any points (numeric; NaN where ``C`` is singular)."""

    def G(t1, t2, Zv):
        t1, t2, Zv = np.broadcast_arrays(*(np.asarray(a, float) for a in (t1, t2, Zv)))
        X0, X1 = shell_jacobians(reference.evaluate(t1, t2))
        x0, x1 = shell_jacobians(target.evaluate(t1, t2))
        return symmetric_root(shell_metric(X0, X1, x0, x1, Zv))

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
    kappa1, kappa2 = simplify_within(L_r / E_r), simplify_within(N_r / G_r)
    lam1 = (functions.lambda1_0 + Z * (functions.lambda1_1 - kappa1 * functions.lambda1_0)) / (1 - kappa1 * Z)
    lam2 = (functions.lambda2_0 + Z * (functions.lambda2_1 - kappa2 * functions.lambda2_0)) / (1 - kappa2 * Z)
    return {"lambda1(Z)": simplify_within(lam1), "lambda2(Z)": simplify_within(lam2)}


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
    from growshell.expressions import THETA1, THETA2, numeric_function

    entries = [numeric_function((THETA1, THETA2, Z), e) for e in tensor]

    def G(t1, t2, Zv):
        t1, t2, Zv = np.broadcast_arrays(*(np.asarray(a, float) for a in (t1, t2, Zv)))
        with np.errstate(all="ignore"):
            out = [np.broadcast_to(np.asarray(f(t1, t2, Zv), float), t1.shape) for f in entries]
        return np.stack(out, axis=-1).reshape(t1.shape + (3, 3))

    return G


def z_values(thickness: float, samples: int, bottom: float = 0.0) -> np.ndarray:
    """``samples`` values of Z evenly over the shell, ``[bottom, bottom + 2h]`` (``[0, 2h]`` on the
    base; both faces and the middle among them for odd counts)."""
    return np.linspace(bottom, bottom + thickness, samples)


def attach_exact(design):
    """A first-order :class:`~growshell.growth.result.Design` with its exact-in-thickness growth
    (``exact``) and the check ``metric_exact`` (``G^T G = C(Z)`` at Z = 0, both faces, the middle
    and the ``z_samples``)."""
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
    bottom = case.z_bottom
    Zs = sorted(set(np.round(np.concatenate([z_values(case.thickness, case.z_samples, bottom),
                                             [0.0, bottom, bottom + case.thickness / 2, bottom + case.thickness]]),
                             15)))
    T1, T2 = design.grid
    area = design.target.evaluate(T1, T2).area_element
    finite = np.all(np.isfinite(design.G0), axis=(-2, -1)) & (area > 1e-6 * np.nanmax(area))  # poles skipped
    residuals = metric_through_thickness(exact.G, design.reference, design.target, design.theta1, design.theta2,
                                         Zs, mask=finite)
    checks = {**design.checks, "metric_exact": verdict({f"Z={k}": v for k, v in residuals.items()})}
    report_failed_checks(case.name, {"metric_exact": checks["metric_exact"]})
    return replace(design, exact=exact, checks=checks)


#: Gauss-Legendre points and weights on [0, 1]: the moments of the misfit through the thickness.
_GAUSS_POINTS = 0.5 * (1.0 + np.polynomial.legendre.leggauss(4)[0])
_GAUSS_WEIGHTS = 0.5 * np.polynomial.legendre.leggauss(4)[1]


def first_order_misfit(C: Callable, G_first: Callable, thickness: float,
                       bottom: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Membrane and bending misfit of a first-order design, per point: ``(|e_m|, |e_b|)``.

    ``C(Z)`` is the target shell metric and ``G_first(Z) = G0 + Z G1`` the design's growth,
    both ``(..., 3, 3)``.  The misfit strain ``e(Z) = (C - G^T G) / 2`` is O(Z^2); a thin shell
    takes its thickness average ``e_m = <e>`` as a strain of its surface and its first moment
    ``e_b = 12 <(Z - Z_m) e> / (2h)^2`` about the middle ``Z_m`` (a curvature, 1/length) as a
    change of its second fundamental form.  Frobenius norms; 4-point Gauss-Legendre quadrature
    over the shell ``[bottom, bottom + 2h]`` (``[0, 2h]`` on the base, ``[-h, h]`` on the middle).
    """
    e_m, e_b = 0.0, 0.0
    middle = bottom + 0.5 * thickness
    for t, w in zip(_GAUSS_POINTS, _GAUSS_WEIGHTS):
        Zv = bottom + t * thickness
        Gz = G_first(Zv)
        e = 0.5 * (C(Zv) - np.swapaxes(Gz, -1, -2) @ Gz)
        e_m = e_m + w * e
        e_b = e_b + w * 12.0 * (Zv - middle) / thickness ** 2 * e
    return np.linalg.norm(e_m, axis=(-2, -1)), np.linalg.norm(e_b, axis=(-2, -1))


#: ``shape error <~ FIRST_ORDER_SHAPE_FACTOR * (rms|e_b| D + rms|e_m|)`` of a first-order design
#: (D the target's bounding-box diagonal): a curvature misfit e_b bends a free shell by
#: ``e_b l^2 / 8`` over a span l; over the half diagonal l = D/2 that is ``e_b D / 32`` of D.
#: Measured against the FE (docs/benchmarks.md, "The first-order remainder"): an open half
#: cylinder grown into a vase 1.1 times below the estimate (6.1e-4 against 6.6e-4), the closed
#: Cereus 1.6-4 times, the morning glory 6-18 times and the trachea 18-30 times below it: an
#: upper estimate, closest for open shells, which bend freely.
FIRST_ORDER_SHAPE_FACTOR = 1.0 / 32.0


def first_order_shape_error(e_membrane: np.ndarray, e_bending: np.ndarray, diagonal: float,
                            weights: np.ndarray | None = None) -> float:
    """Estimated RMS shape error (of the bounding-box ``diagonal``) that the O(Z^2) remainder of a
    first-order design leaves (:func:`first_order_misfit`); ``weights``: area weights of the points."""
    ok = np.isfinite(e_membrane) & np.isfinite(e_bending)
    w = np.ones_like(e_membrane) if weights is None else np.asarray(weights, float)
    w = np.where(ok, w, 0.0)
    if not w.sum() > 0:
        return float("nan")

    def rms(a):
        return float(np.sqrt(np.sum(w * np.where(ok, a, 0.0) ** 2) / np.sum(w)))

    return FIRST_ORDER_SHAPE_FACTOR * (rms(e_bending) * diagonal + rms(e_membrane))


def first_order_remainder(C: Callable, G_first: Callable, thickness: float, diagonal: float,
                          weights: np.ndarray | None, tolerance: float, bottom: float = 0.0) -> dict:
    """The check ``first_order_remainder`` of a ``thickness_order = "first"`` design.

    The record (the RMS membrane and bending misfit, the estimated shape error, the
    ``shape_tolerance`` it is compared with) is a check against that limit
    (:func:`growshell.growth.validity.limit_check`): failed, with the reason and the fix, when
    the estimate exceeds the tolerance (the command line then exits with status 3).
    """
    from growshell.growth.validity import limit_check

    e_m, e_b = first_order_misfit(C, G_first, thickness, bottom)
    estimate = first_order_shape_error(e_m, e_b, diagonal, weights)
    record = {"membrane_misfit_max": float(np.nanmax(e_m)), "bending_misfit_max": float(np.nanmax(e_b)),
              "shape_error_estimate": estimate, "shape_tolerance": tolerance,
              "note": "upper estimate of the RMS shape error (of the bounding-box diagonal) that the O(Z^2) "
                      "remainder of the first-order design leaves: the FE errors measured 1 to 30 times "
                      "below it (closest for open shells)"}
    reason = None
    if estimate > tolerance:
        reason = (f"design.thickness_order = \"first\": the design's O(Z^2) remainder may leave a shape error "
                  f"of up to about {estimate:.1e}, above simulation.shape_tolerance = {tolerance:g}: "
                  f"[design] thickness_order = \"exact\" (the default) removes it")
    return limit_check(record, tolerance, reason)


def shape_tolerance_of(case) -> float:
    """The case's ``simulation.shape_tolerance`` (the default where it has no ``[simulation]``)."""
    return (case.simulation or DEFAULTS).shape_tolerance


def attach_first_order_estimate(design):
    """A ``thickness_order = "first"`` formula design with the check ``first_order_remainder``
    (:func:`first_order_remainder` on its grid, poles skipped), failed when the estimate exceeds
    the shape tolerance."""
    from dataclasses import replace

    from growshell.growth.validity import report_failed_checks

    T1, T2 = design.grid
    ref, tgt = design.reference.evaluate(T1, T2), design.target.evaluate(T1, T2)
    X0, X1 = shell_jacobians(ref)
    x0, x1 = shell_jacobians(tgt)
    area = ref.area_element
    weights = np.where(np.all(np.isfinite(design.G0), axis=(-2, -1)) & (area > 1e-6 * np.nanmax(area)), area, 0.0)
    diagonal = float(np.linalg.norm(np.ptp(tgt.r.reshape(-1, 3), axis=0)))
    with np.errstate(all="ignore"):
        record = first_order_remainder(lambda Zv: shell_metric(X0, X1, x0, x1, Zv), design.G_at,
                                       design.case.thickness, diagonal, weights, shape_tolerance_of(design.case),
                                       design.case.z_bottom)
    report_failed_checks(design.case.name, {"first_order_remainder": record})
    return replace(design, checks={**design.checks, "first_order_remainder": record})
