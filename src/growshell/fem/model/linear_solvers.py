"""The linear solvers of a Newton step: ``(H + shift D) d = -g`` on the condensed system.

One concept, two kinds (``[simulation] solver``): :class:`DirectSolver` factorises the
statically condensed Hessian by NGSolve's ``sparsecholesky`` (a numeric refactorisation,
``Update()``, where the sparsity pattern is the same), and shifts it by the condensed mass
matrix for the trust region; :class:`IterativeSolver` solves the same kind of system by
conjugate gradients preconditioned by NGSolve's element-wise BDDC, to a relative tolerance
set by the Newton method (an inexact Newton method: the forcing term,
:func:`growshell.fem.solver.forcing_term`), without a factor of the whole system.

Both work on the coupling dofs of a ``condense=True`` bilinear form: the model condenses the
right-hand side (``harmonic_extension_trans``), applies the solver's :meth:`apply` and extends
the solution back (``harmonic_extension``, ``inner_solve``) of the solver's ``form``.

The iterative kind assembles its own form (the model's energy integrators plus
``shift * 1/2 w0 |u|^2``), so the trust-region shift is inside the element matrices the BDDC
preconditioner is built from: its Hessian is the condensation of ``H + shift M``, where the
direct kind adds the condensed ``shift M`` to the condensed ``H`` (the same system at
``shift = 0``, the pure Newton steps).  A change of shift re-assembles (the preconditioner is
rebuilt with the matrix); the direct kind only refactorises.  The supports and held dofs are
the model's own free dofs, not the space's Dirichlet dofs: BDDC takes its free dofs from the
space, so they are handed to the space while the form is assembled (else its coarse problem
keeps the rigid motions and is singular).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from growshell.fem import parallel
from growshell.fem.model.shift_matrix import ShiftMatrix

__all__ = ["BDDC_SPACE_FLAGS", "DirectSolver", "IterativeSolver", "LINEAR_SOLVERS", "make_linear_solver", "conjugate_gradients"]

log = logging.getLogger(__name__)

#: The kinds a model is built with (``auto`` is decided before: :func:`growshell.fem.pipeline.cost.choose_solver`).
LINEAR_SOLVERS = ("direct", "iterative")

#: Flags of the displacement space for the iterative solver: the vertices alone make BDDC's coarse
#: space (at order 2 the edges hold one dof each, and with them the coarse problem is about as
#: large as a direct solve).  Thin, flat elements (aspect ratio >> 1) converge faster with the
#: edges in (about half the iterations on the small test shells), at that memory.
BDDC_SPACE_FLAGS = {"wb_withedges": False}

#: The relative residual of a solve that asks for none (a back substitution of the sensitivities).
DEFAULT_RTOL = 1e-8

#: Krylov iterations of one solve at most (then the step counts as failed: the shift is raised).
MAX_KRYLOV = 2000


class DirectSolver:
    """The sparse Cholesky factor of the model's condensed Hessian (``model.a``).

    The Hessian's values are shifted in place, ``H + shift D`` (D the condensed mass), from the
    shift they hold to the next (``+ (new - old) D``): no copy of the Hessian is kept (the
    values differ from a fresh shift of ``H`` by rounding only).  D is held as its values alone
    in the Hessian's pattern (:class:`growshell.fem.model.shift_matrix.ShiftMatrix`)."""

    kind = "direct"
    inexact = False

    def __init__(self, model):
        self.model = model
        self.factor = None
        self._matrix_shift = 0.0     # the shift the matrix's values hold now
        self._factored_shift = None  # the shift of the factor of the matrix now (None: not factorised)
        self.shift_matrix = None     # D's values (ShiftMatrix), made at the first assembly
        self.stats = SolveStats()

    @property
    def tangent_shift(self) -> float | None:
        """The shift of the factorised tangent held now (None: none, or the matrix changed since)."""
        return self._factored_shift if self.factor is not None else None

    @property
    def form(self):
        """The condensed energy form whose matrix is factorised: the model's."""
        return self.model.a

    def reset(self) -> None:
        """Forget the factor (other free dofs: a new symbolic factorisation)."""
        self.factor = None
        self._factored_shift = None

    def release(self) -> None:
        """Drop the factor and the shift's matrix (the model drops the Hessian)."""
        self.release_factor()
        self.shift_matrix = None
        self._matrix_shift = 0.0

    def release_factor(self) -> None:
        """Drop the factor; the Hessian and the shift's matrix stay (the same mass for the next
        Hessian)."""
        self.factor = None
        self._factored_shift = None

    def assemble(self, x) -> None:
        self.form.AssembleLinearization(x)
        self._matrix_shift = 0.0     # the matrix holds the unshifted Hessian
        self._factored_shift = None
        if self.shift_matrix is None:   # (before any factor exists: the mass form is freed at once)
            self.shift_matrix = ShiftMatrix(self.model.condensed_mass_form().mat, self.form.mat)
        self.stats.newton_step()

    def prepare(self, shift: float) -> bool:
        """Shift and factorise; False where the factorisation fails (a singular pivot).  The
        factor of the same matrix and shift is kept (a chord step: :attr:`tangent_shift`)."""
        if self.factor is not None and self._factored_shift == shift:
            return True
        self._factored_shift = None
        if shift != self._matrix_shift:
            self.shift_matrix.add_to(self.form.mat, shift - self._matrix_shift)
            self._matrix_shift = shift
        t0 = time.perf_counter()
        try:
            if self.factor is None:
                self.factor = self.form.mat.Inverse(self.model.freedofs, inverse="sparsecholesky")
            else:  # same sparsity pattern: numeric refactorisation only
                self.factor.Update()
        except Exception as exc:  # singular pivot
            log.debug("factorisation failed: %s", exc)
            self.factor = None
            return False
        finally:
            self.stats.seconds += time.perf_counter() - t0
        self._factored_shift = shift
        return True

    def apply(self, rhs, d, rtol=None) -> bool:
        """``d = K^-1 rhs`` on the coupling dofs (``rtol`` unused: exact)."""
        if self.factor is None:
            raise RuntimeError("no factorised tangent: call solve first")
        t0 = time.perf_counter()
        d.data = self.factor * rhs
        self.stats.seconds += time.perf_counter() - t0
        return True

    def shift_energy(self, dc, dfull) -> float:
        """``d^T D d`` of the shift's matrix: the condensed mass on the coupling part ``dc``."""
        return self.shift_matrix.energy(self.form.mat, dc.FV().NumPy())

    def record(self) -> dict:
        return {"kind": self.kind, **self.stats.record(), "factorisation": "sparsecholesky"}


