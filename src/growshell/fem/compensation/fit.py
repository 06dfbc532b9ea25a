"""Growth design under loads: correct the growth so that the held, loaded shell takes the
target shape at equilibrium (``growshell compensate``).

The stress-free design ``G`` (``Eq:GT1`` / ``Eq:GT2``) makes the free shell grow into the
target; held and loaded, the shell settles elsewhere.  The correction
``G' = G (I + A + Z B)`` (:mod:`growshell.growth.correction`: Chebyshev / Fourier fields of
a tangential stretch ``A`` and its rate ``B`` through the thickness, ``P`` coefficients
``c``) is fitted by a Levenberg-Marquardt (damped Gauss-Newton) loop on the residual
``r(c) = phi_base(u(c)) - x`` at the base sample points (the shape error, no rigid motion: the
shell is held):

- the equilibrium ``g(u, c) = dPi/du = 0`` is solved by the model's Newton, warm-started at
  the previous equilibrium moved by the linearised response;
- its sensitivities ``K du/dc_k = -dg/dc_k`` use the factorised tangent ``K`` of the
  converged state (one back-substitution per coefficient); ``dg/dc_k`` is the change of the
  assembled gradient (NGSolve's symbolic derivative of the energy) under a small
  perturbation of ``c_k`` (a forward difference: one assembly per coefficient);
- the gradient of ``|r|^2 / 2`` is ``J^T r`` with ``J = dr/dc`` from those sensitivities,
  and the Gauss-Newton matrix ``J^T J``.

The loop stops when the RMS shape error is at most ``tolerance`` (of the target's
bounding-box diagonal), when a step no longer lowers it by 1 %, or after ``max_iterations``.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np

from growshell.errors import ConvergenceError
from growshell.growth.correction import CorrectionBasis, corrected, reference_frame

__all__ = ["Compensator", "CompensationStep", "Equilibrium", "FitResult", "fit_correction", "formula_compensator",
           "mesh_compensator", "final_equilibrium"]

log = logging.getLogger(__name__)

#: Newton tolerance (relative correction) of the loop's equilibria: their shape errors decide
#: the steps, to far below the stopping tolerance; the last one is solved to the final tolerance.
LOOP_TOLERANCE = 1e-8

#: Relative forward-difference step of dg/dc_k (the gradient is smooth in c: its error is
#: O(FD_STEP), its rounding O(1e-16 / FD_STEP)).
FD_STEP = 1e-7


@dataclass
class CompensationStep:
    """One accepted iterate: shape error (RMS and max, of the bbox diagonal), gradient norm
    ``|J^T r|`` (of the objective ``|r|^2 / 2`` in units of the diagonal squared), damping, time."""

    iteration: int
    rms: float
    max: float
    gradient_norm: float
    damping: float
    newton: int
    time: float

    def as_dict(self) -> dict:
        return dict(vars(self))


@dataclass(frozen=True)
class Equilibrium:
    """How the loop solves the equilibrium: the final Newton tolerance, Newton iterations, the
    solver's scales (:class:`growshell.fem.solver.Scales`) and the augmented-Lagrangian penalty
    (None: a plain minimisation)."""

    tolerance: float
    max_newton: int
    scales: object
    rho: float | None


class Compensator:
    """The corrected growth of a solved final model, and its residual and sensitivities.

    ``model`` at s = 1 and the real thickness, its equilibrium ``x`` (updated in place);
    ``basis`` a :class:`CorrectionBasis`; ``coordinates`` ``(xi1, xi2)`` of the basis and
    ``frame`` (``(N, 3, 3)``, columns ``a1, a2, n``) at the model's integration points, ``Z``
    their thickness coordinates; ``base_displacement(vec) -> (M, 3)`` the displacement of a
    state vector at the ``M`` base samples whose reference and target positions are
    ``reference``, ``target``; ``length`` the target's bounding-box diagonal.  Made by
    :func:`formula_compensator` and :func:`growshell.fem.mesh_compensation.mesh_compensator`.
    """

    def __init__(self, model, x, basis: CorrectionBasis, *, coordinates, frame, Z, base_displacement,
                 reference, target, length: float, equilibrium: Equilibrium):
        self.model, self.x, self.basis = model, x, basis
        self.G = model.G_ip.copy()                     # the stress-free design at the points
        self.t1, self.t2 = coordinates
        self.frame, self.Z = frame, Z
        self.c = np.zeros(basis.size)
        self.base_displacement = base_displacement
        self.reference, self.target, self.length = reference, target, length
        self.equilibrium = equilibrium

    def apply(self, c) -> None:
        """Set the model's growth to ``G (I + A + Z B)`` of the coefficients ``c``."""
        A, B = self.basis.fields(c, self.t1, self.t2, self.frame)
        self.model.set_growth_tensor(corrected(self.G, self.Z, A, B))
        self.c = np.asarray(c, float).copy()

    def residual(self, x) -> np.ndarray:
        """``(phi_base - x_target) / diagonal`` at the base samples, flattened."""
        return ((self.reference + self.base_displacement(x) - self.target) / self.length).ravel()

    def solve(self, x, final: bool = False):
        """The equilibrium from ``x`` (in place) with the final law: to :data:`LOOP_TOLERANCE`
        within the loop, to the final tolerance with ``final``."""
        from growshell.fem.solver import solve_state

        eq = self.equilibrium
        tol = eq.tolerance if final else max(eq.tolerance, LOOP_TOLERANCE)
        return solve_state(self.model, x, tol, eq.max_newton, eq.scales.shift_unit, eq.scales.length, eq.rho)

    def sensitivities(self, x) -> tuple[np.ndarray, list]:
        """``(J, du)``: ``J[:, k] = dr/dc_k`` and the displacement sensitivities (state vectors)."""
        model, c0 = self.model, self.c.copy()
        lam = model.lam_value
        model.set_material(lam, None if lam is not None else self.equilibrium.rho)
        model.assemble_hessian(x)
        columns, du = [], []
        g0 = model.gradient(x)
        for k in range(self.basis.size):
            eps = FD_STEP * max(1.0, abs(c0[k]))
            self.apply(c0 + eps * self.basis.unit(k))
            dg = model.gradient(x)
            dg.data -= g0
            dg.data *= 1.0 / eps
            d = model.solve(dg, 0.0)[0] if k == 0 else model.back_substitute(dg)   # K d = -dg/dc_k
            if d is None:
                raise ConvergenceError("compensate: the tangent of the loaded equilibrium is singular")
            du.append(d.CreateVector(copy=True))
            columns.append((self.base_displacement(d) / self.length).ravel())
        self.apply(c0)
        return np.stack(columns, axis=1), du


