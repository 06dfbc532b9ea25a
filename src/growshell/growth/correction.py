"""A smooth, low-dimensional correction of a growth tensor field (no NGSolve here).

The corrected growth is ``G'(theta, Z) = G(theta, Z) (I + A(theta) + Z B(theta))``: the
correction acts on the reference shell before the growth, as a symmetric tangential
stretch ``A`` (the in-plane part) and its rate through the thickness ``B`` (the bending
part), both in the reference's orthonormal frame ``(a1, a2, n)`` with ``a1 = X,1 / |X,1|``
and ``a2 = n x a1``:

    A = sum_k c_k^A phi_k(theta) E_f(k),     B = sum_k c_k^B phi_k(theta) E_f(k) / (2h),

``E_11 = a1 a1``, ``E_22 = a2 a2``, ``E_12 = a1 a2 + a2 a1``, and ``phi_k`` products of
Chebyshev polynomials ``T_i(xi1) T_j(xi2)`` of the parameters mapped to [-1, 1] (a Fourier
series ``1, cos m theta1, sin m theta1`` in a closed theta1), degrees 0..``degree``.  The
value at Z = 0 and the Z-derivative of ``G'`` are ``G0 (I + A)`` and ``G1 (I + A) + G0 B``:
the columns G0, G1 of ``growth.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CorrectionBasis", "reference_frame", "corrected", "corrected_tables", "corrected_design",
           "compensation_checks", "correction_of", "corrected_growth_function"]

#: The tangential tensors of the correction, in the frame (a1, a2, n).
COMPONENTS = ("11", "22", "12")
PARTS = ("stretch", "bending")


def reference_frame(gradX: np.ndarray) -> np.ndarray:
    """``(a1, a2, n)`` as the columns of ``(..., 3, 3)`` from the shell Jacobian ``[X,1 X,2 X,Z]``."""
    a1 = gradX[..., :, 0] / np.linalg.norm(gradX[..., :, 0], axis=-1, keepdims=True)
    n = gradX[..., :, 2] / np.linalg.norm(gradX[..., :, 2], axis=-1, keepdims=True)
    a2 = np.cross(n, a1)
    return np.stack([a1, a2, n], axis=-1)


def _chebyshev(xi: np.ndarray, degree: int) -> np.ndarray:
    return np.stack([np.cos(k * np.arccos(np.clip(xi, -1.0, 1.0))) for k in range(degree + 1)], axis=-1)


def _fourier(theta: np.ndarray, degree: int) -> np.ndarray:
    cols = [np.ones_like(theta)]
    for m in range(1, degree + 1):
        cols += [np.cos(m * theta), np.sin(m * theta)]
    return np.stack(cols[:degree + 1], axis=-1)


@dataclass(frozen=True)
class CorrectionBasis:
    """The basis of the correction on a parameter domain.

    ``domain``: ``((a1, b1), (a2, b2))``; ``periodic``: theta1 closes (Fourier in theta1);
    ``degree``: largest degree per direction; ``thickness``: 2h.  Coefficients are ordered
    part (stretch, bending), component (11, 22, 12), then the scalar functions.
    """

    domain: tuple
    periodic: bool
    degree: int
    thickness: float

    @property
    def functions(self) -> int:
        return (self.degree + 1) ** 2

    @property
    def size(self) -> int:
        return len(PARTS) * len(COMPONENTS) * self.functions

    def scalars(self, t1, t2) -> np.ndarray:
        """``phi_k(theta)``, shape ``(N, functions)``."""
        (a1, b1), (a2, b2) = self.domain
        t1, t2 = np.ravel(t1), np.ravel(t2)
        if self.periodic:
            first = _fourier(2 * np.pi * (t1 - a1) / (b1 - a1), self.degree)
        else:
            first = _chebyshev(2 * (t1 - a1) / (b1 - a1) - 1, self.degree)
        second = _chebyshev(2 * (t2 - a2) / (b2 - a2) - 1, self.degree)
        return (first[:, :, None] * second[:, None, :]).reshape(t1.size, -1)

    def tensors(self, frame: np.ndarray) -> np.ndarray:
        """``E_11, E_22, E_12`` in Cartesian components, shape ``(N, 3, 3, 3)``."""
        a1, a2 = frame[..., :, 0], frame[..., :, 1]
        E11 = a1[..., :, None] * a1[..., None, :]
        E22 = a2[..., :, None] * a2[..., None, :]
        E12 = a1[..., :, None] * a2[..., None, :] + a2[..., :, None] * a1[..., None, :]
        return np.stack([E11, E22, E12], axis=1)

    def fields(self, coefficients, t1, t2, frame) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` at the points, each ``(N, 3, 3)``."""
        c = np.asarray(coefficients, float).reshape(len(PARTS), len(COMPONENTS), self.functions)
        phi = self.scalars(t1, t2)
        E = self.tensors(frame)
        weights = np.einsum("pck,nk->pnc", c, phi)
        A = np.einsum("nc,ncij->nij", weights[0], E)
        B = np.einsum("nc,ncij->nij", weights[1], E) / self.thickness
        return A, B

    def unit(self, index: int) -> np.ndarray:
        e = np.zeros(self.size)
        e[index] = 1.0
        return e

    def label(self, index: int) -> str:
        p, rest = divmod(index, len(COMPONENTS) * self.functions)
        c, k = divmod(rest, self.functions)
        i, j = divmod(k, self.degree + 1)
        return f"{PARTS[p]} {COMPONENTS[c]} ({i}, {j})"


