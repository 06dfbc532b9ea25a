"""The growth tensor of the general case (paper section 3.2, steps 4-7 of section 3.3).

When the target's parametric net is not a net of curvature lines (F != 0 or M != 0) the
scheme changes variables ``theta -> eta`` (:mod:`growshell.growth.change_of_variables`) so that
the eta-curves are the lines of curvature of ``x*(eta) = x(theta(eta))``, and splits the
growth in two steps through the intermediate surface S_i, ``s*(theta) = s(eta(theta))``
(``Eq:ParaESi1``, ``Eq:ParaESi2``, ``Eq:posiV``).  With ``J^beta_alpha = d eta^beta /
d theta^alpha``, quantities at eta starred (S_i: ``E*_beta``, ``kappa*_beta``), those of
``x*`` unstarred (``E_beta`` = E, G and ``kappa^t_beta`` = L/E, N/G) and the reference at
theta (``E_r alpha``, ``kappa_alpha``):

- ``Eq:FG0``: ``F0 = sum J^beta_alpha (1 - kappa*_beta Z)/(1 - kappa_alpha Z)
  g_beta(eta) (x) g^alpha(theta) + n(eta) (x) n(theta)``;
- ``Eq:G1``: ``G_1 = sum [1 + Z (kappa*_beta - kappa^t_beta)] sqrt(E_beta / E*_beta)
  g_beta(eta) (x) g^beta(eta) + n(eta) (x) n(eta)`` (the special case between S_i and S);
- ``Eq:QG``: ``G_1 F0 = Q G`` with the rotation ``Q = sum ghat_alpha(eta) (x) ghat_alpha(theta)
  + n(eta) (x) n(theta)`` (unit tangents);
- ``Eq:GT2``: ``G = sum [1 + Z (kappa*_beta - kappa^t_beta)] sqrt(E_beta / E_r beta)
  J^beta_alpha (1 - kappa*_beta Z)/(1 - kappa_alpha Z) g_beta(theta) (x) g^alpha(theta)
  + n (x) n``.

These are the paper's formulas for a reference whose metric and principal curvatures do not
change between theta and eta (the paper's cylinder: ``E* = E_r``, ``kappa* = kappa``, and
``g_beta(eta) (x) g^beta(theta)`` is then a rotation); written as above they hold for any
reference that is an orthogonal curvature-line net.  To first order in Z the intermediate
surface drops out:

    G0 = sum sqrt(E_beta/E_r beta) J^beta_alpha g_beta (x) g^alpha + n (x) n,
    G1 = sum sqrt(E_beta/E_r beta) J^beta_alpha (kappa_alpha - kappa^t_beta) g_beta (x) g^alpha.

Note the two meanings of "G1": the paper's tensor ``G_1`` of ``Eq:G1`` (here
:func:`intermediate_growth`) and the first-order coefficient ``Design.G1``.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from growshell.errors import ChangeOfVariablesError, ShellTooThickError
from growshell.geometry import SurfaceSample
from growshell.geometry.surface import closed_directions
from growshell.geometry.placement import DEFAULT_PLACEMENT, other_placement, placement_way_out, z_bottom, z_ends
from growshell.geometry.validation import check_regular, check_thickness, curvature_scale, numeric_failures_as
from growshell.growth import checks
from growshell.growth.base_surfaces import BaseSurfaces, sample_surfaces
from growshell.growth.change_of_variables import (
    AnalyticCoordinates,
    check_coordinates,
    numeric_coordinates,
    target_in_eta,
)
from growshell.growth.general_symbolic import symbolic_general
from growshell.growth.result import CoordinateChange, Design
from growshell.growth.tensor_algebra import frobenius, inverse, masked_max, outer, transpose
from growshell.growth.validity import (
    design_warnings,
    record_warnings,
    require_finite,
    report_failed_checks,
    require_passed,
    validity_margins,
    verdict,
)

__all__ = ["design_general", "ShellParts", "growth_tensor", "first_order", "deformation_F0",
           "intermediate_growth", "rotation_Q", "qg_residual", "stress_free_general"]

log = logging.getLogger(__name__)

EXCURSION_WARNING = 0.25  #: leaf excursion beyond Omega_r (fraction of its extent) that is worth a warning



def _dual(sample: SurfaceSample) -> tuple[np.ndarray, np.ndarray]:
    """Contravariant base vectors ``g^1, g^2``, each S + (3,)."""
    inv = sample.inverse_metric
    return (inv[..., 0, 0, None] * sample.g1 + inv[..., 0, 1, None] * sample.g2,
            inv[..., 1, 0, None] * sample.g1 + inv[..., 1, 1, None] * sample.g2)


def _net(sample: SurfaceSample) -> tuple[np.ndarray, np.ndarray]:
    """``(E, G)`` and ``(kappa1, kappa2) = (L/E, N/G)`` of an orthogonal curvature-line net, S + (2,)."""
    E, _, G = sample.first_fundamental_form
    L, _, N = sample.second_fundamental_form
    return np.stack([E, G], -1), np.stack([L / E, N / G], -1)


@dataclass(frozen=True)
class ShellParts:
    """Everything ``Eq:FG0`` to ``Eq:GT2`` need at a set of points (leading shape S).

    Attributes
    ----------
    reference : SurfaceSample
        S_r at theta.
    intermediate : SurfaceSample
        S_i: the reference formula at eta (``Eq:ParaESi2``).
    J : ndarray, S + (2, 2)
        ``d eta^beta / d theta^alpha`` (row beta).
    E, kappa_t : ndarray, S + (2,)
        E, G and L/E, N/G of the target in eta coordinates (:func:`target_in_eta`).
    """

    reference: SurfaceSample
    intermediate: SurfaceSample
    J: np.ndarray
    E: np.ndarray
    kappa_t: np.ndarray

    @cached_property
    def ref(self):
        """``(E_r, kappa, g_alpha, g^alpha, n)`` of S_r at theta."""
        E_r, kappa = _net(self.reference)
        return E_r, kappa, (self.reference.g1, self.reference.g2), _dual(self.reference), self.reference.n

    @cached_property
    def star(self):
        """``(E*, kappa*, g_beta(eta), g^beta(eta), n(eta))`` of S_i."""
        E_s, kappa_s = _net(self.intermediate)
        si = self.intermediate
        return E_s, kappa_s, (si.g1, si.g2), _dual(si), si.n


def _z(Z, shape):
    return np.broadcast_to(np.asarray(Z, float), shape)


def growth_tensor(p: ShellParts, Z) -> np.ndarray:
    """``Eq:GT2`` (general form, module notes): Cartesian G at thickness coordinate Z, S + (3, 3)."""
    E_r, kappa, g, g_up, n = p.ref
    _, kappa_s, _, _, _ = p.star
    Z = _z(Z, p.J.shape[:-2])
    out = outer(n, n)
    for b in (0, 1):
        grow = (1 + Z * (kappa_s[..., b] - p.kappa_t[..., b])) * np.sqrt(p.E[..., b] / E_r[..., b])
        for a in (0, 1):
            factor = grow * p.J[..., b, a] * (1 - kappa_s[..., b] * Z) / (1 - kappa[..., a] * Z)
            out = out + factor[..., None, None] * outer(g[b], g_up[a])
    return out


def first_order(p: ShellParts) -> tuple[np.ndarray, np.ndarray]:
    """``(G0, G1)`` with ``G = G0 + Z G1 + O(Z^2)``: value and Z-derivative of ``Eq:GT2`` at Z = 0."""
    E_r, kappa, g, g_up, n = p.ref
    G0, G1 = outer(n, n), np.zeros(p.J.shape[:-2] + (3, 3))
    for b in (0, 1):
        root = np.sqrt(p.E[..., b] / E_r[..., b])
        for a in (0, 1):
            basis = outer(g[b], g_up[a])
            G0 = G0 + (root * p.J[..., b, a])[..., None, None] * basis
            G1 = G1 + (root * p.J[..., b, a] * (kappa[..., a] - p.kappa_t[..., b]))[..., None, None] * basis
    return G0, G1


def deformation_F0(p: ShellParts, Z) -> np.ndarray:
    """``Eq:FG0``: the deformation gradient from K_r to K_i, S + (3, 3)."""
    _, kappa, _, g_up, n = p.ref
    _, kappa_s, g_s, _, n_s = p.star
    Z = _z(Z, p.J.shape[:-2])
    out = outer(n_s, n)
    for b in (0, 1):
        for a in (0, 1):
            factor = p.J[..., b, a] * (1 - kappa_s[..., b] * Z) / (1 - kappa[..., a] * Z)
            out = out + factor[..., None, None] * outer(g_s[b], g_up[a])
    return out


def intermediate_growth(p: ShellParts, Z) -> np.ndarray:
    """``Eq:G1``: the paper's growth tensor G_1 from K_i to K_t, S + (3, 3)."""
    E_s, kappa_s, g_s, g_s_up, n_s = p.star
    Z = _z(Z, p.J.shape[:-2])
    out = outer(n_s, n_s)
    for b in (0, 1):
        factor = (1 + Z * (kappa_s[..., b] - p.kappa_t[..., b])) * np.sqrt(p.E[..., b] / E_s[..., b])
        out = out + factor[..., None, None] * outer(g_s[b], g_s_up[b])
    return out


