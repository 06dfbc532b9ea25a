"""Validity checks of sampled surfaces: regular, real, curvature-line nets, thin enough.

Each check raises a :mod:`growshell.errors` exception with a one-line message naming the
field (``reference.position``, ``target.position``, ``shell.thickness``) and what was found,
including the parameter point where it is worst.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np
import sympy

from growshell.errors import DegenerateSurfaceError, GrowshellError, NotCurvatureLineNetError, ShellTooThickError
from growshell.geometry.placement import (DEFAULT_PLACEMENT, other_placement, placement_way_out, thickness_factors,
                                          z_bottom, z_label)
from growshell.geometry.surface import SurfaceSample
from growshell.tolerances import TOL

__all__ = [
    "numeric_failures_as",
    "check_regular",
    "curvature_line_defect",
    "check_curvature_line_net",
    "check_thickness",
    "curvature_scale",
    "where_in_theta",
]


def where_in_theta(sample: SurfaceSample, index) -> str:
    """``"theta = (t1, t2)"`` of the sample point ``index``, for messages."""
    return f"theta = ({sample.theta1[index]:.6g}, {sample.theta2[index]:.6g})"


# what NumPy and SymPy raise on data they cannot compute with (a singular matrix, an overflow,
# a formula SymPy cannot differentiate or simplify); GrowshellError, a ValueError, passes through
_NUMERIC_FAILURES = (ArithmeticError, np.linalg.LinAlgError, RecursionError, NotImplementedError,
                     TypeError, ValueError, sympy.polys.polyerrors.BasePolynomialError)


@contextlib.contextmanager
def numeric_failures_as(field: str) -> Iterator[None]:
    """Turn a numerical failure inside the block into a one-line :class:`DegenerateSurfaceError`.

    ``field`` names the case-file entry whose data the block computes with (e.g.
    ``"target.position"``); the original exception is chained for ``--debug``.
    """
    try:
        yield
    except GrowshellError:
        raise
    except _NUMERIC_FAILURES as exc:
        reason = str(exc).splitlines()[0] if str(exc) else ""
        raise DegenerateSurfaceError(
            f"{field}: cannot be evaluated numerically ({type(exc).__name__}{': ' + reason if reason else ''})"
        ) from exc


def _check_finite(sample: SurfaceSample, field: str) -> None:
    """The position and its derivatives finite and real, their sizes within floating point's range."""
    for name in ("r", "g1", "g2", "r11", "r12", "r22"):
        values = getattr(sample, name)
        bad = ~np.all(np.isfinite(values), axis=-1)
        if bad.any():
            index = np.unravel_index(np.argmax(bad), bad.shape)
            what = "the position" if name == "r" else "a derivative"
            raise DegenerateSurfaceError(
                f"{field}: {what} is not a finite real number at {where_in_theta(sample, index)}"
            )
    largest = float(max(np.abs(sample.g1).max(), np.abs(sample.g2).max()))  # no squares: no overflow here
    if largest > TOL.finite_range or 0 < largest < 1 / TOL.finite_range:
        raise DegenerateSurfaceError(
            f"{field}: tangent vectors of size up to {largest:.3g}, outside the range growshell computes with "
            f"({1 / TOL.finite_range:g} to {TOL.finite_range:g}): rescale the formula")
    E, F, G = sample.first_fundamental_form
    bad = ~(np.isfinite(E) & np.isfinite(F) & np.isfinite(G))
    if bad.any():
        index = np.unravel_index(np.argmax(bad), bad.shape)
        raise DegenerateSurfaceError(
            f"{field}: the first fundamental form overflows (is not finite) at {where_in_theta(sample, index)}")


def _pole_lines(sample: SurfaceSample, collapsed: list[np.ndarray], field: str) -> np.ndarray:
    """Points on admissible pole lines, (n1, n2) bool; raise for a collapsed line that is an apex.

    A pole line (say ``theta2 = c`` with ``g1 = 0`` along it) is one point of space.  It is
    admitted when the other tangent ``g2`` does not vanish there, its neighbouring lines are
    not collapsed, and the unit tangents ``g2/|g2|`` along the line lie in one plane (the
    surface has a tangent plane there, as at the poles of a sphere, or a tangent line, as at
    the apple's): the eigenvalue test of :attr:`Tolerances.pole_tangent_plane`.  At a cone's
    apex the tangents sweep a cone, and the point is singular.
    """
    poles = np.zeros(sample.regularity.shape, bool)
    for axis, vanishing in enumerate(collapsed):
        line = np.all(vanishing, axis=axis)  # line[k]: the k-th line across `axis` collapsed
        other = (sample.g2, sample.g1)[axis]
        for k in np.flatnonzero(line):
            if (k > 0 and line[k - 1]) or (k + 1 < line.size and line[k + 1]):
                continue  # a band of collapsed lines, not a pole: singular below
            tangents = np.take(other, k, axis=1 - axis)
            size = np.linalg.norm(tangents, axis=-1)
            if not np.all(size > 0):
                continue
            unit = tangents / size[..., None]
            spread = float(np.linalg.eigvalsh(unit.T @ unit / len(unit))[0])
            if spread > TOL.pole_tangent_plane:
                where = f"theta2 = {sample.theta2[0, k]:.6g}" if axis == 0 else f"theta1 = {sample.theta1[k, 0]:.6g}"
                raise DegenerateSurfaceError(
                    f"{field}: singular point at {where}: the coordinate line collapses to a point where the surface "
                    "has no tangent plane (an apex, as of a cone); only poles with a tangent plane or line are "
                    "admitted (a surface of revolution meeting its axis smoothly or in a cusp, like the apple): "
                    "shrink the domain to exclude the point")
            if axis == 0:
                poles[:, k] = True
            else:
                poles[k, :] = True
    return poles


