"""The change of variables theta -> eta of the general case (section 3.2, steps 4-5 of 3.3).

Two kinds of maps ``eta(theta)`` (``Eq:Transformation1``, ``Eq:eta1eta2``) share one
interface, a callable ``coords(theta1, theta2) -> (eta, J)`` with ``eta`` S + (2,) and
``J[..., beta, alpha] = d eta^beta / d theta^alpha`` S + (2, 2):

- :class:`AnalyticCoordinates`: the case file's ``[change_of_variables]`` (the paper's map
  of the Cereus forbesii spiralis), differentiated symbolically; :func:`check_coordinates`
  rejects a map whose eta-curves are not lines of curvature or whose Jacobian is not
  positive, naming ``change_of_variables.eta1`` / ``.eta2``;
- :class:`CurvatureLineCoordinates` from :func:`numeric_coordinates`: integrated lines of
  curvature, as follows.

No inverse ``theta(eta)`` is needed numerically: ``x*_{,eta} = x_{,theta} J^-1`` and the
fundamental forms of ``x*(eta)`` follow by the tensor transformation rules
(:func:`target_in_eta`).

Numeric construction
--------------------
``eta2`` is constant along the lines of the first principal family (tangent ``d1``, the
eta1-curves) and ``eta1`` along those of the second (tangent ``d2``): the transport
equations ``grad(eta2) . d1 = 0`` and ``grad(eta1) . d2 = 0``.

*Families.*  The principal directions are taken in the parameter plane, ``v = (v^1, v^2)``
with ``d = v^alpha x_{,alpha}`` a unit vector.  Family 1 (the eta1-curves) is the one
closest to the theta1-curves on average; ties (the helicoid, whose lines of curvature bisect
its coordinate lines) go to ``kappa_max``.

*Seeds and normalisation.*  Each family is integrated as a fan of leaves ``s = phi(t, xi)``
over the parameter ``t = theta_tau`` along which its leaves drift least (and which they
cross transversally), from the seed line ``theta_tau = c_tau`` through the domain centre,
where the other parameter ``s`` equals ``xi``.  The free reparametrisations
``eta1 -> f(eta1)``, ``eta2 -> g(eta2)`` of the scheme are fixed by

    eta1 = eps1 * xi_2(theta),   eta2 = eps2 * xi_1(theta),

``xi_f(theta)`` being the seed parameter of the family-f leaf through ``theta``: each eta
equals (plus or minus) the seed coordinate along its seed line.  The signs make
``d(eta1, eta2)/d(theta1, theta2) > 0`` and ``d eta1/d theta1 + d eta2/d theta2 > 0`` at the
centre.  (The growth tensor does not depend on this choice; S_i and Omega_r* do.)

*Interpolant.*  ``phi`` is a tensor interpolant, Chebyshev in ``t`` and Chebyshev in ``xi``
(Fourier in ``xi`` for ``phi - xi`` when ``s`` is a periodic direction), fitted to leaves
integrated with DOP853 at round-off tolerance (dense output at the nodes).  A pilot run at
loose tolerance grows the xi range until the leaves cover Omega_r and predicts the numbers of
nodes from the decay of the coefficients; they grow until the tails are at round-off.
``xi(theta)`` is the exact inverse of the interpolant (safeguarded Newton) and
``d eta/d theta`` its exact derivative (``d xi/d s = 1/phi_xi``, ``d xi/d t =
-phi_t/phi_xi``), so that errors of the construction show in F, M of ``x*(eta)`` and in the
design checks: the principal directions themselves never enter the growth tensor.

Leaves that leave Omega_r before reaching their seed line are continued with the target's
formula (in a periodic direction this is the same surface); the excursion is reported.
Umbilic points in the domain or on the way, leaves that turn tangent to ``theta_tau =
const``, a formula that is not finite there, or a cover needing an absurd xi range raise
one-line errors.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import sympy

from growshell.errors import ChangeOfVariablesError, UmbilicPointError
from growshell.expressions import THETA
from growshell.geometry.curvature_line_integration import (
    MAX_NODES,
    TAIL,
    TRANSVERSAL,
    Chebyshev,
    FanSpec,
    Fourier,
    LeafFan,
    LeafSystem,
    Watch,
    derivative_evaluator,
    fundamentals,
    predict_modes,
    principal_frame,
    transversality,
    umbilic_cells,
)
from growshell.geometry.surface import inverse_2x2
from growshell.geometry.validation import curvature_scale, where_in_theta
from growshell.growth.symbolic import lambdify_scalar
from growshell.tolerances import TOL

__all__ = ["AnalyticCoordinates", "CurvatureLineCoordinates", "numeric_coordinates", "check_coordinates",
           "target_in_eta"]

log = logging.getLogger(__name__)


MAX_RANGE = 10.0  #: largest xi range of a fan relative to the domain extent along the seed


@dataclass
class _Fan:
    """State of one fan under construction."""

    spec: FanSpec
    t_basis: Chebyshev
    xi_basis: Chebyshev | Fourier
    n_t: int
    n_xi: int
    parts: list = field(default_factory=list)  # (xi, values) from the integrations

    def fit(self) -> LeafFan:
        t = self.t_basis.nodes(self.n_t)
        xi = np.concatenate([p[0] for p in self.parts])
        phi = np.concatenate([p[1](t) for p in self.parts], axis=1)
        nodes = self.xi_basis.nodes(self.n_xi)
        index = np.array([int(np.argmin(np.abs(xi - v))) for v in nodes])
        phi = phi[:, index] - (nodes if isinstance(self.xi_basis, Fourier) else 0.0)
        coef = self.xi_basis.coefficients(self.t_basis.coefficients(phi, 0), 1)
        return LeafFan(self.spec.tau, self.t_basis, self.xi_basis, coef)

    def fresh_nodes(self, n_xi: int) -> np.ndarray:
        """Nodes of size ``n_xi`` not yet integrated."""
        done = np.concatenate([p[0] for p in self.parts]) if self.parts else np.empty(0)
        nodes = self.xi_basis.nodes(n_xi)
        if not done.size:
            return nodes
        return nodes[np.min(np.abs(nodes[:, None] - done[None, :]), 1) > 1e-12 * self.xi_basis.span]


def _cover(system: LeafSystem, fans: list[_Fan], bounds) -> None:
    """Grow the xi ranges of the Chebyshev fans until their leaves cover Omega_r."""
    for _ in range(8):
        pending = [f for f in fans if not isinstance(f.xi_basis, Fourier)]
        specs = [FanSpec(f.spec.family, f.spec.tau, f.xi_basis.nodes(f.n_xi)) for f in pending]
        grown = False
        for f, spec, values in zip(pending, specs, system.integrate(specs)):
            f.parts = [(spec.xi, values)]
            (s_lo, s_hi), t = bounds[1 - f.spec.tau], f.t_basis.nodes(f.n_t)
            span, margin = s_hi - s_lo, 0.02 * (s_hi - s_lo)
            phi = values(t)  # columns in descending xi
            below, above = np.max(phi[:, -1]) - (s_lo - margin), (s_hi + margin) - np.min(phi[:, 0])
            if below > 0.5 * margin or above > 0.5 * margin:  # (half the margin is slack)
                lo, hi = f.xi_basis.range
                mean = np.min((phi[:, 0] - phi[:, -1]) / (hi - lo))
                grow = lambda gap: 1.25 * gap / mean + margin if gap > 0.5 * margin else 0.0  # noqa: E731
                lo, hi = lo - grow(below), hi + grow(above)
                if not hi - lo <= MAX_RANGE * span:
                    raise ChangeOfVariablesError(
                        f"target.position: the {f.spec.family} lines of curvature through the domain do not all "
                        f"reach their seed line theta{f.spec.tau + 1} = {0.5 * sum(bounds[f.spec.tau]):.6g} within "
                        f"{MAX_RANGE:g} domain widths: Omega_r* is ill-formed; split the domain or give "
                        "[change_of_variables]")
                f.xi_basis, grown = Chebyshev((lo, hi)), True
        if not grown:
            return
    raise ChangeOfVariablesError("target.position: could not cover the domain with lines of curvature")


def build_fans(evaluate, specs: list[tuple[str, int, float | None, float]], bounds, kappa_scale: float,
               resolution: tuple[int, int] | None = None, rtol: float = 1e-13) -> tuple[list[LeafFan], Watch]:
    """Integrate fans of leaves and fit their :class:`LeafFan` interpolants.

    Parameters
    ----------
    evaluate : callable
        :func:`derivative_evaluator` of the target.
    specs : list of (family, tau, period, drift)
        ``family`` in {"kappa_max", "kappa_min"}; leaves parametrised by ``theta_(tau+1)``;
        ``period`` of the seed direction ``theta_(2-tau)`` if periodic (Fourier in xi), else
        None; ``drift``: expected transverse drift of the leaves from the seed to the domain
        edges (first guess of how far the xi range extends beyond the domain).
    bounds : ((a1, b1), (a2, b2))
        Omega_r.
    resolution : None or (n_t, n_xi)
        Fixed numbers of t nodes and of leaves per fan (convergence studies); None: a pilot
        run at loose tolerance predicts them from the decay of the coefficients, and they
        grow until the tails are below :data:`TAIL`.
    """
    watch = Watch()
    fans = []
    for family, tau, period, drift in specs:
        (s_lo, s_hi), margin = bounds[1 - tau], 0.02 * (bounds[1 - tau][1] - bounds[1 - tau][0])
        basis = Fourier(s_lo, period) if period else Chebyshev((s_lo - margin - drift, s_hi + margin + drift))
        n_t, n_xi = resolution or (33, 16 if period else 17)
        fans.append(_Fan(FanSpec(family, tau, np.empty(0)), Chebyshev(tuple(bounds[tau])), basis, n_t, n_xi))
    pilot_rtol = max(rtol, 1e-9)
    pilot = LeafSystem(evaluate, bounds, kappa_scale, pilot_rtol, watch)
    _cover(pilot, fans, bounds)
    for f in fans:
        if isinstance(f.xi_basis, Fourier):
            f.parts = [(f.xi_basis.nodes(f.n_xi), pilot.integrate([FanSpec(f.spec.family, f.spec.tau,
                                                                          f.xi_basis.nodes(f.n_xi))])[0])]
        if resolution is None:  # predicted sizes from the pilot's coefficients (noise floor ~ its tolerance)
            C = np.abs(f.fit().coef) / f.xi_basis.span
            floor = 30 * pilot_rtol
            f.n_t = min(Chebyshev.size(int(1.1 * predict_modes(C.max(1), TAIL, floor)) + 4), MAX_NODES)
            need = int(1.1 * predict_modes(f.xi_basis.modes(C.max(0)), TAIL, floor)) + 4
            f.n_xi = min(f.xi_basis.size(need), MAX_NODES - isinstance(f.xi_basis, Fourier))
        f.parts = []
    final = LeafSystem(evaluate, bounds, kappa_scale, rtol, watch)
    while True:
        todo = [(f, f.fresh_nodes(f.n_xi)) for f in fans]
        todo = [(f, xi) for f, xi in todo if xi.size]
        specs_now = [FanSpec(f.spec.family, f.spec.tau, xi) for f, xi in todo]
        for (f, xi), values in zip(todo, final.integrate(specs_now) if specs_now else []):
            f.parts.append((xi, values))
        result = [f.fit() for f in fans]
        if resolution is not None:
            return result, watch
        grow = False
        for f, fan in zip(fans, result):
            tail_t, tail_xi = fan.tail
            if tail_t <= TAIL and tail_xi <= TAIL:
                continue
            if (tail_t > TAIL and f.n_t >= MAX_NODES) or (tail_xi > TAIL and f.n_xi >= MAX_NODES - 1):
                raise ChangeOfVariablesError(
                    f"target.position: could not resolve the {f.spec.family} lines of curvature (tails "
                    f"{tail_t:.2g}, {tail_xi:.2g} with {f.n_t} x {f.n_xi} nodes); the target may be close to an "
                    f"umbilic point (smallest (kappa1 - kappa2)/kappa = {watch.gap:.3g} at theta = "
                    f"({watch.gap_at[0]:.6g}, {watch.gap_at[1]:.6g}))")
            if tail_t > TAIL:
                f.n_t = min(2 * f.n_t - 1, MAX_NODES)
            if tail_xi > TAIL:
                f.n_xi = min(2 * f.n_xi - (0 if isinstance(f.xi_basis, Fourier) else 1),
                             MAX_NODES - isinstance(f.xi_basis, Fourier))
            grow = True
        if not grow:
            log.debug("fans: %s, %d evaluations", [(f.n_t, f.n_xi) for f in fans], watch.evaluations)
            return result, watch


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
    """Numeric curvature-line coordinates (construction and normalisation: the module notes).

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


