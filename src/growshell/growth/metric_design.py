"""The growth stretch of any pair of nets, from the fundamental forms alone.

The stress-free condition of the paper (``Eq:CA0``, ``Eq:CA1``) asks that ``G^T G`` equal the
metric of the target shell ``x(theta) + Z n_t(theta)`` pulled back into the reference frame,
to first order in Z.  With the reference shell map ``X = s + Z n`` (Jacobian
``J_X = [g1 + Z n,1 | g2 + Z n,2 | n]``) and the target's ``J_x = [x,1 + Z n_t,1 | x,2 + Z n_t,2 | n_t]``

    C(Z) = J_X^-T J_x^T J_x J_X^-1 = C0 + Z C1 + O(Z^2),

and the symmetric growth ``G = U0 + Z U1`` with ``U0 = sqrt(C0)`` and ``U0 U1 + U1 U0 = C1``
(a Sylvester equation, solved in the eigenbasis of ``U0``) has ``G^T G = C + O(Z^2)``.
``C(Z) n = n`` at every Z, so ``G n = n`` as in the paper.

On an orthogonal net of curvature lines (F = M = 0) ``C0`` and ``C1`` are diagonal in the
reference's unit tangents and ``U0 + Z U1`` is exactly ``Eq:GT1``; in the general case it has
the ``G^T G`` of ``Eq:GT2`` (``G = Q^T G1 F0``, a rotation times this stretch) to first order
in Z.  An isotropic law sees ``G`` only through ``G^T G``, so the grown states agree: this is
the per-step design of a growth history (:mod:`growshell.growth.history`), where the target
``x_s`` changes with every load step and no change of variables needs to be integrated.
"""

from __future__ import annotations

import numpy as np

from growshell.geometry import SurfaceSample

__all__ = ["shell_jacobians", "metric_of_jacobians", "metric_expansion", "stretch_of_metric", "stretch_growth"]


def shell_jacobians(sample: SurfaceSample) -> tuple[np.ndarray, np.ndarray]:
    """``(J0, J1)`` with ``d(r + Z n)/d(theta1, theta2, Z) = J0 + Z J1``, each S + (3, 3)."""
    n1, n2 = sample.normal_derivatives
    J0 = np.stack([sample.g1, sample.g2, sample.n], axis=-1)
    J1 = np.stack([n1, n2, np.zeros_like(n1)], axis=-1)
    return J0, J1


def metric_of_jacobians(X0, X1, x0, x1) -> tuple[np.ndarray, np.ndarray]:
    """``(C0, C1)`` from the shell Jacobians ``J_X = X0 + Z X1`` and ``J_x = x0 + Z x1``
    (each ``(..., 3, 3)``): ``C(Z) = J_X^-T J_x^T J_x J_X^-1 = C0 + Z C1 + O(Z^2)``."""
    B0 = np.linalg.inv(X0)
    B1 = -B0 @ X1 @ B0                      # d/dZ of J_X^-1
    A0 = np.swapaxes(x0, -1, -2) @ x0
    A1 = np.swapaxes(x0, -1, -2) @ x1
    A1 = A1 + np.swapaxes(A1, -1, -2)
    B0T, B1T = np.swapaxes(B0, -1, -2), np.swapaxes(B1, -1, -2)
    C0 = B0T @ A0 @ B0
    C1 = B0T @ A1 @ B0 + B1T @ A0 @ B0 + B0T @ A0 @ B1
    return 0.5 * (C0 + np.swapaxes(C0, -1, -2)), 0.5 * (C1 + np.swapaxes(C1, -1, -2))


def metric_expansion(reference: SurfaceSample, target: SurfaceSample) -> tuple[np.ndarray, np.ndarray]:
    """``(C0, C1)``: the target shell metric in Cartesian reference components to O(Z)."""
    return metric_of_jacobians(*shell_jacobians(reference), *shell_jacobians(target))


def stretch_of_metric(C0: np.ndarray, C1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The symmetric ``(U0, U1)`` with ``U0^2 = C0`` and ``U0 U1 + U1 U0 = C1`` (module docstring).

    NaN where ``C0`` is not positive definite (a singular target).
    """
    w, V = np.linalg.eigh(C0)
    root = np.sqrt(np.where(w > 0, w, np.nan))
    VT = np.swapaxes(V, -1, -2)
    U0 = (V * root[..., None, :]) @ VT
    C1e = VT @ C1 @ V
    U1 = V @ (C1e / (root[..., :, None] + root[..., None, :])) @ VT
    return U0, U1


def stretch_growth(reference: SurfaceSample, target: SurfaceSample) -> tuple[np.ndarray, np.ndarray]:
    """Cartesian ``(G0, G1)`` of the symmetric growth ``G = U0 + Z U1`` (module docstring).

    NaN where ``C0`` is not positive definite (a singular target).
    """
    return stretch_of_metric(*metric_expansion(reference, target))
