"""The change of variables theta -> eta of the general case (section 3.2, steps 4-5 of 3.3).

Two kinds of maps ``eta(theta)`` (``Eq:Transformation1``, ``Eq:eta1eta2``) share one
interface, a callable ``coords(theta1, theta2) -> (eta, J)`` with ``eta`` S + (2,) and
``J[..., beta, alpha] = d eta^beta / d theta^alpha`` S + (2, 2):

- :class:`AnalyticCoordinates`: the case file's ``[change_of_variables]`` (the paper's map
  of the Cereus forbesii spiralis), differentiated symbolically; :func:`check_coordinates`
  rejects a map whose eta-curves are not lines of curvature or whose Jacobian is not
  positive, naming ``change_of_variables.eta1`` / ``.eta2``;
- :class:`CurvatureLineCoordinates` from :func:`numeric_coordinates`: integrated lines of
  curvature (:mod:`growshell.geometry.curvature_lines`, which documents the normalisation).

No inverse ``theta(eta)`` is needed numerically: ``x*_{,eta} = x_{,theta} J^-1`` and the
fundamental forms of ``x*(eta)`` follow by the tensor transformation rules
(:func:`target_in_eta`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import sympy

from growshell.errors import ChangeOfVariablesError, UmbilicPointError
from growshell.expressions import THETA
from growshell.geometry.curvature_lines import (
    TRANSVERSAL,
    LeafFan,
    build_fans,
    derivative_evaluator,
    fundamentals,
    principal_frame,
    transversality,
    umbilic_cells,
)
from growshell.geometry.validation import curvature_scale
from growshell.growth.symbolic import lambdify_scalar
from growshell.tolerances import TOL

__all__ = ["AnalyticCoordinates", "CurvatureLineCoordinates", "numeric_coordinates", "check_coordinates",
           "target_in_eta", "detect_periodic"]

log = logging.getLogger(__name__)


def _where(sample, index) -> str:
    return f"theta = ({sample.theta1[index]:.6g}, {sample.theta2[index]:.6g})"


@dataclass(frozen=True)
class AnalyticCoordinates:
    """``eta = (eta1(theta), eta2(theta))`` given as SymPy expressions in THETA1, THETA2."""

    eta1: sympy.Expr
    eta2: sympy.Expr
    kind = "analytic"
    normalisation = "as given in [change_of_variables]"

    @cached_property
    def jacobian_symbolic(self) -> sympy.Matrix:
        """``d eta^beta / d theta^alpha`` (row beta, column alpha)."""
        return sympy.Matrix([[sympy.diff(e, t) for t in THETA] for e in (self.eta1, self.eta2)])

    @cached_property
    def _numeric(self):
        return [lambdify_scalar(e) for e in (self.eta1, self.eta2, *self.jacobian_symbolic)]

    def __call__(self, theta1, theta2):
        values = [f(theta1, theta2) for f in self._numeric]
        return np.stack(values[:2], -1), np.stack(values[2:], -1).reshape(values[0].shape + (2, 2))

    @property
    def report(self) -> dict:
        return {"eta1": str(self.eta1), "eta2": str(self.eta2)}


@dataclass(frozen=True)
class CurvatureLineCoordinates:
    """Numeric curvature-line coordinates (normalisation: :mod:`growshell.geometry.curvature_lines`).

    Attributes
    ----------
    fans : tuple of two LeafFan
        ``fans[0]`` gives eta1 (leaves of the eta2-curve family), ``fans[1]`` gives eta2.
    signs : tuple of two int
        ``eta1 = signs[0] xi(fans[0])``, ``eta2 = signs[1] xi(fans[1])``.
    families : tuple of two str
        Principal family (``"kappa_max"`` / ``"kappa_min"``) of the eta1- and eta2-curves.
    excursion : tuple of two float
        Farthest excursion of the leaves outside Omega_r in theta1 and theta2, relative to
        the domain extents (0 inside; never counted in a periodic direction).
    """

    fans: tuple[LeafFan, LeafFan]
    signs: tuple[int, int]
    families: tuple[str, str]
    bounds: tuple[tuple[float, float], tuple[float, float]]
    periodic: tuple[bool, bool]
    excursion: tuple[float, float]
    evaluations: int = 0
    kind = "numeric"

    def __call__(self, theta1, theta2):
        eta, jac = [], []
        for fan, sign in zip(self.fans, self.signs):
            xi, grad = fan.xi_of(theta1, theta2)
            eta.append(sign * xi)
            jac.append(sign * grad)
        return np.stack(eta, -1), np.stack(jac, -2)

    @property
    def normalisation(self) -> str:
        parts = []
        for k, (fan, sign) in enumerate(zip(self.fans, self.signs)):
            c = 0.5 * sum(self.bounds[fan.tau])
            parts.append(f"eta{k + 1} = {'' if sign > 0 else '-'}theta{2 - fan.tau} on the seed line "
                         f"theta{fan.tau + 1} = {c:.6g}")
        return "; ".join(parts) + (f" (eta1-curves: {self.families[0]} lines of curvature, "
                                   f"eta2-curves: {self.families[1]})")

    @property
    def report(self) -> dict:
        fans = {f"eta{k + 1}": {"along": f"theta{f.tau + 1}", "nodes": int(f.coef.shape[0]),
                                "leaves": int(f.coef.shape[1]), "basis": "fourier" if f.periodic else "chebyshev",
                                "tails": [float(v) for v in f.tail]} for k, f in enumerate(self.fans)}
        return {"families": list(self.families), "fans": fans, "excursion": list(self.excursion),
                "evaluations": int(self.evaluations)}


def detect_periodic(*samples, rtol: float = 1e-9) -> tuple[bool, bool]:
    """Whether each theta direction closes up: position and tangents equal at both ends."""
    out = []
    for axis in (0, 1):
        closed = True
        for s in samples:
            size = float(np.ptp(s.r.reshape(-1, 3), axis=0).max()) or 1.0
            for name in ("r", "g1", "g2"):
                a, b = np.take(getattr(s, name), 0, axis), np.take(getattr(s, name), -1, axis)
                scale = size if name == "r" else max(float(np.abs(getattr(s, name)).max()), 1e-300)
                closed &= bool(np.all(np.abs(a - b) <= rtol * scale))
        out.append(closed)
    return tuple(out)


def _umbilic_message(gap, kappa, sample, scale) -> str:
    k = np.unravel_index(np.nanargmin(gap), gap.shape)
    if np.nanmax(gap) < TOL.umbilic:
        shape = "a plane" if np.nanmax(np.abs(kappa)) < TOL.umbilic * scale else "a sphere"
        return (f"target.position: every point is umbilic (kappa1 = kappa2 = {kappa[k]:.6g}, {shape}), so the lines "
                "of curvature are undefined; parametrise the target by an orthogonal net (F = 0) instead")
    return (f"target.position: umbilic point (kappa1 = kappa2 = {kappa[k]:.6g}) at {_where(sample, k)}: the "
            "principal directions are undefined there, so lines of curvature cannot serve as coordinates "
            "(Eq:Transformation1); choose a domain free of umbilic points or give [change_of_variables]")


def _parameter_along(v, E, G, W, bounds) -> int:
    """Index ``tau`` of the parameter to integrate the leaves of direction field ``v`` over.

    Among the parameters whose lines ``theta_tau = const`` the leaves cross transversally
    everywhere on the grid, the one with the smallest drift of the leaves (largest slope
    ``|v_s / v_tau|`` times half the t extent, relative to the s extent).
    """
    scores = []
    for tau in (0, 1):
        sine = float(np.nanmin(transversality(v, E, G, W, tau)))
        with np.errstate(all="ignore"):
            slope = float(np.nanmax(np.abs(v[..., 1 - tau] / v[..., tau])))
        extent = [hi - lo for lo, hi in bounds]
        drift = slope * 0.5 * extent[tau] / extent[1 - tau]
        scores.append((sine > 10 * TRANSVERSAL, -drift if sine > 10 * TRANSVERSAL else sine))
    return int(max((0, 1), key=lambda tau: scores[tau]))


def numeric_coordinates(target, sample, bounds, periodic=(False, False), resolution=None,
                        rtol: float = 1e-13) -> CurvatureLineCoordinates:
    """Curvature-line coordinates of ``target`` over the box ``bounds`` by integrated leaves.

    Parameters
    ----------
    target : ParametricSurface
    sample : SurfaceSample
        The target on the design grid (umbilic check, choice of families and seeds).
    bounds : ((a1, b1), (a2, b2))
    periodic : (bool, bool)
        Closed theta directions (:func:`detect_periodic`).
    resolution : None or (n_t, n_xi)
        Fixed nodes along the leaves and leaves per family; None refines automatically.

    Raises
    ------
    UmbilicPointError, ChangeOfVariablesError
    """
    E, F, G, L, M, N, W = fundamentals(sample.g1, sample.g2, sample.r11, sample.r12, sample.r22)
    v_max, v_min, k_max, k_min = principal_frame(E, F, G, L, M, N, W)
    scale = curvature_scale(sample)
    gap = (k_max - k_min) / scale
    if not np.nanmin(gap) >= TOL.umbilic:
        raise UmbilicPointError(_umbilic_message(gap, k_max, sample, scale))
    cells = umbilic_cells(E, F, G, L, M, N, W)
    if cells.any():
        i, j = np.argwhere(cells)[0]
        t = [0.5 * (sample.theta1[i, j] + sample.theta1[i + 1, j + 1]), 0.5 * (sample.theta2[i, j] + sample.theta2[i + 1, j + 1])]
        raise UmbilicPointError(
            f"target.position: umbilic point in the domain near theta = ({t[0]:.6g}, {t[1]:.6g}) (the principal "
            "directions turn around it; smallest (kappa1 - kappa2)/kappa nearby "
            f"{np.nanmin(gap[i:i + 2, j:j + 2]):.3g}): lines of curvature cannot serve as coordinates there; "
            "choose a domain free of umbilic points")
    cosine = lambda v: float(np.mean(np.abs(v[..., 0] * E + v[..., 1] * F) / np.sqrt(E)))  # noqa: E731
    first = "kappa_max" if cosine(v_max) >= cosine(v_min) - 1e-9 else "kappa_min"
    families = (first, "kappa_min" if first == "kappa_max" else "kappa_max")
    fields = {"kappa_max": v_max, "kappa_min": v_min}
    taus = {fam: _parameter_along(fields[fam], E, G, W, bounds) for fam in families}
    evaluate = derivative_evaluator(target)
    centre = [np.array([0.5 * (a + b)]) for a, b in bounds]
    vc = dict(zip(("kappa_max", "kappa_min"), principal_frame(*fundamentals(*evaluate(*centre)))[:2]))

    def covector(fam):  # d xi at the centre: omega(v) = 0, omega_s = 1
        tau, v = taus[fam], vc[fam][0]
        omega = np.ones(2)
        omega[tau] = -v[1 - tau] / v[tau]
        return omega

    rows = np.stack([covector(families[1]), covector(families[0])])  # eta1 from family 2, eta2 from family 1
    sigma = 1 if np.linalg.det(rows) > 0 else -1
    eps1 = 1 if rows[0, 0] + sigma * rows[1, 1] >= 0 else -1
    specs = []
    for fam in (families[1], families[0]):  # eta1 from the leaves of family 2, eta2 from family 1
        tau, v = taus[fam], fields[fam]
        extent = bounds[1 - tau][1] - bounds[1 - tau][0]
        with np.errstate(all="ignore"):
            drift = float(np.nanmax(np.abs(v[..., 1 - tau] / v[..., tau]))) * 0.5 * (bounds[tau][1] - bounds[tau][0])
        specs.append((fam, tau, extent if periodic[1 - tau] else None, min(drift, extent)))
    fans, watch = build_fans(evaluate, specs, bounds, scale, resolution, rtol)
    excursion = [0.0, 0.0]  # of the leaves through the grid points, on their way to the seed
    for fan in fans:
        s_axis = 1 - fan.tau
        if not periodic[s_axis]:
            theta = (sample.theta1, sample.theta2)
            xi, _ = fan.xi_of(*theta)
            excursion[s_axis] = max(excursion[s_axis],
                                    fan.excursion(xi.ravel(), theta[fan.tau].ravel(), bounds[s_axis]))
    coords = CurvatureLineCoordinates(tuple(fans), (eps1, eps1 * sigma), families,
                                      tuple(map(tuple, bounds)), tuple(periodic), tuple(excursion),
                                      watch.evaluations)
    log.info("numeric change of variables: %s; %s", coords.normalisation, coords.report)
    return coords


def target_in_eta(target, J: np.ndarray) -> dict[str, np.ndarray]:
    """Fundamental quantities of ``x*(eta) = x(theta(eta))`` from a sample in theta.

    ``x*_{,beta} = x_{,alpha} (J^-1)^alpha_beta`` and ``b*_{beta gamma} = (J^-T b J^-1)``.

    Returns
    -------
    dict
        ``tangents`` S + (2, 3) (``x*_{,eta1}``, ``x*_{,eta2}``), ``E`` S + (2,) (E and G of
        ``x*``), ``kappa`` S + (2,) (``L/E``, ``N/G``), ``F_relative`` and ``M_relative`` S
        (``|F|/sqrt(EG)``, ``|M|/(c sqrt(EG))`` with the curvature scale c).
    """
    Jinv = np.linalg.inv(J)  # d theta^alpha / d eta^beta, row alpha
    frame = np.stack([target.g1, target.g2], -2)  # rows x_{,alpha}
    tangents = np.einsum("...ab,...ai->...bi", Jinv, frame)
    L, M, N = target.second_fundamental_form
    b = np.stack([np.stack([L, M], -1), np.stack([M, N], -1)], -2)
    bs = np.einsum("...ab,...ac,...cd->...bd", Jinv, b, Jinv)
    gs = np.einsum("...ai,...bi->...ab", tangents, tangents)
    E = np.stack([gs[..., 0, 0], gs[..., 1, 1]], -1)
    root = np.sqrt(E[..., 0] * E[..., 1])
    with np.errstate(all="ignore"):
        return {"tangents": tangents, "E": E, "kappa": np.stack([bs[..., 0, 0], bs[..., 1, 1]], -1) / E,
                "F_relative": np.abs(gs[..., 0, 1]) / root,
                "M_relative": np.abs(bs[..., 0, 1]) / (curvature_scale(target) * root)}


def _level_set_defect(target, gradient: np.ndarray) -> np.ndarray:
    """How far the curves ``eta = const`` are from lines of curvature, shape S.

    With ``T`` the tangent of the level curve (``grad(eta) . T = 0``) and ``T' = n x T``,
    ``|II(T, T')| / (|T|^2 c)``: zero exactly on lines of curvature (c: curvature scale).
    """
    t = np.stack([-gradient[..., 1], gradient[..., 0]], -1)  # parameter components of T
    T = t[..., :1] * target.g1 + t[..., 1:] * target.g2
    Tp = np.cross(target.n, T)
    inv = np.linalg.inv(target.metric)
    frame = np.stack([target.g1, target.g2], -2)
    tp = np.einsum("...ab,...bi,...i->...a", inv, frame, Tp)  # parameter components of T'
    L, M, N = target.second_fundamental_form
    II = L * t[..., 0] * tp[..., 0] + M * (t[..., 0] * tp[..., 1] + t[..., 1] * tp[..., 0]) + N * t[..., 1] * tp[..., 1]
    with np.errstate(all="ignore"):
        return np.abs(II) / (np.einsum("...i,...i->...", T, T) * curvature_scale(target))


def check_coordinates(coords, target, eta: np.ndarray, J: np.ndarray, mask: np.ndarray | None = None) -> dict:
    """Validate a change of variables on the grid; return its report (JSON-ready).

    Raises :class:`ChangeOfVariablesError` naming ``change_of_variables.eta1`` / ``.eta2``
    (analytic maps) or the construction (numeric) when a map is not finite, when its
    eta-curves are not lines of curvature (F, M of ``x*`` not 0 within the tolerance), or
    when the Jacobian ``d(eta1, eta2)/d(theta1, theta2)`` is not positive.
    """
    keep = np.ones(eta.shape[:-1], bool) if mask is None else mask
    source = "change_of_variables" if coords.kind == "analytic" else "numeric change of variables"
    for k in (0, 1):
        bad = ~(np.isfinite(eta[..., k]) & np.all(np.isfinite(J[..., k, :]), -1)) & keep
        if bad.any():
            raise ChangeOfVariablesError(
                f"{source}.eta{k + 1}: not a finite real number at {_where(target, np.unravel_index(np.argmax(bad), bad.shape))}")
    det = np.linalg.det(J)
    size = np.abs(J).reshape(J.shape[:-2] + (4,)).max(-1) ** 2
    relative = np.where(keep, det / size, np.inf)
    worst = np.unravel_index(np.argmin(relative), relative.shape)
    tol = TOL.curvature_line if coords.kind == "analytic" else TOL.self_check
    if not relative[worst] > TOL.regular:
        raise ChangeOfVariablesError(
            f"{source}: the Jacobian d(eta1, eta2)/d(theta1, theta2) = {det[worst]:.3g} is not positive at "
            f"{_where(target, worst)}" + (" (swap eta1 and eta2 or change the sign of one)" if det[worst] < 0 else
                                          " (eta1 and eta2 are constant along the same curves)"))
    net = target_in_eta(target, J)
    f_rel, m_rel = (float(np.nanmax(np.where(keep, net[k], 0.0))) for k in ("F_relative", "M_relative"))
    if coords.kind == "analytic" and (f_rel > tol or m_rel > tol):
        defects = [float(np.nanmax(np.where(keep, _level_set_defect(target, J[..., k, :]), 0.0))) for k in (0, 1)]
        wrong = [f"change_of_variables.eta{k + 1}" for k in (0, 1) if defects[k] > tol] or ["change_of_variables"]
        raise ChangeOfVariablesError(
            f"{', '.join(wrong)}: the eta-curves are not lines of curvature of the target "
            f"(in eta coordinates max |F|/sqrt(EG) = {f_rel:.3g}, max |M|/sqrt(EG) = {m_rel:.3g} relative to the "
            f"curvature scale, tolerance {tol:g}; level-curve defects {defects[0]:.3g}, {defects[1]:.3g})")
    return {"kind": coords.kind, "max_F_relative": f_rel, "max_M_relative": m_rel,
            "min_jacobian_relative": float(relative[worst]), "tolerance": tol,
            "passed": bool(f_rel <= tol and m_rel <= tol)}


ETA1, ETA2 = sympy.Symbol("eta1", real=True), sympy.Symbol("eta2", real=True)
ETA = (ETA1, ETA2)


def _tidy(expr: sympy.Expr) -> sympy.Expr:
    """``asinh(sinh(a)) -> a`` and alike, valid for real ``a``."""
    pairs = ((sympy.asinh, sympy.sinh), (sympy.atan, sympy.tan), (sympy.atanh, sympy.tanh), (sympy.log, sympy.exp))
    for outer, inner in pairs:
        expr = expr.replace(lambda e, o=outer, i=inner: isinstance(e, o) and isinstance(e.args[0], i),
                            lambda e: e.args[0].args[0])
    return expr


def _simplify(expr: sympy.Expr, max_ops: int = 300) -> sympy.Expr:
    """``trigsimp`` (which keeps hyperbolic forms such as the paper's) for small expressions."""
    return sympy.trigsimp(expr) if sympy.count_ops(expr) <= max_ops else expr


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
                    inverse = {tl: tl_eta, tk: sympy.simplify(_tidy(r))}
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


def symbolic_general(reference, target, coords: AnalyticCoordinates, samples, eta_grid) -> dict:
    """Symbolic results of the general case for an analytic map.

    Returns
    -------
    dict
        ``symbolic_tensors``: Cartesian ``(G0, G1)`` 3x3 Matrices in theta1, theta2 (first
        order of ``Eq:GT2``); ``G1_functions``: the growth functions of the paper's G_1
        (``Eq:G1``, printed as ``Eq:G1e1``), ``{"g1(eta) (x) g^1(eta)": ..., "g2(eta) (x)
        g^2(eta)": ...}`` in ``eta1, eta2`` (real symbols) and Z, or in theta where the map
        could not be inverted; ``G1_text``; ``G1_variables`` ("eta" or "theta").
    """
    from growshell.growth.special import Z
    from growshell.growth.symbolic import refine_on_domain, simplify_growth_function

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
    return {"symbolic_tensors": (G0, G1), "G1_functions": functions, "G1_text": "G_1 = " + text,
            "G1_variables": "eta" if inverse is not None else "theta",
            "inverse_map": None if inverse is None else {str(k): v for k, v in inverse.items()}}