def _umbilic_message(gap, kappa, sample, scale) -> str:
    k = np.unravel_index(np.nanargmin(gap), gap.shape)
    if np.nanmax(gap) < TOL.umbilic:
        shape = "a plane" if np.nanmax(np.abs(kappa)) < TOL.umbilic * scale else "a sphere"
        return (f"target.position: every point is umbilic (kappa1 = kappa2 = {kappa[k]:.6g}, {shape}), so the lines "
                "of curvature are undefined; parametrise the target by an orthogonal net (F = 0) instead")
    return (f"target.position: umbilic point (kappa1 = kappa2 = {kappa[k]:.6g}) at {where_in_theta(sample, k)}: the "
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
        Closed theta directions (:func:`growshell.geometry.surface.closed_directions`).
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
        t1, t2 = (0.5 * (q[i, j] + q[i + 1, j + 1]) for q in (sample.theta1, sample.theta2))
        raise UmbilicPointError(
            f"target.position: umbilic point in the domain near theta = ({t1:.6g}, {t2:.6g}) (the principal "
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
    log.debug("numeric change of variables: %s; %s", coords.normalisation, coords.report)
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
    Jinv = inverse_2x2(J)  # d theta^alpha / d eta^beta, row alpha
    frame = np.stack([target.g1, target.g2], -2)  # rows x_{,alpha}
    L, M, N = target.second_fundamental_form
    b = np.stack([np.stack([L, M], -1), np.stack([M, N], -1)], -2)
    with np.errstate(all="ignore"):
        tangents = np.einsum("...ab,...ai->...bi", Jinv, frame)
        bs = np.einsum("...ab,...ac,...cd->...bd", Jinv, b, Jinv)
        gs = np.einsum("...ai,...bi->...ab", tangents, tangents)
        E = np.stack([gs[..., 0, 0], gs[..., 1, 1]], -1)
        root = np.sqrt(E[..., 0] * E[..., 1])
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
    frame = np.stack([target.g1, target.g2], -2)
    L, M, N = target.second_fundamental_form
    with np.errstate(all="ignore"):
        tp = np.einsum("...ab,...bi,...i->...a", target.inverse_metric, frame, Tp)  # parameter components of T'
        II = (L * t[..., 0] * tp[..., 0] + M * (t[..., 0] * tp[..., 1] + t[..., 1] * tp[..., 0])
              + N * t[..., 1] * tp[..., 1])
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
            at = np.unravel_index(np.argmax(bad), bad.shape)
            raise ChangeOfVariablesError(f"{source}.eta{k + 1}: not a finite real number at {where_in_theta(target, at)}")
    det = np.linalg.det(J)
    with np.errstate(all="ignore"):  # the sine of the angle between grad eta1 and grad eta2, any scale of each
        rows = J / np.abs(J).max(-1, keepdims=True)
        rows = rows / np.linalg.norm(rows, axis=-1, keepdims=True)
        relative = np.where(keep, np.linalg.det(rows), np.inf)
    worst = np.unravel_index(np.argmin(relative), relative.shape)
    tol = TOL.curvature_line if coords.kind == "analytic" else TOL.self_check
    if not relative[worst] > TOL.regular:
        where = where_in_theta(target, worst)
        if relative[worst] < -TOL.regular:
            raise ChangeOfVariablesError(
                f"{source}: the Jacobian d(eta1, eta2)/d(theta1, theta2) = {det[worst]:.3g} is negative at {where} "
                "(swap eta1 and eta2 or change the sign of one)")
        raise ChangeOfVariablesError(
            f"{source}: the Jacobian d(eta1, eta2)/d(theta1, theta2) vanishes at {where} (eta1 and eta2 are "
            "constant along the same curves there)")
    net = target_in_eta(target, J)
    f_rel, m_rel = (float(np.nanmax(np.where(keep, net[k], 0.0))) for k in ("F_relative", "M_relative"))
    if coords.kind == "analytic" and (f_rel > tol or m_rel > tol):
        parts = []
        for k in (0, 1):
            defect = np.where(keep, _level_set_defect(target, J[..., k, :]), 0.0)
            at = np.unravel_index(np.nanargmax(defect), defect.shape)
            if defect[at] > tol:
                parts.append(f"change_of_variables.eta{k + 1}: the curves eta{k + 1} = const are not lines of "
                             f"curvature of the target (defect {defect[at]:.3g} at {where_in_theta(target, at)})")
        head = "; ".join(parts) or "change_of_variables: the eta-curves are not lines of curvature of the target"
        raise ChangeOfVariablesError(
            f"{head}; in eta coordinates max |F|/sqrt(EG) = {f_rel:.3g}, max |M|/sqrt(EG) = {m_rel:.3g} relative "
            f"to the curvature scale (tolerance {tol:g})")
    return {"kind": coords.kind, "max_F_relative": f_rel, "max_M_relative": m_rel,
            "min_jacobian_relative": float(relative[worst]), "tolerance": tol,
            "passed": bool(f_rel <= tol and m_rel <= tol)}

