"""Neo-Hookean strain energies of the elastic part ``A = F G^-1`` (``Eq:Energyphi``).

Compressible: ``W = mu/2 (I1 - 3 - 2 ln J) + lam/2 (ln J)^2``.
Mixed (displacement-pressure): ``W = mu/2 (I1 - 3 - 2 ln J) + p ln J - p^2 / (2 lam)``,
maximised over a discontinuous pressure p; ``1/lam = 0`` is exact incompressibility
(``ln J = 0``, the constraint of ``Eq:Incompressibility``).  The augmented-Lagrangian
(proximal) term ``-(p - p_k)^2 / (2 rho)`` is added by the solver and vanishes when the
multipliers have converged.
"""

from __future__ import annotations

__all__ = ["compressible_density", "mixed_density", "cauchy_stress", "lame_from"]


def lame_from(youngs_modulus: float, poisson_ratio: float) -> tuple[float, float]:
    mu = youngs_modulus / (2 * (1 + poisson_ratio))
    return mu, 2 * mu * poisson_ratio / (1 - 2 * poisson_ratio)


def _invariants(A):
    import ngsolve as ngs

    J = ngs.Det(A)
    return J, ngs.InnerProduct(A, A), ngs.log(J)


def compressible_density(A, mu, lam):
    """Compressible neo-Hookean energy per unit volume of the grown state's natural volume."""
    _, I1, lnJ = _invariants(A)
    return mu / 2 * (I1 - 3 - 2 * lnJ) + lam / 2 * lnJ * lnJ


def mixed_density(A, p, mu, inv_lam, p_k=None, inv_rho=None):
    """The mixed u-p Lagrangian density (concave in p)."""
    _, I1, lnJ = _invariants(A)
    out = mu / 2 * (I1 - 3 - 2 * lnJ) + p * lnJ - inv_lam / 2 * p * p
    if p_k is not None:
        out = out - inv_rho / 2 * (p - p_k) * (p - p_k)
    return out


def cauchy_stress(A, mu, volumetric):
    """Cauchy stress ``(mu (A A^T - I) + q I) / J`` with ``q = lam ln J`` or the pressure p."""
    import ngsolve as ngs

    J = ngs.Det(A)
    return (mu * (A * A.trans - ngs.Id(3)) + volumetric * ngs.Id(3)) / J
