"""Validity checks of sampled surfaces: regular, real, curvature-line nets, thin enough.

Each check raises a :mod:`growshell.errors` exception with a one-line message naming the
field (``reference.position``, ``target.position``, ``shell.thickness``) and what was found,
including the parameter point where it is worst.
"""

from __future__ import annotations

import numpy as np

from growshell.errors import DegenerateSurfaceError, NotCurvatureLineNetError, ShellTooThickError
from growshell.geometry.surface import SurfaceSample
from growshell.tolerances import TOL

__all__ = [
    "check_regular",
    "curvature_line_defect",
    "check_curvature_line_net",
    "check_thickness",
    "curvature_scale",
]


def _where(sample: SurfaceSample, index) -> str:
    return f"theta = ({sample.theta1[index]:.6g}, {sample.theta2[index]:.6g})"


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
    for name in ("r", "g1", "g2", "r11", "r12", "r22"):
        values = getattr(sample, name)
        bad = ~np.all(np.isfinite(values), axis=-1)
        if bad.any():
            index = np.unravel_index(np.argmax(bad), bad.shape)
            what = "the position" if name == "r" else "a derivative"
            raise DegenerateSurfaceError(
                f"{field}: {what} is not a finite real number at {_where(sample, index)}"
            )
    # a tangent vector that is tiny against its own size elsewhere counts as vanishing
    collapsed = [
        np.linalg.norm(t, axis=-1) <= TOL.regular * max(float(np.linalg.norm(t, axis=-1).max()), 1e-300)
        for t in (sample.g1, sample.g2)
    ]
    singular = ~(sample.regularity > TOL.regular) | collapsed[0] | collapsed[1]
    poles = np.zeros_like(singular)
    if allow_poles and singular.any() and sample.r.ndim == 3:
        for axis, vanishing in enumerate(collapsed):
            # a pole line: the tangent along the line vanishes at every point of the line
            line = np.all(vanishing, axis=axis, keepdims=True)
            poles |= np.broadcast_to(line, singular.shape)
    remaining = singular & ~poles
    if remaining.any():
        regularity = np.where(poles, np.inf, np.where(singular, -1.0, sample.regularity))
        index = np.unravel_index(np.argmin(regularity), regularity.shape)
        raise DegenerateSurfaceError(
            f"{field}: singular parametrisation (g1 x g2 = 0) at {_where(sample, index)}"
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
    kappa1: np.ndarray, kappa2: np.ndarray, thickness: float, field: str, sample: SurfaceSample
) -> None:
    """Raise :class:`ShellTooThickError` unless ``1 - kappa_alpha Z > 0`` for Z in [0, 2h].

    The factor is affine in Z and equal to 1 at Z = 0, so checking Z = 2h suffices.
    """
    margin = np.minimum(1.0 - kappa1 * thickness, 1.0 - kappa2 * thickness)
    index = np.unravel_index(np.argmin(margin), margin.shape)
    if not margin[index] > TOL.thickness_margin:
        kappa = kappa1[index] if kappa1[index] * thickness >= kappa2[index] * thickness else kappa2[index]
        raise ShellTooThickError(
            f"shell.thickness: 2h = {thickness:.6g} is too thick for the curvature of the {field} "
            f"(1 - kappa Z = {margin[index]:.3g} <= 0 at Z = 2h, kappa = {kappa:.6g}, radius {1 / kappa:.6g}, "
            f"at {_where(sample, index)})"
        )