def check_regular(sample: SurfaceSample, field: str, allow_poles: bool = False) -> np.ndarray:
    """Raise :class:`DegenerateSurfaceError` unless the sample is finite, real and regular.

    Regular means ``|g1 x g2| > TOL.regular |g1| |g2|`` at every sample point; finite
    means the position, its first and second derivatives are finite real numbers.

    With ``allow_poles`` a *pole line* is admitted: a whole grid line ``theta2 = c``
    along which ``g1 = 0`` (a theta1-circle collapsed to a point, as at the poles of a
    surface of revolution that meets its axis), or likewise ``theta1 = c`` with ``g2 = 0``.

    Returns
    -------
    ndarray of bool, shape S
        True at the points of pole lines (all False without ``allow_poles``).
    """
    _check_finite(sample, field)
    # a tangent vector that is tiny against its own size elsewhere counts as vanishing
    collapsed = [
        np.linalg.norm(t, axis=-1) <= TOL.regular * max(float(np.linalg.norm(t, axis=-1).max()), 1e-300)
        for t in (sample.g1, sample.g2)
    ]
    singular = ~(sample.regularity > TOL.regular) | collapsed[0] | collapsed[1]
    poles = np.zeros_like(singular)
    if allow_poles and singular.any() and sample.r.ndim == 3:
        poles = _pole_lines(sample, collapsed, field)
    remaining = singular & ~poles
    if remaining.any():
        regularity = np.where(poles, np.inf, np.where(singular, -1.0, sample.regularity))
        index = np.unravel_index(np.argmin(regularity), regularity.shape)
        raise DegenerateSurfaceError(
            f"{field}: singular parametrisation (g1 x g2 = 0) at {where_in_theta(sample, index)}"
        )
    return poles


def curvature_scale(*samples: SurfaceSample) -> float:
    """A curvature scale of the samples: max |kappa| or 1/diameter, whichever is larger.

    Points where the curvature is undefined (poles) are skipped.
    """
    scale = 0.0
    for s in samples:
        k1, k2 = s.principal_curvatures
        points = s.r.reshape(-1, 3)
        diameter = float(np.linalg.norm(points.max(0) - points.min(0)))
        scale = max(scale, float(np.nanmax(np.abs(k1))), float(np.nanmax(np.abs(k2))))
        if diameter > 0:
            scale = max(scale, 1.0 / diameter)
    return scale if scale > 0 else 1.0


def curvature_line_defect(sample: SurfaceSample) -> tuple[float, float]:
    """Relative size of F and M over the sample: ``(max |F|/sqrt(EG), max |M|/(c sqrt(EG)))``.

    ``c`` is :func:`curvature_scale`; both numbers vanish exactly on an orthogonal net of
    curvature lines (``Eq:GeoS``).
    """
    E, F, G = sample.first_fundamental_form
    _, M, _ = sample.second_fundamental_form
    root = np.sqrt(E * G)
    with np.errstate(all="ignore"):  # pole points (root = 0) give NaN and are skipped
        return float(np.nanmax(np.abs(F) / root)), float(
            np.nanmax(np.abs(M) / (curvature_scale(sample) * root))
        )


def check_curvature_line_net(sample: SurfaceSample, field: str) -> None:
    """Raise :class:`NotCurvatureLineNetError` unless F = M = 0 over the sample."""
    f_defect, m_defect = curvature_line_defect(sample)
    if f_defect > TOL.curvature_line or m_defect > TOL.curvature_line:
        raise NotCurvatureLineNetError(
            f"{field}: not an orthogonal net of curvature lines "
            f"(max |F|/sqrt(EG) = {f_defect:.3g}, max |M|/sqrt(EG) = {m_defect:.3g} relative to the curvature scale; "
            "the reference must have F = M = 0, e.g. a cylinder, plate, sphere or torus in its natural coordinates)"
        )


def check_thickness(
    kappa1: np.ndarray, kappa2: np.ndarray, thickness: float, field: str, sample: SurfaceSample,
    placement: str = DEFAULT_PLACEMENT,
) -> None:
    """Raise :class:`ShellTooThickError` unless ``1 - kappa_alpha Z > 0`` for Z over the shell
    (``[0, 2h]`` or ``[-h, h]`` by ``placement``, :mod:`growshell.geometry.placement`).

    The factor is affine in Z and equal to 1 at Z = 0, so checking the two faces suffices.  The
    message names the other placement where the shell fits with it.
    """
    bottom = z_bottom(thickness, placement)
    margin, Zs = thickness_factors(kappa1, kappa2, thickness, bottom)
    index = np.unravel_index(np.argmin(margin), margin.shape)
    if not margin[index] > TOL.thickness_margin:
        Zw = float(Zs[index])
        kappa = kappa1[index] if 1.0 - kappa1[index] * Zw <= 1.0 - kappa2[index] * Zw else kappa2[index]
        elsewhere = thickness_factors(kappa1, kappa2, thickness, z_bottom(thickness, other_placement(placement)))[0]
        raise ShellTooThickError(
            f"shell.thickness: 2h = {thickness:.6g} is too thick for the curvature of the {field} "
            f"(1 - kappa Z = {margin[index]:.3g} <= 0 at {z_label(Zw, thickness)}, kappa = {kappa:.6g}, "
            f"radius {1 / kappa:.6g}, at {where_in_theta(sample, index)})"
            f"{placement_way_out(placement, bool(np.min(elsewhere) > TOL.thickness_margin))}"
        )