class SolveStats:
    """Krylov iterations per Newton step (Hessian assembly) and the linear-solve time."""

    def __init__(self):
        self.per_newton: list[int] = []
        self.solves = 0
        self.seconds = 0.0           # factorisations and solves (the iterative kind: Krylov solves)
        self.setup_seconds = 0.0     # the iterative kind: shifted assemblies with the BDDC set-up
        self.setups = 0
        self.fallbacks = 0

    def newton_step(self) -> None:
        self.per_newton.append(0)

    def add(self, iterations: int) -> None:
        self.solves += 1
        if not self.per_newton:
            self.per_newton.append(0)
        self.per_newton[-1] += int(iterations)

    def record(self) -> dict:
        return {"newton_steps": len(self.per_newton), "linear_solve_s": round(self.seconds, 3),
                "setup_s": round(self.setup_seconds, 3), "setups": self.setups,
                "krylov_iterations": int(sum(self.per_newton)), "krylov_solves": self.solves,
                "krylov_per_newton_step": list(self.per_newton), "gmres_fallbacks": self.fallbacks}


def conjugate_gradients(A, P, b, x, rtol: float, maxiter: int, free=None):
    """Preconditioned CG for ``A x = b`` from ``x = 0``; ``free`` (a projector) keeps the search in
    the free dofs.  Returns ``(iterations, status)``, status ``"converged"``, ``"indefinite"``
    (a direction of non-positive curvature ``p^T A p <= 0`` or of ``r^T P r <= 0``: the
    operator or the preconditioner is not positive definite) or ``"maxiter"``.

    Started from 0, every iterate ``x_k`` minimises the quadratic model over a Krylov space
    that holds it, so ``b^T x_k = x_k^T A x_k``: the step is a descent direction and the
    model's decrease is what the trust region predicts (the direct solve's identity)."""
    import ngsolve as ngs

    x[:] = 0.0
    r = b.CreateVector()
    r.data = b
    if free is not None:
        r.data = free * r
    z, w = b.CreateVector(), b.CreateVector()
    z.data = P * r
    if free is not None:
        z.data = free * z
    p = z.CreateVector()
    p.data = z
    rz = ngs.InnerProduct(r, z)
    if not rz > 0:
        return 0, ("converged" if rz == 0 else "indefinite")
    target = rtol * rtol * rz
    for k in range(1, maxiter + 1):
        w.data = A * p
        pw = ngs.InnerProduct(p, w)
        if not pw > 0:
            return k, "indefinite"
        alpha = rz / pw
        x.data += alpha * p
        r.data -= alpha * w
        if free is not None:
            r.data = free * r
        z.data = P * r
        if free is not None:
            z.data = free * z
        rz_new = ngs.InnerProduct(r, z)
        if not rz_new > 0:
            return k, ("converged" if rz_new == 0 else "indefinite")
        if rz_new <= target:
            return k, "converged"
        p.data *= rz_new / rz   # (not p.data = z + beta p: NGSolve would write z into p first)
        p.data += z
        rz = rz_new
    return maxiter, "maxiter"


