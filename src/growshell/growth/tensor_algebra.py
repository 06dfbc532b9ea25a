"""Small NumPy helpers on stacks of vectors and tensors (leading shape S), shared by the schemes."""

from __future__ import annotations

import numpy as np

__all__ = ["outer", "transpose", "frobenius", "masked_max", "inverse"]


def outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a (x) b`` of vectors S + (3,), shape S + (3, 3)."""
    return a[..., :, None] * b[..., None, :]


def transpose(a: np.ndarray) -> np.ndarray:
    """The transpose of each matrix of a stack S + (m, n)."""
    return np.swapaxes(a, -1, -2)


def frobenius(a: np.ndarray) -> np.ndarray:
    """Frobenius norm of each matrix of a stack S + (m, n), shape S."""
    return np.sqrt(np.einsum("...ij,...ij->...", a, a))


def masked_max(values: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Largest value where ``mask`` is True (everywhere when None); a NaN counts as +inf.

    An empty selection gives 0.0 (nothing to complain about).
    """
    values = values if mask is None else values[mask]
    values = np.where(np.isfinite(values), values, np.inf)
    return float(values.max()) if values.size else 0.0


def inverse(a: np.ndarray) -> np.ndarray:
    """Inverse of each square matrix of a stack S + (m, m); NaN where one is singular or not finite."""
    with np.errstate(all="ignore"):
        det = np.linalg.det(np.nan_to_num(a))
    ok = np.isfinite(det) & (det != 0) & np.all(np.isfinite(a), axis=(-1, -2))
    out = np.full(a.shape, np.nan)
    out[ok] = np.linalg.inv(a[ok])
    return out
