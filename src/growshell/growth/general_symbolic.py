"""Symbolic results of the general case for an analytic change of variables.

With the case's ``[change_of_variables]`` the first-order tensors of ``Eq:GT2`` are
formed symbolically in theta1, theta2, and the growth functions of the paper's G_1
(``Eq:G1``, printed as ``Eq:G1e1``) in eta1, eta2 where the map can be inverted
(:func:`invert_map`), else in theta.
"""

from __future__ import annotations

import numpy as np
import sympy

from growshell.expressions import THETA, Z
from growshell.geometry.simplification import simplify_within
from growshell.growth.change_of_variables import AnalyticCoordinates
from growshell.growth.result import GeneralSymbolic
from growshell.growth.symbolic import lambdify_scalar, refine_on_domain, simplify_growth_function

__all__ = ["symbolic_general", "invert_map", "ETA1", "ETA2", "ETA"]

ETA1, ETA2 = sympy.Symbol("eta1", real=True), sympy.Symbol("eta2", real=True)
ETA = (ETA1, ETA2)


def _tidy(expr: sympy.Expr) -> sympy.Expr:
    """``asinh(sinh(a)) -> a``, ``atanh(tanh(a)) -> a``, ``log(exp(a)) -> a`` (valid for real ``a``)."""
    pairs = ((sympy.asinh, sympy.sinh), (sympy.atanh, sympy.tanh), (sympy.log, sympy.exp))
    for outer, inner in pairs:
        expr = expr.replace(lambda e, o=outer, i=inner: isinstance(e, o) and isinstance(e.args[0], i),
                            lambda e: e.args[0].args[0])
    return expr


def _simplify(expr: sympy.Expr, max_ops: int = 300) -> sympy.Expr:
    """``trigsimp`` (which keeps hyperbolic forms such as the paper's) for small expressions."""
    return simplify_within(expr, sympy.trigsimp) if sympy.count_ops(expr) <= max_ops else expr


def invert_map(eta1: sympy.Expr, eta2: sympy.Expr, samples) -> dict | None:
    """``{theta1: expr(eta), theta2: expr(eta)}`` inverting an analytic map, or None.

    Only maps that are affine in one theta (``eta = f(theta_k) + c theta_l`` with constant
    ``c``, as the paper's) are inverted: a constant combination of eta1, eta2 then depends
    on one theta only and two univariate ``solve`` calls suffice.  The inverse is verified
    numerically on ``samples``.
    """
    for k in (1, 0):  # eliminate theta_(k+1)
        tk, tl = THETA[k], THETA[1 - k]
        c1, c2 = sympy.diff(eta1, tk), sympy.diff(eta2, tk)
        if c1.free_symbols or c2.free_symbols:
            continue
        w = sympy.Dummy("w", real=True)
        combo = sympy.expand(c2 * eta1 - c1 * eta2)
        if tk in combo.free_symbols or combo == 0:
            continue
        try:
            roots = sympy.solve(sympy.Eq(combo, w), tl, check=False, simplify=False)
            if not roots:
                continue
            back = eta1 if c1 != 0 else eta2
            for root in roots:
                tl_eta = _tidy(root.subs(w, c2 * ETA1 - c1 * ETA2))
                tk_roots = sympy.solve(sympy.Eq(back.subs(tl, tl_eta), ETA1 if c1 != 0 else ETA2), tk,
                                       check=False, simplify=False)
                for r in tk_roots:
                    inverse = {tl: tl_eta, tk: simplify_within(_tidy(r))}
                    if _verify_inverse(eta1, eta2, inverse, samples):
                        return inverse
        except (NotImplementedError, ValueError, TypeError):
            continue
    return None