def rotation_Q(p: ShellParts) -> np.ndarray:
    """The rotation of ``Eq:QG``: ``sum ghat_alpha(eta) (x) ghat_alpha(theta) + n(eta) (x) n(theta)``."""
    E_r, _, g, _, n = p.ref
    E_s, _, g_s, _, n_s = p.star
    out = outer(n_s, n)
    for a in (0, 1):
        out = out + outer(g_s[a], g[a]) / np.sqrt(E_s[..., a] * E_r[..., a])[..., None, None]
    return out



def qg_residual(p: ShellParts, thickness: float, mask=None, bottom: float = 0.0) -> dict[str, float]:
    """Residual of ``Eq:QG`` (``G_1 F0 = Q G``) at the faces, the middle and Z = 0, and of ``Q^T Q = I``."""
    Q = rotation_Q(p)
    worst = 0.0
    for Z in sorted({*z_ends(thickness, bottom), bottom + 0.5 * thickness}):
        left = intermediate_growth(p, Z) @ deformation_F0(p, Z)
        worst = max(worst, masked_max(frobenius(left - Q @ growth_tensor(p, Z)) / frobenius(left), mask))
    orth = frobenius(np.swapaxes(Q, -1, -2) @ Q - np.eye(3))
    return {"residual": worst, "Q_orthogonality": masked_max(orth, mask)}


