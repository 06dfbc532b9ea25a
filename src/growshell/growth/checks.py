"""Built-in self-checks of a growth design.

A design ``G(theta, Z) = G0 + Z G1 + O(Z^2)`` is stress-free exactly when the elastic part
``A = F G^-1`` of the deformation to the target shell is a rotation, i.e. when ``G^T G``
equals the metric of the target shell ``x(theta) + Z n_t(theta)`` pulled back to the
reference shell ``X = s(theta) + Z n(theta)`` (``Eq:2``).  In the coordinates
``(theta1, theta2, Z)``, with ``J_X = dX/d(theta, Z)`` and ``J_x = dx/d(theta, Z)``,

    J_X^T G^T G J_X = J_x^T J_x + O(Z^2).

:func:`metric_check` compares the coefficients of Z^0 and Z^1 of both sides; it uses only
the two surfaces and the Cartesian tensors, so it checks any scheme (``Eq:GT1`` or
``Eq:GT2``) independently of how G was built.  :func:`stress_free_check` evaluates the
paper's own ``Eq:CA0`` and ``Eq:CA1`` for the special case.
"""

from __future__ import annotations

import numpy as np

from growshell.geometry import SurfaceSample
from growshell.geometry.placement import z_interval
from growshell.geometry.surface import closed_directions
from growshell.growth.tensor_algebra import frobenius, masked_max, transpose

__all__ = ["metric_check", "stress_free_check", "growth_positivity", "inside_out_fraction"]


def _columns(*vectors: np.ndarray) -> np.ndarray:
    """Stack vectors S + (3,) as the columns of matrices S + (3, len(vectors))."""
    return np.stack(vectors, axis=-1)



def shell_jacobians(sample: SurfaceSample) -> tuple[np.ndarray, np.ndarray]:
    """``(J0, J1)`` with ``d(r + Z n)/d(theta1, theta2, Z) = J0 + Z J1``, each S + (3, 3)."""
    n1, n2 = sample.normal_derivatives
    zero = np.zeros_like(sample.n)
    return _columns(sample.g1, sample.g2, sample.n), _columns(n1, n2, zero)



def metric_check(
    reference: SurfaceSample, target: SurfaceSample, G0: np.ndarray, G1: np.ndarray,
    mask: np.ndarray | None = None,
) -> dict[str, float | np.ndarray]:
    """Residuals of ``J_X^T G^T G J_X = J_x^T J_x`` at orders Z^0 and Z^1.

    Returns
    -------
    dict
        ``order0``, ``order1``: maximum over the grid of the relative Frobenius residual of
        each order over the points where ``mask`` is True (poles excluded); ``field``:
        the pointwise maximum of both, shape S (for plots).
    """
    J0, J1 = shell_jacobians(reference)
    K0, K1 = shell_jacobians(target)
    C0 = transpose(G0) @ G0
    C01 = transpose(G0) @ G1
    C01 = C01 + transpose(C01)
    target0 = transpose(K0) @ K0
    target1 = transpose(K0) @ K1
    target1 = target1 + transpose(target1)
    design0 = transpose(J0) @ C0 @ J0
    cross = transpose(J1) @ C0 @ J0
    design1 = cross + transpose(cross) + transpose(J0) @ C01 @ J0
    scale0 = frobenius(target0)
    scale1 = frobenius(target1) + frobenius(cross) + frobenius(transpose(J0) @ C01 @ J0)
    with np.errstate(all="ignore"):
        r0 = frobenius(design0 - target0) / scale0
    # the first-order residual is measured against the zeroth-order metric times a
    # curvature scale where the first-order terms themselves vanish (flat to flat)
    with np.errstate(all="ignore"):
        r1 = frobenius(design1 - target1) / np.maximum(scale1, 1e-12 * scale0)
    r0, r1 = np.where(np.isfinite(r0), r0, np.inf), np.where(np.isfinite(r1), r1, np.inf)
    return {"order0": masked_max(r0, mask), "order1": masked_max(r1, mask), "field": np.maximum(r0, r1)}