def _verify_inverse(eta1, eta2, inverse, samples) -> bool:
    t1, t2 = (np.ravel(s)[:: max(1, np.size(s) // 200)] for s in samples)
    e1, e2 = lambdify_scalar(eta1)(t1, t2), lambdify_scalar(eta2)(t1, t2)
    back = [lambdify_scalar(inverse[t], ETA)(e1, e2) for t in THETA]
    scale = max(np.ptp(t1), np.ptp(t2), 1.0)
    return bool(np.all(np.abs(back[0] - t1) <= 1e-9 * scale) and np.all(np.abs(back[1] - t2) <= 1e-9 * scale))


def symbolic_general(reference, target, coords: AnalyticCoordinates, samples, eta_grid) -> GeneralSymbolic:
    """Symbolic results of the general case for an analytic map (:class:`GeneralSymbolic`).

    The tensors are the first order of ``Eq:GT2``; the G_1 functions (``Eq:G1``, printed as
    ``Eq:G1e1``) are in ``eta1, eta2`` (real symbols) and Z, or in theta where the map could
    not be inverted.
    """
    simp = lambda e: simplify_growth_function(e, samples)  # noqa: E731
    J = coords.jacobian_symbolic
    Jinv = J.inv().applyfunc(sympy.cancel)
    x = target.tangents
    xs = [x[0] * Jinv[0, b] + x[1] * Jinv[1, b] for b in (0, 1)]
    E = [simp(v.dot(v)) for v in xs]
    L, M, N = target.second_fundamental_form
    bs = Jinv.T * sympy.Matrix([[L, M], [M, N]]) * Jinv
    kappa_t = [simp(bs[b, b] / E[b]) for b in (0, 1)]
    E_r = [reference.first_fundamental_form[0], reference.first_fundamental_form[2]]
    kappa = [reference.second_fundamental_form[0] / E_r[0], reference.second_fundamental_form[2] / E_r[1]]
    kappa = [sympy.cancel(k) for k in kappa]
    g, n = reference.tangents, reference.normal
    G0, G1 = n * n.T, sympy.zeros(3, 3)
    for b in (0, 1):
        root = simp(sympy.sqrt(E[b] / E_r[b]))
        for a in (0, 1):
            basis = g[b] * g[a].T / E_r[a]
            G0 += simp(root * J[b, a]) * basis
            G1 += simp(root * J[b, a] * (kappa[a] - kappa_t[b])) * basis
    inverse = invert_map(coords.eta1, coords.eta2, samples)
    to_eta = {THETA[0]: ETA1, THETA[1]: ETA2}
    functions, eta_samples = {}, (eta_grid[..., 0], eta_grid[..., 1])
    for b in (0, 1):
        star_E, star_k = E_r[b].subs(to_eta, simultaneous=True), kappa[b].subs(to_eta, simultaneous=True)
        if inverse is not None:
            E_b, kt_b = (sympy.sympify(q).subs(inverse, simultaneous=True) for q in (E[b], kappa_t[b]))
            tidy = lambda e: refine_on_domain(_simplify(refine_on_domain(_tidy(e), eta_samples, ETA)),  # noqa: E731
                                              eta_samples, ETA)
        else:
            E_b, kt_b = E[b], kappa_t[b]  # keep theta: S_i quantities at eta(theta)
            at_eta = {THETA[0]: coords.eta1, THETA[1]: coords.eta2}
            star_E, star_k = E_r[b].subs(at_eta, simultaneous=True), kappa[b].subs(at_eta, simultaneous=True)
            tidy = simp
        ratio = tidy(sympy.sqrt(E_b / star_E))
        functions[f"g{b + 1}(eta) (x) g^{b + 1}(eta)"] = ratio + Z * ratio * tidy(star_k - kt_b)
    names = list(functions)
    text = " + ".join(f"[{sympy.sstr(functions[k])}] {k}" for k in names) + " + n(eta) (x) n(eta)"
    return GeneralSymbolic(tensors=(G0, G1), G1_functions=functions, G1_text="G_1 = " + text,
                           G1_variables="eta" if inverse is not None else "theta",
                           inverse_map=None if inverse is None else {str(k): v for k, v in inverse.items()})