def stress_free_general(reference: SurfaceSample, target: SurfaceSample, G0, G1, mask=None) -> dict[str, float]:
    """``C^(0) - I`` and ``C^(1)`` of ``C = A^T A``, ``A = F G^-1`` (``Eq:Sufficient``), to first order in Z.

    ``F`` maps the reference shell ``s + Z n`` to the exact target shell ``x + Z n_t``:
    ``F = (K0 + Z K1)(J0 + Z J1)^-1`` with the shell Jacobians of
    :func:`growshell.growth.checks.shell_jacobians`.  ``C1`` is made dimensionless by the
    curvature scale; ``min_det_A0`` > 0 says that ``A^(0)`` is a rotation, not a reflection.
    """
    J0, J1 = checks.shell_jacobians(reference)
    K0, K1 = checks.shell_jacobians(target)
    with np.errstate(all="ignore"):
        J0i, G0i = inverse(J0), inverse(G0)
        A0 = K0 @ J0i @ G0i
        A1 = K1 @ J0i @ G0i - K0 @ J0i @ J1 @ J0i @ G0i - A0 @ G1 @ G0i
        C0, C1 = transpose(A0) @ A0, transpose(A0) @ A1 + transpose(A1) @ A0
    scale = curvature_scale(reference, target)
    return {"C0_minus_I": masked_max(frobenius(C0 - np.eye(3)), mask),
            "C1": masked_max(frobenius(C1), mask) / scale,
            "min_det_A0": -masked_max(-np.linalg.det(A0), mask)}


def _parts(reference, coords, ref: SurfaceSample, tgt: SurfaceSample, t1, t2, eta_J=None):
    """``(eta, J, S_i sample, ShellParts)`` at the points of the samples."""
    eta, J = coords(t1, t2) if eta_J is None else eta_J
    si = reference.evaluate(eta[..., 0], eta[..., 1])
    net = target_in_eta(tgt, J)
    return eta, J, si, ShellParts(ref, si, J, net["E"], net["kappa"])


def _exact_callable(reference, target, coords):
    """``G_exact(theta1, theta2, Z) -> (..., 3, 3)``: ``Eq:GT2`` anywhere in Omega_r."""

    def G_exact(theta1, theta2, Z=0.0):
        t1, t2, Zb = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float),
                                         np.asarray(Z, float))
        parts = _parts(reference, coords, reference.evaluate(t1, t2), target.evaluate(t1, t2), t1, t2)[-1]
        return growth_tensor(parts, Zb)

    return G_exact