def corrected(G: np.ndarray, Z: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``G (I + A + Z B)`` at points with thickness coordinates ``Z``."""
    return G @ (np.eye(3) + A + np.asarray(Z)[..., None, None] * B)


def corrected_tables(G0, G1, A, B) -> tuple[np.ndarray, np.ndarray]:
    """The value and Z-derivative at Z = 0 of ``(G0 + Z G1 + ...) (I + A + Z B)``."""
    eye = np.eye(3)
    return G0 @ (eye + A), G1 @ (eye + A) + G0 @ B


def corrected_design(design, basis: CorrectionBasis, coefficients, record: dict):
    """The :class:`growshell.growth.result.Design` with the corrected growth on its grid.

    ``G0, G1`` become :func:`corrected_tables`; the symbolic parts and the paper's growth
    functions are dropped (they describe the stress-free design); an exact-in-thickness design
    keeps its exact growth, times the correction.  The stress-free design's checks move to
    ``checks["stress_free_design"]``; ``checks["compensation"]`` records
    ``record`` and that the growth is no longer stress-free: the largest change of the metric
    ``G0^T G0`` (relative), which for the stress-free design is the target's.
    """
    from dataclasses import replace

    from growshell.growth.exact_thickness import ExactGrowth

    T1, T2 = design.grid
    A, B = basis.fields(coefficients, T1.ravel(), T2.ravel(), _frame_at(design.reference, T1, T2))
    shape = design.G0.shape
    G0, G1 = (np.asarray(t, float).reshape(-1, 3, 3) for t in (design.G0, design.G1))
    G0c, G1c = corrected_tables(G0, G1, A, B)
    exact = design.exact
    if exact is not None:
        exact = ExactGrowth("compensated", corrected_growth_function(exact.G, basis, coefficients, design.reference),
                            first_order=None if exact.first_order is None else
                            corrected_growth_function(exact.first_order, basis, coefficients, design.reference))
    checks = compensation_checks(design.checks, G0, G0c, record)
    return replace(design, G0=G0c.reshape(shape), G1=G1c.reshape(shape), functions=None, symbolic_general=None,
                   G_exact=None, exact=exact, fields={}, metric_residual=None, checks=checks)


def correction_of(design) -> tuple[CorrectionBasis, np.ndarray] | None:
    """The basis and coefficients of a compensated formula design, from its checks'
    ``compensation.correction`` record (a design read back from its files too), else None."""
    record = design.checks.get("compensation", {}).get("correction")
    if not record:
        return None
    case = design.case
    basis = CorrectionBasis((tuple(case.domain.theta1), tuple(case.domain.theta2)),
                            str(record["basis"]).startswith("Fourier"), int(record["degree"]), float(case.thickness))
    return basis, np.asarray(record["values"], float)


def corrected_growth_function(G, basis: CorrectionBasis, coefficients, reference):
    """``G(theta, Z) (I + A + Z B)`` of a growth function ``G(t1, t2, Z)``."""
    def corrected_G(t1, t2, Zv):
        t1, t2, Zv = np.broadcast_arrays(*(np.asarray(v, float) for v in (t1, t2, Zv)))
        A, B = basis.fields(coefficients, t1.ravel(), t2.ravel(), _frame_at(reference, t1.ravel(), t2.ravel()))
        values = np.asarray(G(t1, t2, Zv), float).reshape(-1, 3, 3)
        return corrected(values, Zv.ravel(), A, B).reshape(t1.shape + (3, 3))

    return corrected_G


def compensation_checks(design_checks: dict, G0, G0c, record: dict) -> dict:
    """The checks of a corrected design: the stress-free design's own under
    ``stress_free_design``, and ``compensation``: ``record``, ``stress_free: false`` and the
    largest relative change of the metric ``G0^T G0`` (which for the stress-free design is the
    target's)."""
    G0, G0c = (np.asarray(M, float).reshape(-1, 3, 3) for M in (G0, G0c))
    C, Cc = (np.swapaxes(M, -1, -2) @ M for M in (G0, G0c))
    with np.errstate(invalid="ignore", divide="ignore"):
        change = np.linalg.norm(Cc - C, axis=(1, 2)) / np.linalg.norm(C, axis=(1, 2))
    return {"stress_free_design": {k: v for k, v in design_checks.items() if k != "warnings"},
            "warnings": list(design_checks.get("warnings", [])), "compensation": {
                **record, "stress_free": False,
                "metric_change_max": float(np.nanmax(change)),
                "metric_change_definition": "max over the points of |G0'^T G0' - G0^T G0| / |G0^T G0| (Frobenius): "
                                            "how far the corrected growth is from the stress-free one, whose "
                                            "G0^T G0 is the target metric"}}


def _frame_at(surface, t1, t2) -> np.ndarray:
    sample = surface.evaluate(t1, t2)
    return reference_frame(np.stack([sample.g1, sample.g2, sample.n], axis=-1)).reshape(-1, 3, 3)
