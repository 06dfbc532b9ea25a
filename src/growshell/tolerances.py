"""One place for the numerical tolerances of growshell."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    """Thresholds used by the validity checks and self-checks.

    Attributes
    ----------
    regular : float
        Smallest admissible ``|g1 x g2|`` relative to ``|g1| |g2|`` (regularity).
    curvature_line : float
        Largest admissible ``|F| / sqrt(E G)`` and ``|M| / (|kappa| sqrt(E G))`` for a
        parametrisation to count as an orthogonal net of curvature lines.
    thickness_margin : float
        Smallest admissible ``1 - kappa_alpha Z`` for Z in [0, 2h].
    umbilic : float
        Smallest admissible ``|kappa1 - kappa2|`` relative to ``max(|kappa|)`` (plus an
        absolute floor) before a point counts as umbilic.
    self_check : float
        Largest relative residual of the built-in design checks (metric, C0, C1).
    thin_shell : float
        Largest ``2h max|kappa|`` (of the reference or the target) of a thin shell; a design
        above it is warned about (the first-order design ``G0 + Z G1`` assumes a thin shell).
    pole_tangent_plane : float
        Largest smallest eigenvalue of the second moment of the unit tangents at a pole
        (a coordinate line collapsed to a point) for them to count as lying in one plane:
        a pole with a tangent plane or line is admitted, an apex (a cone's) is singular.
    finite_range : float
        Largest admissible size of tangent vectors (and smallest of their nonzero sizes is
        its inverse): beyond it the fundamental forms overflow or underflow in floating point.
    max_parameter : float
        Largest admissible magnitude of a domain bound (theta1, theta2): parameters are
        coordinates of a shell, and far beyond this their grids and series lose all digits.
    """

    regular: float = 1e-10
    curvature_line: float = 1e-9
    thickness_margin: float = 1e-6
    umbilic: float = 1e-6
    self_check: float = 1e-8
    thin_shell: float = 0.1
    pole_tangent_plane: float = 1e-6
    finite_range: float = 1e100
    max_parameter: float = 1e6


TOL = Tolerances()