@dataclass
class FitResult:
    """The fitted coefficients, the accepted iterates, why the loop stopped, whether the
    tolerance was reached, and the Newton result of the final equilibrium."""

    coefficients: np.ndarray
    tolerance: float
    history: list = field(default_factory=list)
    reason: str = ""
    reached: bool = False
    final: object = None


def formula_compensator(run, basis: CorrectionBasis, kind: type = Compensator) -> Compensator:
    """The :class:`Compensator` of a finished formula :class:`growshell.fem.pipeline.run.Run`: the
    basis in (theta1, theta2), the frame of the reference map, the shape error at the base
    sample grid of :func:`growshell.fem.measurement.sampling.base_sample`.  ``kind``: the class
    made (a subclass with its own parametrisation of the growth, e.g. a layered program's)."""
    from growshell.fem.measurement.sampling import base_grid, evaluate

    model = run.model
    ip = model.ip
    T1, T2 = (T.ravel() for T in base_grid(model))
    gf = model.ngs.GridFunction(model.fes)

    def base_displacement(vec):
        gf.vec.data = vec
        u = gf.components[0] if model.Q is not None else gf
        return evaluate(model, u, T1, T2, np.zeros_like(T1))

    shell = run.shell
    return kind(model, run.x, basis, coordinates=(ip[:, 0], ip[:, 1]), frame=reference_frame(model.gradX_ip),
                Z=ip[:, 2], base_displacement=base_displacement,
                reference=shell.reference_fn(T1, T2).reshape(-1, 3),
                target=shell.target_fn(T1, T2).reshape(-1, 3),
                length=run.length, equilibrium=final_equilibrium(run))


def mesh_compensator(run, geometry, basis, kind: type = Compensator) -> Compensator:
    """The :class:`Compensator` of a finished mesh run: the basis on the reference mesh's
    coordinates (``geometry``, :class:`growshell.growth.mesh_correction.MeshCorrectionGeometry`)
    interpolated at the prisms' points, the residual at the base vertices (``kind``: as
    :func:`formula_compensator`)."""
    model, design = run.model, run.shell.design
    region = model.region
    xi, frame = region.correction_fields(model, geometry)
    nv = design.reference.n_vertices

    def base_displacement(vec):       # the displacement of the surface Z = 0 (base or mid-surface)
        return region.surface_points(model, vec) - design.reference.vertices

    return kind(model, model.gfu.vec, basis, coordinates=(xi[:, 0], xi[:, 1]), frame=frame, Z=region.Z_ip,
                base_displacement=base_displacement, reference=design.reference.vertices,
                target=design.target.vertices, length=run.length, equilibrium=final_equilibrium(run))


