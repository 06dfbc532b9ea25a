"""The closed-form growth tensor of the special case (paper section 3.1).

When the target's parametric net is an orthogonal net of curvature lines (F = M = 0) the
stress-free conditions ``C^(0) = I``, ``C^(1) = 0`` (``Eq:Sufficient``) give the growth
functions (``Eq:GF1``, ``Eq:GF3``)

    lambda1_0 = sqrt(E),   lambda1_1 = (kappa1 - L/E) sqrt(E),
    lambda2_0 = sqrt(G),   lambda2_1 = (kappa2 - N/G) sqrt(G),

with E, G, L, N of the target and kappa1 = L_r/E_r, kappa2 = N_r/G_r of the reference, and
the growth tensor (``Eq:growth``, ``Eq:GT1``)

    G = (lambda1_0 + Z lambda1_1)/sqrt(E_r) g1 (x) g^1
      + (lambda2_0 + Z lambda2_1)/sqrt(G_r) g2 (x) g^2 + n (x) n.

Since ``g_alpha (x) g^alpha = ghat_alpha (x) ghat_alpha`` for the unit tangents
``ghat_alpha`` of an orthogonal net, G is symmetric in Cartesian components.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import sympy

from growshell.expressions import Z
from growshell.geometry import ParametricSurface, SurfaceSample
from growshell.growth.symbolic import evaluate_with_limits, lambdify_scalar, simplify_growth_function
from growshell.growth.tensor_algebra import outer

__all__ = ["GrowthFunctions", "growth_functions", "growth_tensor_special", "growth_tensor_special_symbolic"]

NAMES = ("lambda1_0", "lambda1_1", "lambda2_0", "lambda2_1")


@dataclass(frozen=True)
class GrowthFunctions:
    """The four growth functions of ``Eq:GF1`` and ``Eq:GF3`` as SymPy expressions."""

    lambda1_0: sympy.Expr
    lambda1_1: sympy.Expr
    lambda2_0: sympy.Expr
    lambda2_1: sympy.Expr

    @property
    def lambda1(self) -> sympy.Expr:
        """``lambda1 = lambda1_0 + Z lambda1_1``, the form printed in the paper's examples."""
        return self.lambda1_0 + Z * self.lambda1_1

    @property
    def lambda2(self) -> sympy.Expr:
        """``lambda2 = lambda2_0 + Z lambda2_1``."""
        return self.lambda2_0 + Z * self.lambda2_1

    def as_dict(self) -> dict[str, sympy.Expr]:
        return {name: getattr(self, name) for name in NAMES}

    @cached_property
    def numeric(self):
        """Vectorised functions ``name -> f(theta1, theta2)``."""
        return {name: lambdify_scalar(expr) for name, expr in self.as_dict().items()}

    def evaluate(self, theta1, theta2, step: float = 1e-6) -> dict[str, np.ndarray]:
        """The four functions on parameter arrays, each of their shape.

        Removable singularities of the simplified forms (and the limits at poles) are
        evaluated as limits with :func:`evaluate_with_limits` and ``step``.
        """
        theta1, theta2 = np.broadcast_arrays(np.asarray(theta1, float), np.asarray(theta2, float))
        return {name: evaluate_with_limits(f, theta1, theta2, step) for name, f in self.numeric.items()}


def growth_functions(
    reference: ParametricSurface,
    target: ParametricSurface,
    samples: tuple[np.ndarray, np.ndarray],
) -> GrowthFunctions:
    """Growth functions ``Eq:GF1``, ``Eq:GF3``, simplified on the domain sampled by ``samples``.

    Both parametrisations must be orthogonal nets of curvature lines (checked by the
    caller, numerically); then ``kappa1 = L_r/E_r``, ``kappa2 = N_r/G_r`` (``Eq:GeoS``).
    """
    E_r, _, G_r = reference.first_fundamental_form
    L_r, _, N_r = reference.second_fundamental_form
    kappa1, kappa2 = L_r / E_r, N_r / G_r
    E, _, G = target.first_fundamental_form
    L, _, N = target.second_fundamental_form
    raw = {
        "lambda1_0": sympy.sqrt(E),
        "lambda1_1": (kappa1 - L / E) * sympy.sqrt(E),
        "lambda2_0": sympy.sqrt(G),
        "lambda2_1": (kappa2 - N / G) * sympy.sqrt(G),
    }
    return GrowthFunctions(**{k: simplify_growth_function(v, samples) for k, v in raw.items()})



def growth_tensor_special(
    reference: SurfaceSample, values: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Cartesian ``(G0, G1)`` of ``Eq:GT1`` from sampled growth functions, each S + (3, 3).

    Parameters
    ----------
    reference : SurfaceSample
        The reference surface on the grid (an orthogonal curvature-line net).
    values : dict
        ``lambda1_0, lambda1_1, lambda2_0, lambda2_1`` on the same grid.
    """
    E_r, _, G_r = reference.first_fundamental_form
    e1 = reference.g1 / np.sqrt(E_r)[..., None]
    e2 = reference.g2 / np.sqrt(G_r)[..., None]
    P1, P2, Pn = outer(e1, e1), outer(e2, e2), outer(reference.n, reference.n)
    s1, s2 = np.sqrt(E_r)[..., None, None], np.sqrt(G_r)[..., None, None]
    G0 = values["lambda1_0"][..., None, None] / s1 * P1 + values["lambda2_0"][..., None, None] / s2 * P2 + Pn
    G1 = values["lambda1_1"][..., None, None] / s1 * P1 + values["lambda2_1"][..., None, None] / s2 * P2
    return G0, G1


def growth_tensor_special_symbolic(
    reference: ParametricSurface, functions: GrowthFunctions
) -> tuple[sympy.Matrix, sympy.Matrix]:
    """Symbolic Cartesian ``(G0, G1)`` of ``Eq:GT1`` in theta1, theta2 (3x3 Matrices)."""
    E_r, _, G_r = reference.first_fundamental_form
    g1, g2 = reference.tangents
    n = reference.normal
    P1 = g1 * g1.T / E_r
    P2 = g2 * g2.T / G_r
    G0 = functions.lambda1_0 / sympy.sqrt(E_r) * P1 + functions.lambda2_0 / sympy.sqrt(G_r) * P2 + n * n.T
    G1 = functions.lambda1_1 / sympy.sqrt(E_r) * P1 + functions.lambda2_1 / sympy.sqrt(G_r) * P2
    return G0, G1