def stress_free_check(
    reference: SurfaceSample, target: SurfaceSample, values: dict[str, np.ndarray],
    mask: np.ndarray | None = None,
) -> dict[str, float]:
    """Residuals of ``C^(0) = I`` (``Eq:CA0``) and ``C^(1) = 0`` (``Eq:CA1``), special case.

    Evaluates the components of ``Eq:CA0`` and ``Eq:CA1`` in the unit frame
    ``{ghat^1, ghat^2, n}`` with ``x^(0) = x``, ``x^(1) = n_t`` (``Eq:GF2``) and
    ``x^(2) = 0``, kappa_alpha of the reference and the given growth functions.
    ``c1`` is made dimensionless by the curvature scale of the two surfaces.
    """
    dot = lambda a, b: np.einsum("...i,...i->...", a, b)  # noqa: E731
    with np.errstate(all="ignore"):  # NaN at poles, masked below
        l10, l11 = values["lambda1_0"], values["lambda1_1"]
        l20, l21 = values["lambda2_0"], values["lambda2_1"]
        E_r, _, G_r = reference.first_fundamental_form
        L_r, _, N_r = reference.second_fundamental_form
        kappa1, kappa2 = L_r / E_r, N_r / G_r
        x1, x2, nt = target.g1, target.g2, target.n
        nt1, nt2 = target.normal_derivatives
        one = np.ones_like(l10)
        c0 = np.stack(
            [
                dot(x1, x1) / l10**2 - one,
                dot(x2, x2) / l20**2 - one,
                dot(nt, nt) - one,
                dot(x1, x2) / (l10 * l20),
                dot(x1, nt) / l10,
                dot(x2, nt) / l20,
            ],
            axis=-1,
        )
        c1 = np.stack(
            [
                2 / l10**2 * (dot(x1, nt1) + (kappa1 - l11 / l10) * dot(x1, x1)),
                2 / l20**2 * (dot(x2, nt2) + (kappa2 - l21 / l20) * dot(x2, x2)),
                np.zeros_like(l10),  # 2 x^(1).x^(2) with x^(2) = 0
                (dot(x2, nt1) + dot(x1, nt2)) / (l10 * l20),
                (dot(nt1, nt) + (kappa1 - l11 / l10) * dot(x1, nt)) / l10,
                (dot(nt2, nt) + (kappa2 - l21 / l20) * dot(x2, nt)) / l20,
            ],
            axis=-1,
        )
    k1, k2 = target.principal_curvatures
    keep = np.ones(l10.shape, bool) if mask is None else mask
    scale = max(float(np.max(np.abs(kappa1[keep]))), float(np.max(np.abs(kappa2[keep]))),
                float(np.max(np.abs(k1[keep]))), float(np.max(np.abs(k2[keep]))), 1e-300)
    c0 = np.where(np.isfinite(c0), np.abs(c0), np.inf).max(axis=-1)
    c1 = np.where(np.isfinite(c1), np.abs(c1), np.inf).max(axis=-1)
    return {"c0": masked_max(c0, mask), "c1": masked_max(c1, mask) / scale}


def growth_positivity(
    values: dict[str, np.ndarray], thickness: float, mask: np.ndarray | None = None, bottom: float = 0.0
) -> float:
    """Smallest growth stretch ``lambda_alpha_0 + Z lambda_alpha_1`` over the shell's Z
    (``[bottom, bottom + 2h]``, :mod:`growshell.geometry.placement`; affine in Z: the ends bound it).

    Only points where ``mask`` is True count (at a pole lambda_alpha_0 = 0 by design).
    """
    smallest = np.inf
    lo, hi = z_interval(thickness, bottom)
    for alpha in ("1", "2"):
        l0, l1 = values[f"lambda{alpha}_0"], values[f"lambda{alpha}_1"]
        stretch = np.minimum(l0 + lo * l1, l0 + hi * l1)
        stretch = np.where(np.isfinite(stretch), stretch, -np.inf)
        smallest = min(smallest, -masked_max(-stretch, mask))
    return smallest


def _loop_side(sample: SurfaceSample) -> np.ndarray:
    """``sign(n . (r - c))`` with ``c`` the centroid of each closed theta1-loop, shape S."""
    r = sample.r
    c = r[:-1].mean(axis=0, keepdims=True)  # the last theta1 row repeats the first
    return np.sign(np.einsum("...i,...i->...", sample.area_vector, r - c))


def inside_out_fraction(ref: SurfaceSample, tgt: SurfaceSample, mask: np.ndarray | None = None) -> float | None:
    """Share of the surface where the target's normal points to the other side of its
    theta1-loops than the reference's, for shells closed in theta1 (else None).

    The shell lies on the side of ``n = r,1 x r,2 / |r,1 x r,2|`` (its top face
    is along ``n``, whatever the placement).  A
    reference tube with ``n`` pointing away from its axis and a target tube with ``n_t``
    pointing into it (or the other way round) ask for the shell to be turned inside out:
    the target shell has the target's metric, and so has the mirror image of the target
    with the shell on the reference's side, which is what a growth path from the reference
    reaches.  Near 1 for such a design, 0 for a tube grown without turning over.
    """
    if ref.r.shape[0] < 3 or not closed_directions(ref, tgt)[0]:
        return None
    flipped = _loop_side(ref) * _loop_side(tgt) < 0
    keep = np.ones(flipped.shape, bool) if mask is None else np.array(mask, bool)
    keep[-1] = False  # the repeated seam row
    return float(flipped[keep].mean()) if keep.any() else None