def final_equilibrium(run) -> Equilibrium:
    """The equilibrium solves of a compensation: the final solve's tolerance, law and penalty."""
    return Equilibrium(run.plan.final_tolerance, 4 * run.settings.max_newton, run.scales,
                       run.rho if run.plan.final_augmented else None)


def _rms(r: np.ndarray) -> tuple[float, float]:
    d = np.linalg.norm(r.reshape(-1, 3), axis=1)
    return float(np.sqrt(np.mean(d ** 2))), float(d.max())


#: Ridge of the objective, relative to the mean diagonal of J^T J: of all the corrections that
#: fit the target about equally well (the fields are not independent), the smallest.
RIDGE = 1e-8


def _damped_step(J, r, c, mu: float) -> np.ndarray:
    """The Levenberg-Marquardt step of ``|r|^2 / 2 + alpha |c|^2 / 2`` (``alpha = RIDGE`` times the
    mean diagonal of ``J^T J``): ``(J^T J + alpha I + mu diag(J^T J)) dc = -(J^T r + alpha c)``."""
    H = J.T @ J
    scale = np.diag(H).copy()
    alpha = RIDGE * max(float(scale.mean()), 1e-300)
    scale[scale <= 0] = alpha
    return np.linalg.solve(H + alpha * np.eye(len(c)) + mu * np.diag(scale), -(J.T @ r + alpha * c))


def fit_correction(comp: Compensator, *, tolerance: float, max_iterations: int, progress=None) -> FitResult:
    """The Levenberg-Marquardt loop on ``comp`` from its equilibrium ``comp.x`` (see the module)."""
    model, x = comp.model, comp.x
    t0 = time.perf_counter()
    r = comp.residual(x)
    rms, mx = _rms(r)
    out = FitResult(comp.c.copy(), tolerance)
    out.history.append(CompensationStep(0, rms, mx, math.nan, math.nan, 0, 0.0))
    mu = 1e-3
    trial, saved = model.new_vector(), model.new_vector()
    if progress is not None:  # the phase opens (its heading) before the first, long, iteration
        progress(1.0, {"phase": "compensate", "step": 0, "value": rms})
    for it in range(1, max_iterations + 1):
        if rms <= tolerance:
            out.reached, out.reason = True, f"shape error {rms:.3e} <= tolerance {tolerance:g}"
            break
        J, du = comp.sensitivities(x)
        grad = float(np.linalg.norm(J.T @ r))
        out.history[-1].gradient_norm = grad
        accepted = False
        while mu < 1e8:
            dc = _damped_step(J, r, comp.c, mu)
            saved.data = x
            trial.data = x
            for k, d in enumerate(du):          # the linearised response as the predictor
                trial.data += float(dc[k]) * d
            c_old = comp.c.copy()
            comp.apply(c_old + dc)
            res = comp.solve(trial)
            r_new = comp.residual(trial) if res.converged else None
            if r_new is not None and _rms(r_new)[0] < rms:
                x.data = trial
                r, (rms_new, mx) = r_new, _rms(r_new)
                mu = max(mu / 4, 1e-9)
                accepted = True
                break
            comp.apply(c_old)
            x.data = saved
            mu *= 8
        if not accepted:
            out.reason = "no step lowers the shape error (the damping reached its limit)"
            break
        gain = (rms - rms_new) / rms
        rms = rms_new
        out.history.append(CompensationStep(it, rms, mx, math.nan, mu, res.iterations, time.perf_counter() - t0))
        # the gradient is that of the iterate the step started from (history[it - 1], as recorded);
        # this iterate's own is computed by the next iteration, if any
        log.info("compensate: iteration %d, shape error RMS %.3e (max %.3e), damping %.1e; "
                 "stepped from iteration %d (gradient %.2e)", it, rms, mx, mu, it - 1, grad)
        if progress is not None:
            progress(1.0, {"phase": "compensate", "step": it, "newton": res.iterations, "value": rms})
        if gain < 0.01:
            out.reason = f"stagnated: the last step lowered the shape error by {100 * gain:.2f} %"
            break
    else:
        out.reason = f"max_iterations = {max_iterations} reached"
    if rms <= tolerance and not out.reached:
        out.reached, out.reason = True, f"shape error {rms:.3e} <= tolerance {tolerance:g}"
    out.coefficients = comp.c.copy()
    out.final = comp.solve(x, final=True)    # the converged final state in comp.x, to the final tolerance
    if not out.final.converged:
        raise ConvergenceError(f"compensate: the corrected equilibrium did not converge ({out.final.reason})")
    return out