def _seam(G0, G1, periodic, scale) -> dict | None:
    """Continuity of G across the seam of each closed theta direction, relative to |G0|."""
    jumps = []
    for axis in (k for k in (0, 1) if periodic[k]):
        first, last = (np.take(G0, i, axis) for i in (0, -1)), (np.take(G1, i, axis) for i in (0, -1))
        (a0, b0), (a1, b1) = first, last
        jump = np.maximum(frobenius(a0 - b0), frobenius(a1 - b1) / scale) / frobenius(a0)
        jumps.append(float(np.max(jump)))
    return verdict({"max_jump_relative": max(jumps)}) if jumps else None


def design_general(case, grid, timings=None, net_info=None, base=None, resolution=None, strict=True) -> Design:
    """Design the growth tensor of ``case`` by the general scheme (``Eq:GT2``).

    Parameters
    ----------
    case : growshell.case.Case
        With ``change_of_variables`` (analytic map) or without (numeric map).
    grid : (n1, n2)
    timings, net_info : dict, optional
        Timings so far and the target's F, M defects (from :func:`growshell.growth.design.design`).
    base : BaseSurfaces, optional
        :func:`growshell.growth.base_surfaces.sample_surfaces` output, to avoid sampling twice.
    resolution : (n_t, n_xi), optional
        Fixed resolution of the numeric change of variables (convergence studies).
    strict : bool
        Raise :class:`~growshell.growth.validity.SelfCheckError` when a check fails (False:
        return the design with its failed checks, for convergence studies).

    Returns
    -------
    Design
        ``scheme = "general"``; ``G0, G1`` (n1, n2, 3, 3) of ``Eq:GT2``; fields ``eta1, eta2``;
        surfaces ``reference, target, intermediate`` (n1, n2, 3); checks ``target_net``,
        ``eta_net`` (F, M of ``x*(eta)``), ``QG`` (``Eq:QG``), ``stress_free`` (``C^(0) - I``,
        ``C^(1)``), ``metric``, ``validity`` (and ``seam`` for a closed direction,
        ``warnings``); ``change_of_variables`` (:class:`CoordinateChange`), ``G_exact``,
        ``metric_residual`` and, for an analytic map, ``symbolic_general``.
    """
    timings = {} if timings is None else timings
    start = time.perf_counter()
    if base is None:
        base = sample_surfaces(case, grid)
        timings["geometry"] = time.perf_counter() - start
    with numeric_failures_as("target.position"):
        return _design_general(case, base, timings, net_info or {}, resolution, strict)


def _coordinates(case, base: BaseSurfaces, periodic, resolution):
    """The map theta -> eta: the case's analytic one or integrated lines of curvature."""
    if case.change_of_variables is not None:
        return AnalyticCoordinates(case.change_of_variables.eta1, case.change_of_variables.eta2)
    if base.poles.any():
        raise ChangeOfVariablesError(
            "target.position: the target has a pole (a coordinate line collapsed to a point); the numeric "
            "change of variables needs a regular target: give [change_of_variables] or shrink the domain")
    bounds = (tuple(case.domain.theta1), tuple(case.domain.theta2))
    return numeric_coordinates(base.target, base.tgt, bounds, periodic, resolution)


def _determinants(G0, G1, thickness: float, regular, bottom: float) -> float:
    """Smallest ``det G`` at Z = 0 and the faces (1 where nothing is regular)."""
    dets = [np.linalg.det(G0 + Zvalue * G1)[regular] for Zvalue in z_ends(thickness, bottom)]
    return float(min(d.min() for d in dets)) if regular.any() else 1.0


def _smallest_det(G0, G1, thickness: float, regular, placement: str = DEFAULT_PLACEMENT) -> float:
    """Smallest ``det G`` at Z = 0 and the faces; raise :class:`ShellTooThickError` unless positive
    (naming the other placement where it would be)."""
    bottom = z_bottom(thickness, placement)
    smallest = _determinants(G0, G1, thickness, regular, bottom)
    if not smallest > 0:
        fits = _determinants(G0, G1, thickness, regular, z_bottom(thickness, other_placement(placement))) > 0
        raise ShellTooThickError(
            f"shell.thickness: det G(Z) reaches {smallest:.3g} <= 0 for Z in [{bottom:g}, {bottom + thickness:g}]: "
            f"the shell is too thick for the target's curvature{placement_way_out(placement, fits)}")
    return smallest


