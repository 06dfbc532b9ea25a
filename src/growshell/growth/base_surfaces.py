"""The reference and the target sampled on the design grid and checked (paper section 3.3, step 1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from growshell.case import Case
from growshell.errors import GrowshellError
from growshell.geometry import ParametricSurface, SurfaceSample
from growshell.geometry.validation import (
    check_curvature_line_net,
    check_regular,
    check_thickness,
    numeric_failures_as,
)

__all__ = ["BaseSurfaces", "sample_surfaces"]


@dataclass(frozen=True)
class BaseSurfaces:
    """The base surfaces of a case on an ``n1 x n2`` grid over Omega_r (``indexing="ij"``).

    Attributes
    ----------
    theta1 : ndarray, shape (n1,)
    theta2 : ndarray, shape (n2,)
    reference, target : ParametricSurface
    ref, tgt : SurfaceSample
        Both surfaces on the grid, arrays (n1, n2, ...).
    poles : ndarray of bool, shape (n1, n2)
        Points on pole lines of the target (see :func:`check_regular`).
    """

    theta1: np.ndarray
    theta2: np.ndarray
    reference: ParametricSurface
    target: ParametricSurface
    ref: SurfaceSample
    tgt: SurfaceSample
    poles: np.ndarray

    @property
    def regular(self) -> np.ndarray:
        """``~poles``: where the checks apply, (n1, n2) bool."""
        return ~self.poles


def sample_surfaces(case: Case, grid: tuple[int, int]) -> BaseSurfaces:
    """Sample reference and target on the grid and run the geometric validity checks.

    Raises
    ------
    GrowshellError
        For a grid below 2 x 2, surfaces that are not finite, real and regular (a target
        may have pole lines), a reference that is not an orthogonal curvature-line net, or
        a shell too thick for the reference's curvature.
    """
    n1, n2 = grid
    if min(grid) < 2:
        raise GrowshellError(f"--grid: expected at least 2 x 2 points, found {n1} x {n2}")
    (a1, b1), (a2, b2) = case.domain.theta1, case.domain.theta2
    theta1, theta2 = np.linspace(a1, b1, n1), np.linspace(a2, b2, n2)
    T1, T2 = np.meshgrid(theta1, theta2, indexing="ij")
    reference, target = ParametricSurface(case.reference), ParametricSurface(case.target)
    with numeric_failures_as("reference.position"):
        ref = reference.evaluate(T1, T2)
        check_regular(ref, "reference.position")
        check_curvature_line_net(ref, "reference.position")
        E_r, _, G_r = ref.first_fundamental_form
        L_r, _, N_r = ref.second_fundamental_form
        check_thickness(L_r / E_r, N_r / G_r, case.thickness, "reference", ref, case.placement)
    with numeric_failures_as("target.position"):
        tgt = target.evaluate(T1, T2)
        poles = check_regular(tgt, "target.position", allow_poles=True)
    return BaseSurfaces(theta1, theta2, reference, target, ref, tgt, poles)
