"""The trust-region shift's matrix D of the direct solver: the condensed mass, held as its
values alone, in single precision, in the sparsity pattern of the condensed Hessian.

The direct solver factorises ``H + shift D`` with the shift added to the Hessian's values in
place (:class:`growshell.fem.model.linear_solvers.DirectSolver`), and the trust region needs
``d^T D d`` of each step.  Both only need D's values in the Hessian's pattern: the graph (the
column indices and row starts) is the Hessian's own, read from its matrix at each use, so no
second sparse matrix is held.  The values are stored as float32: D is a regularisation, any
symmetric positive definite matrix consistent between the factor and ``d^T D d`` serves, and
the rounding (relative 6e-8 per entry) leaves the mass matrix positive definite.  Held so, D
costs a third of an assembled matrix (4 bytes per entry where a matrix holds 8 + 4): 57 MiB
where the matrix took 170 at 8k faces (15 million entries).

Work goes by chunks of about a million entries, so no temporary the size of the matrix is made.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["ShiftMatrix"]

#: Matrix entries per chunk of the in-place update and the quadratic form.
CHUNK = 1 << 20


def _graph(matrix):
    """The column indices and row starts of an NGSolve sparse matrix (views, no copy)."""
    _, colind, rowptr = matrix.CSR()
    return np.asarray(colind), np.asarray(rowptr)


def _row_chunks(rowptr: np.ndarray):
    """``(r0, r1, k0, k1)``: rows ``r0:r1`` holding entries ``k0:k1``, about :data:`CHUNK` each."""
    n = len(rowptr) - 1
    rows = max(1, int(CHUNK * n / max(1, int(rowptr[-1]))))
    for r0 in range(0, n, rows):
        r1 = min(n, r0 + rows)
        yield r0, r1, int(rowptr[r0]), int(rowptr[r1])


class ShiftMatrix:
    """D's values (float32) in the pattern of the Hessian ``matrix`` it was made for."""

    def __init__(self, mass_matrix, hessian_matrix):
        """From an assembled condensed mass matrix with the Hessian's sparsity pattern (checked)."""
        colind, rowptr = _graph(hessian_matrix)
        m_colind, m_rowptr = _graph(mass_matrix)
        if not (np.array_equal(rowptr, m_rowptr) and np.array_equal(colind, m_colind)):
            raise RuntimeError("Hessian and mass matrix have different sparsity patterns")
        self.values = mass_matrix.AsVector().FV().NumPy().astype(np.float32)

    def _check(self, values: np.ndarray) -> None:
        if values.shape != self.values.shape:
            raise RuntimeError("the Hessian's sparsity pattern changed since the shift matrix was made")

    def add_to(self, matrix, factor: float) -> None:
        """``matrix += factor D``, in place."""
        values = matrix.AsVector().FV().NumPy()
        self._check(values)
        for _, _, k0, k1 in _row_chunks(_graph(matrix)[1]):
            values[k0:k1] += factor * self.values[k0:k1]

    def energy(self, matrix, d: np.ndarray) -> float:
        """``d^T D d`` for a vector ``d`` of the coupling dofs (numpy), by the graph of ``matrix``."""
        colind, rowptr = _graph(matrix)
        self._check(colind)
        total = 0.0
        for r0, r1, k0, k1 in _row_chunks(rowptr):
            block = sp.csr_matrix((self.values[k0:k1].astype(np.float64), colind[k0:k1],
                                   (rowptr[r0:r1 + 1] - k0).astype(np.int32)), shape=(r1 - r0, len(d)))
            total += float(d[r0:r1] @ (block @ d))
        return total