class IterativeSolver:
    """BDDC-preconditioned CG on the condensed shifted Hessian (GMRES where CG finds it indefinite).

    The space's :data:`BDDC_SPACE_FLAGS` (``wb_withedges=False``, set by the model for this
    kind) keep the coarse space to the vertices: at order 2 the edges hold one dof each, and
    default BDDC puts them all into its coarse (wirebasket) problem, which saves nothing over a
    direct solve.  The coarse problem is factorised by NGSolve's default (sparse Cholesky)."""

    kind = "iterative"
    inexact = True

    def __init__(self, model, maxiter: int = MAX_KRYLOV):
        ngs = self.ngs = model.ngs
        self.model = model
        self.maxiter = int(maxiter)
        self.p_shift = ngs.Parameter(0.0)
        self._x = model.gfu.vec.CreateVector()
        self._assembled_shift = None     # None: the form holds no Hessian at the stored state
        self._form = self._pre = None
        self._build()
        self.stats = SolveStats()

    def _build(self) -> None:
        """The shifted form (the model's energy integrators + ``shift * 1/2 w0 |u|^2``) and its BDDC."""
        ngs, model = self.ngs, self.model
        form = ngs.BilinearForm(model.fes, symmetric=True, condense=True)
        for integrator in model.a.integrators:
            form += integrator
        u = model.fes.TrialFunction()
        u = u[0] if model.Q is not None else u
        form += ngs.Variation(self.p_shift * 0.5 * model.gf_w0 * ngs.InnerProduct(u, u)
                              * ngs.dx(intrules=model.intrules))
        self._pre = ngs.Preconditioner(form, "bddc")   # before any assembly: it takes the element matrices
        self._form = form

    @property
    def form(self):
        """The condensed shifted form (built again after :meth:`release`)."""
        if self._form is None:
            self._build()
        return self._form

    @property
    def pre(self):
        """The BDDC preconditioner of :attr:`form`."""
        if self._pre is None:
            self._build()
        return self._pre

    @property
    def tangent_shift(self) -> float | None:
        """The shift of the assembled tangent (and its preconditioner) held now (None: none)."""
        return self._assembled_shift

    def reset(self) -> None:
        self._assembled_shift = None

    def release(self) -> None:
        """Drop the shifted form, its matrix and the preconditioner (the next :meth:`assemble`
        and :meth:`prepare` build them again)."""
        self._form = self._pre = None
        self._assembled_shift = None

    #: The preconditioner is the iterative solver's factor.
    release_factor = release

    def assemble(self, x) -> None:
        """Remember the state: the Hessian is assembled with the shift of the next solve."""
        self._x.data = x
        self._assembled_shift = None
        self.stats.newton_step()

    def _space_free_dofs(self):
        """The dofs free in the space but held by the model (supports, clamps)."""
        fes = self.model.fes
        space = np.array(list(fes.FreeDofs(True)), dtype=bool)
        return np.flatnonzero(space & ~self.model.free_mask)

    def prepare(self, shift: float) -> bool:
        """Assemble ``H + shift M`` at the stored state (BDDC with it); False where that fails."""
        if self._assembled_shift == shift:
            return True
        fes = self.model.fes
        held = self._space_free_dofs()
        coupling, local = fes.FreeDofs(True), fes.FreeDofs(False)
        self.p_shift.Set(float(shift))
        t0 = time.perf_counter()
        try:
            for d in held:
                coupling.Clear(int(d))
                local.Clear(int(d))
            self.form.AssembleLinearization(self._x)
        except Exception as exc:  # a singular local block of BDDC
            log.debug("BDDC set-up failed: %s", exc)
            self._assembled_shift = None
            return False
        finally:
            for d in held:
                coupling.Set(int(d))
                local.Set(int(d))
            self.p_shift.Set(0.0)
            self.stats.setup_seconds += time.perf_counter() - t0
            self.stats.setups += 1
        self._assembled_shift = shift
        return True

    def apply(self, rhs, d, rtol=None) -> bool:
        """``d ~ K^-1 rhs`` on the model's free coupling dofs to the relative (preconditioned)
        residual ``rtol``; False where neither CG nor GMRES reaches it."""
        ngs = self.ngs
        if self._assembled_shift is None:
            raise RuntimeError("no assembled tangent: call solve first")
        rtol = DEFAULT_RTOL if rtol is None else float(rtol)
        free = ngs.Projector(self.model.freedofs, True)
        t0 = time.perf_counter()
        its, status = conjugate_gradients(self.form.mat, self.pre.mat, rhs, d, rtol, self.maxiter, free)
        if status == "indefinite":   # the shift did not make it definite: GMRES solves it as it is
            from ngsolve.krylovspace import GMResSolver

            self.stats.fallbacks += 1
            solver = GMResSolver(self.form.mat, free @ self.pre.mat @ free, tol=rtol, maxiter=self.maxiter,
                                 restart=200)
            d[:] = 0.0
            r = rhs.CreateVector()
            r.data = free * rhs
            solver.Solve(rhs=r, sol=d)
            its += solver.iterations
            status = "converged" if solver.iterations < self.maxiter else "maxiter"
            log.debug("CG found the shifted Hessian indefinite: GMRES, %d iterations", solver.iterations)
        self.stats.add(its)
        self.stats.seconds += time.perf_counter() - t0
        ok = parallel.all_true(status == "converged" and np.all(np.isfinite(d.FV().NumPy())))
        if not ok:
            log.debug("Krylov solve failed (%s after %d iterations)", status, its)
        return bool(ok)

    def shift_energy(self, dc, dfull) -> float:
        """``d^T M d`` of the shift's matrix: the displacement mass of the whole ``dfull``."""
        return self.model.mass_energy(dfull)

    def record(self) -> dict:
        return {"kind": self.kind, **self.stats.record(), "preconditioner": "bddc (wb_withedges=False)",
                "krylov": "cg (gmres where indefinite)"}


def make_linear_solver(model, kind: str):
    """The solver of ``kind`` (:data:`LINEAR_SOLVERS`) for ``model``."""
    if kind == "direct":
        return DirectSolver(model)
    if kind == "iterative":
        return IterativeSolver(model)
    raise ValueError(f"unknown linear solver {kind!r} (expected one of {', '.join(LINEAR_SOLVERS)})")
