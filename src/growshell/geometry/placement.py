"""Where the shell lies on its surfaces: ``[shell] placement``.

The shell of thickness 2h on a surface ``s(theta)`` is ``X = s(theta) + Z n(theta)`` (``Eq:2``)
with Z in an interval of length 2h:

- ``"base"`` (the default, the paper's): ``s`` is the shell's base, ``0 <= Z <= 2h``;
- ``"middle"``: ``s`` is its mid-surface, ``-h <= Z <= h`` (how shell FE models of scanned and
  CAD meshes usually place it).

The target ``x + Z n_t`` takes the same interval.  Every check through the thickness (the
factors ``1 - kappa Z``, positive growth, the metric identity) looks at both ends, and the finite
element shell spans the interval.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PLACEMENTS", "DEFAULT_PLACEMENT", "z_bottom", "z_interval", "z_ends", "z_label",
           "thickness_factors", "other_placement", "placement_way_out"]

#: ``[shell] placement``: the surfaces are the shell's base or its mid-surface.
PLACEMENTS = ("base", "middle")
DEFAULT_PLACEMENT = "base"


def z_bottom(thickness: float, placement: str = DEFAULT_PLACEMENT) -> float:
    """The Z of the bottom face: 0 on the base, ``-h`` on the mid-surface."""
    if placement not in PLACEMENTS:
        raise ValueError(f"shell.placement: expected one of {', '.join(map(repr, PLACEMENTS))}, found {placement!r}")
    return 0.0 if placement == "base" else -0.5 * float(thickness)


def z_interval(thickness: float, bottom: float = 0.0) -> tuple[float, float]:
    """``(bottom, bottom + 2h)``: the Z of the bottom and top faces."""
    return float(bottom), float(bottom) + float(thickness)


def z_ends(thickness: float, bottom: float = 0.0) -> tuple[float, ...]:
    """The Z values a check through the thickness looks at: the surface (0) and both faces
    (an affine quantity in Z, such as ``1 - kappa Z`` or ``lambda_0 + Z lambda_1``, takes its
    extremes there)."""
    lo, hi = z_interval(thickness, bottom)
    return tuple(sorted({0.0, lo, hi}))


def z_label(Z: float, thickness: float) -> str:
    """``Z`` in units of h: ``"Z = 2h"``, ``"Z = -h"``, ``"Z = 0"``."""
    k = float(Z) / (0.5 * float(thickness))
    if abs(k) < 1e-12:
        return "Z = 0"
    if abs(k - round(k)) < 1e-9:
        n = int(round(k))
        return f"Z = {'-' if n < 0 else ''}{'' if abs(n) == 1 else abs(n)}h"
    return f"Z = {Z:.6g}"


def thickness_factors(kappa1: np.ndarray, kappa2: np.ndarray, thickness: float, bottom: float = 0.0):
    """``(factor, Z)``: the smallest ``1 - kappa_alpha Z`` over both faces at each point, and the Z
    where it is smallest (the factor is affine in Z and 1 at Z = 0, so the faces bound it)."""
    k1, k2 = np.asarray(kappa1, float), np.asarray(kappa2, float)
    lo, hi = z_interval(thickness, bottom)
    at_lo = np.minimum(1.0 - k1 * lo, 1.0 - k2 * lo)
    at_hi = np.minimum(1.0 - k1 * hi, 1.0 - k2 * hi)
    return np.minimum(at_lo, at_hi), np.where(at_lo < at_hi, lo, hi)


def other_placement(placement: str) -> str:
    """The placement a check that fails at one face may pass with."""
    return "middle" if placement == "base" else "base"


def placement_way_out(placement: str, fits_there: bool) -> str:
    """The end of a too-thick message: the other placement, where the check passes with it."""
    if not fits_there:
        return ""
    other = other_placement(placement)
    where = "-h <= Z <= h: the surfaces are the shell's mid-surfaces" if other == "middle" else \
        "0 <= Z <= 2h: the surfaces are the shell's base"
    return f"; it fits with [shell] placement = \"{other}\" ({where}), if that is where the shell lies"