def _general_checks(case, base: BaseSurfaces, parts: ShellParts, G0, G1, net_check, net_info, periodic):
    """``(checks, metric residual field)`` of a general-case design."""
    ref, tgt, regular = base.ref, base.tgt, base.regular
    smallest = _smallest_det(G0, G1, case.thickness, regular, case.placement)
    metric = checks.metric_check(ref, tgt, G0, G1, regular)
    stress = stress_free_general(ref, tgt, G0, G1, regular)
    result_checks = {
        "target_net": {**net_info, "curvature_lines": False},
        "eta_net": verdict({k: net_check[k] for k in ("max_F_relative", "max_M_relative")}),
        "QG": verdict(qg_residual(parts, case.thickness, regular, case.z_bottom)),
        "stress_free": {**verdict({"C0_minus_I": stress["C0_minus_I"], "C1": stress["C1"]}),
                        "min_det_A0": stress["min_det_A0"]},
        "metric": verdict({"order0": metric["order0"], "order1": metric["order1"]}),
        "validity": {"min_det_growth": smallest, "min_jacobian_relative": net_check["min_jacobian_relative"],
                     **validity_margins(ref, tgt, G0, G1, case.thickness, regular, case.z_bottom)},
    }
    result_checks["stress_free"]["passed"] &= bool(stress["min_det_A0"] > 0)
    seam = _seam(G0, G1, periodic, curvature_scale(ref, tgt))
    if seam:
        result_checks["seam"] = seam
    return result_checks, metric["field"]


def _excursion_warnings(coords, validity: dict) -> list[str]:
    excursion = getattr(coords, "excursion", (0.0, 0.0))
    if coords.kind == "numeric":
        validity["leaf_excursion"] = [float(e) for e in excursion]
    if max(excursion) <= EXCURSION_WARNING:
        return []
    return ["lines of curvature through the domain leave Omega_r before reaching their seed line; the target's "
            "formula was continued beyond the domain by up to "
            + ", ".join(f"{100 * e:.3g}% in theta{k + 1}" for k, e in enumerate(excursion) if e > 0)
            + " of its extent (Omega_r* then involves the target beyond Omega_r)"]


def _design_general(case, base: BaseSurfaces, timings: dict, net_info: dict, resolution, strict) -> Design:
    ref, tgt = base.ref, base.tgt
    T1, T2 = ref.theta1, ref.theta2
    periodic = closed_directions(ref, tgt)
    start = time.perf_counter()
    with numeric_failures_as("change_of_variables" if case.change_of_variables is not None else "target.position"):
        coords = _coordinates(case, base, periodic, resolution)
        eta, J = coords(T1, T2)
        net_check = check_coordinates(coords, tgt, eta, J, base.regular)
        eta, J, si, parts = _parts(base.reference, coords, ref, tgt, T1, T2, (eta, J))
    timings["change_of_variables"] = time.perf_counter() - start
    log.info("%s: %s change of variables (%s)", case.name, coords.kind, coords.normalisation)

    start = time.perf_counter()
    check_regular(si, "intermediate surface s(eta) (the reference formula at eta)")
    _, kappa_s = _net(si)
    check_thickness(kappa_s[..., 0], kappa_s[..., 1], case.thickness, "intermediate surface s(eta)", si,
                    case.placement)
    G0, G1 = first_order(parts)
    require_finite(G0, G1, ref, base.regular)
    timings["numeric"] = time.perf_counter() - start

    start = time.perf_counter()
    result_checks, metric_residual = _general_checks(case, base, parts, G0, G1, net_check, net_info, periodic)
    timings["checks"] = time.perf_counter() - start
    warnings = design_warnings(result_checks["validity"], base.theta1, base.theta2, base.poles, case.thickness,
                               history=case.growth_path is not None,
                                                      exact=case.thickness_order == "exact")
    record_warnings(case.name, result_checks, warnings + _excursion_warnings(coords, result_checks["validity"]))
    symbolic = None
    if coords.kind == "analytic":
        start = time.perf_counter()
        symbolic = symbolic_general(base.reference, base.target, coords, (T1, T2), eta)
        timings["symbolic"] = time.perf_counter() - start
    if strict:
        require_passed(result_checks)
    report_failed_checks(case.name, result_checks)
    return Design(
        case=case, scheme="general", theta1=base.theta1, theta2=base.theta2, G0=G0, G1=G1,
        fields={"eta1": eta[..., 0], "eta2": eta[..., 1]},
        surfaces={"reference": ref.r, "target": tgt.r, "intermediate": si.r}, checks=result_checks,
        timings=timings, reference=base.reference, target=base.target, metric_residual=metric_residual,
        change_of_variables=CoordinateChange(coords.kind, coords.normalisation, coords, coords.report,
                                             tuple(bool(p) for p in periodic)),
        symbolic_general=symbolic, G_exact=_exact_callable(base.reference, base.target, coords))
