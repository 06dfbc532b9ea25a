"""The projected program improved by the FE equilibrium of the layered shell (issue 25, item 2):
:func:`optimise_program`, :class:`ProgramParameters`, :class:`ProgramCompensator`.

The projection (:mod:`growshell.fabrication.program`) takes the design's growth layer by layer
and clips it; it does not ask what shape the layered, clipped shell takes.  The improvement does,
with the machinery of ``compensate`` (:mod:`growshell.fem.compensation.fit`):

- parameters: per stretch (isotropic: the one stretch; orthotropic: along and across ``d``) a
  smooth field of log-stretch corrections, ``delta(x, l) = sum_q sum_j c_qj P_q(zeta_l) phi_j(x)``:
  ``phi_j`` the scalar functions of the compensate basis
  (:class:`growshell.growth.correction.CorrectionBasis`: Chebyshev in theta, Fourier in a closed
  theta1, for a formula case; Chebyshev in the reference mesh's correction coordinates, at the
  face centroids, for a mesh case), ``P_q`` Legendre polynomials of the layer's mid-height
  ``zeta_l`` in [-1, 1], ``q < min(L, LAYER_MODES)`` (a bilayer: a field per layer);
- the program of ``c``: each stretch ``clip(s_projected exp(delta), lo, hi)``, the directions
  (and so the print paths) kept.  The bounds are a projection: where a stretch is clipped its
  change is zero, so are its columns of the Jacobian (a forward difference at a bound sees only
  the move back inside): the projected Gauss-Newton step;
- the residual: the grown surface Z = 0 moved by its best rigid motion (Kabsch, a free shell;
  none where the shell is held) minus the target at the base samples, of the target's diagonal:
  the shape error of ``fabrication.json``; its Jacobian the rotated sensitivities of the
  compensator (``K du/dc_k = -dg/dc_k``, the factorised tangent) with the infinitesimal rigid
  motions projected out (the variable-projection Jacobian of the aligned residual);
- the loop: :func:`growshell.fem.compensation.fit.fit_correction` (Levenberg-Marquardt, each
  step's equilibrium warm-started by the linearised response), stopping at the case's
  ``shape_tolerance``, when a step lowers the error by less than 1 %, or after
  ``max_iterations``.  Where it stops short of the tolerance with bounds binding, the record
  says so and where they bind (per layer the fraction of points at each bound and the points).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from growshell.fabrication.program import LayerProgram, binding_records, clip_to_bounds
from growshell.fabrication.settings import FabricationSettings
from growshell.fem.compensation.fit import Compensator

__all__ = ["ProgramParameters", "ProgramCompensator", "ProgramOptimisation", "program_parameters",
           "optimise_program", "optimisation_record", "rigid_modes", "aligned_jacobian", "bound_points",
           "LAYER_MODES"]

log = logging.getLogger(__name__)

#: The most Legendre modes through the layers of each correction field (a quadratic in Z).
LAYER_MODES = 3
#: A trial equilibrium of the loop: the most Newton iterations per solve, augmented-Lagrangian
#: updates, and Newton iterations in all (the final equilibrium has the compensator's, 4 x
#: max_newton and 60 updates): a trial that does not settle within them is a step too long,
#: which the loop damps and shortens.
TRIAL_NEWTON, TRIAL_OUTER, TRIAL_BUDGET = 100, 20, 150


@dataclass(frozen=True)
class ProgramParameters:
    """The stretches of a program as functions of coefficients ``c`` (module docstring).

    Attributes
    ----------
    base : LayerProgram
        The projected program (``c = 0``).
    phi : (P, F)
        The scalar functions at the program's points.
    modes : (L, Q)
        The Legendre polynomials ``P_q`` at the layers' mid-heights.
    bounds : tuple of (lo, hi)
        Per stretch field its bounds (isotropic: one, orthotropic: along, across).
    description : dict
        The basis, for ``fabrication.json``.
    """

    base: LayerProgram
    phi: np.ndarray
    modes: np.ndarray
    bounds: tuple
    description: dict = field(default_factory=dict)

    @property
    def fields(self) -> int:
        return len(self.bounds)

    @property
    def size(self) -> int:
        return self.modes.shape[1] * self.fields * self.phi.shape[1]

    def unit(self, index: int) -> np.ndarray:
        e = np.zeros(self.size)
        e[index] = 1.0
        return e

    def corrections(self, c) -> np.ndarray:
        """``delta`` per stretch field, layer and point, ``(M, L, P)``."""
        c = np.asarray(c, float).reshape(self.modes.shape[1], self.fields, self.phi.shape[1])
        return np.einsum("lq,qmf,pf->mlp", self.modes, c, self.phi)

    def program_of(self, c) -> LayerProgram:
        """The program of ``c``: the projected stretches times ``exp(delta)``, clipped; its
        ``binding`` recorded, its ``unclipped`` stretches the values before the clipping."""
        delta = self.corrections(c)
        base = self.base
        along = base.stretch_along * np.exp(delta[0])
        across = base.stretch_across * np.exp(delta[-1])
        a, a_lo, a_hi = clip_to_bounds(along, self.bounds[0])
        b, b_lo, b_hi = clip_to_bounds(across, self.bounds[-1])
        isotropic = self.fields == 1
        binding = binding_records(a_lo, a_hi, b_lo, b_hi, isotropic)
        program = base.with_layers(a, a if isotropic else b, base.direction, binding)
        from dataclasses import replace

        return replace(program, unclipped={"stretch_along": along, "stretch_across": across})


def program_parameters(shell, program: LayerProgram, settings: FabricationSettings) -> ProgramParameters:
    """The parameters of ``program`` on its shell (:func:`growshell.fabrication.verify.program_shell`):
    the compensate basis of the shell's kind (``shell.correction``) at the program's points."""
    basis = shell.correction(settings.degree)
    if program.kind == "mesh":
        xi = shell.correction_geometry.at_faces()[0]
        t1, t2 = xi[:, 0], xi[:, 1]
        coordinates = shell.correction_geometry.source
    else:
        t1, t2 = program.where["theta1"], program.where["theta2"]
        coordinates = "theta"
    thickness = float(program.z_top[-1] - program.z_bottom[0])
    zeta = 2.0 * (0.5 * (program.z_bottom + program.z_top) - program.z_bottom[0]) / thickness - 1.0
    count = min(program.layers, LAYER_MODES)
    modes = np.polynomial.legendre.legvander(zeta, count - 1)
    bounds = ((settings.stretch_along,) if settings.isotropic else (settings.stretch_along, settings.stretch_across))
    description = {"basis": "Fourier x Chebyshev" if basis.periodic else "Chebyshev x Chebyshev",
                   "coordinates": coordinates, "degree": int(settings.degree), "functions": int(basis.functions),
                   "layer_modes": int(count), "stretch_fields": len(bounds),
                   "coefficients": int(count * len(bounds) * basis.functions),
                   "form": "stretch = clip(projected stretch * exp(sum_q sum_j c_qj P_q(zeta_layer) phi_j(x)), lo, hi)"}
    return ProgramParameters(program, basis.scalars(t1, t2), modes, bounds, description)


def rigid_modes(points: np.ndarray) -> np.ndarray:
    """The infinitesimal rigid motions at ``points`` (M, 3) as columns ``(3 M, 6)``: the three
    translations and the rotations ``e_a x (p - pbar)``."""
    r = points - points.mean(axis=0)
    columns = []
    for a in range(3):
        e = np.zeros(3)
        e[a] = 1.0
        columns.append(np.broadcast_to(e, points.shape).ravel())
    for a in range(3):
        e = np.zeros(3)
        e[a] = 1.0
        columns.append(np.cross(e, r).ravel())
    return np.stack(columns, axis=1)


class _Abandoned(Exception):
    """A trial equilibrium stopped after :data:`TRIAL_BUDGET` Newton iterations (read as a
    Newton result that did not converge)."""

    converged = False

    def __init__(self, iterations: int):
        super().__init__(f"abandoned after {iterations} Newton iterations")
        self.iterations = int(iterations)
        self.reason = str(self)


class ProgramCompensator(Compensator):
    """A :class:`~growshell.fem.compensation.fit.Compensator` whose coefficients are a program's
    (:class:`ProgramParameters`, its ``basis``): the model grows by the program of ``c``, the
    residual is aligned by the best rigid motion (module docstring).  Made by
    :func:`growshell.fem.compensation.fit.formula_compensator` or ``mesh_compensator`` with
    ``kind=ProgramCompensator``, then :meth:`attach` ed."""

    def attach(self, growth_of, align: bool) -> "ProgramCompensator":
        """``growth_of(program) -> (N, 3, 3)`` at the model's points; ``align``: a free shell."""
        self.growth_of, self.align = growth_of, bool(align)
        self.program = self.basis.base
        return self

    def apply(self, c) -> None:
        program = self.basis.program_of(c)
        self.model.set_growth_tensor(self.growth_of(program))
        self.c, self.program = np.asarray(c, float).copy(), program

    def solve(self, x, final: bool = False):
        """The equilibrium from ``x`` (in place): the final one as the compensator solves it; a
        trial within :data:`TRIAL_NEWTON` iterations per Newton solve and :data:`TRIAL_OUTER`
        augmented-Lagrangian updates (a trial that does not settle is a step too long: the loop
        damps it and tries a shorter one)."""
        from growshell.fem.compensation.fit import LOOP_TOLERANCE
        from growshell.fem.solver import solve_state

        t0 = time.perf_counter()
        if final:
            result = super().solve(x, final)
        else:
            eq = self.equilibrium

            def budget(k, correction, energy_change):
                if k >= TRIAL_BUDGET:
                    raise _Abandoned(k)

            try:
                result = solve_state(self.model, x, max(eq.tolerance, LOOP_TOLERANCE),
                                     min(eq.max_newton, TRIAL_NEWTON), eq.scales.shift_unit, eq.scales.length,
                                     eq.rho, outer_max=TRIAL_OUTER, on_iteration=budget)
            except _Abandoned as stop:
                result = stop
        log.info("fabrication: %s equilibrium of the program, %d Newton iterations, %s, %.1f s",
                 "final" if final else "trial", result.iterations,
                 "converged" if result.converged else "not converged", time.perf_counter() - t0)
        return result

    def residual(self, x) -> np.ndarray:
        from growshell.geometry.rigid_motion import kabsch

        points = self.reference + self.base_displacement(x)
        R = np.eye(3)
        if self.align:
            R, t = kabsch(points, self.target)
            points = points @ R.T + t
        self.alignment = (R, points)
        return ((points - self.target) / self.length).ravel()

    def sensitivities(self, x) -> tuple[np.ndarray, list]:
        t0 = time.perf_counter()
        self.residual(x)                         # the alignment of x (the last residual may be a trial's)
        J, du = super().sensitivities(x)
        log.info("fabrication: sensitivities of %d coefficients, %.1f s", J.shape[1], time.perf_counter() - t0)
        return aligned_jacobian(J, *self.alignment, align=self.align), du


def aligned_jacobian(J: np.ndarray, R: np.ndarray, points: np.ndarray, align: bool = True) -> np.ndarray:
    """The Jacobian ``(3 M, P)`` of the aligned residual from that of the unaligned points ``J``:
    each point's rows rotated by the best rotation ``R``, and (``align``) the infinitesimal rigid
    motions at the aligned ``points`` (M, 3) projected out (variable projection: the rigid motion
    follows the points to first order)."""
    M, P = points.shape[0], J.shape[1]
    J = np.einsum("ij,mjp->mip", R, J.reshape(M, 3, P)).reshape(3 * M, P)
    if align:
        Q = np.linalg.qr(rigid_modes(points))[0]
        J = J - Q @ (Q.T @ J)
    return J


def bound_points(program: LayerProgram) -> list[list[int]]:
    """Per layer the points (faces, or formula grid points in C order) where a bound binds: the
    stretches clipped (relative change above :data:`growshell.fabrication.program.BINDING_TOLERANCE`)."""
    from growshell.fabrication.program import BINDING_TOLERANCE

    out = []
    for k in range(program.layers):
        clipped = np.zeros(program.n_points, dtype=bool)
        for key in ("stretch_along", "stretch_across"):
            before, after = program.unclipped[key][k], getattr(program, key)[k]
            clipped |= np.abs(before - after) > BINDING_TOLERANCE * np.abs(after)
        out.append([int(i) for i in np.flatnonzero(clipped)])
    return out


@dataclass(frozen=True)
class ProgramOptimisation:
    """The result of :func:`optimise_program`.

    Attributes
    ----------
    projected, program : LayerProgram
        The projected program and the optimised one (the projected one where nothing was done).
    projected_simulation, simulation : Simulation
        Their FE simulations (the same object where nothing was done).
    record : dict
        ``fabrication.json``'s ``"optimisation"``.
    """

    projected: LayerProgram
    program: LayerProgram
    projected_simulation: Any
    simulation: Any
    record: dict

    @property
    def iterations(self) -> int:
        return int(self.record.get("iterations", 0))


def _skipped(projected, program, sim, reason: str) -> ProgramOptimisation:
    log.info("fabrication: no optimisation (%s)", reason)
    return ProgramOptimisation(program, program, sim, sim, {"done": False, "reason": reason, "iterations": 0})


def optimisation_record(fit, parameters: ProgramParameters, program: LayerProgram, seconds: float) -> dict:
    """``fabrication.json``'s ``"optimisation"`` of a finished fit: the history, why it stopped,
    whether the bounds bind and where (per layer the fractions and the points)."""
    worst = max((b["any"] for b in program.binding), default=0.0)
    limited = bool(not fit.reached and worst > 0.0)
    reason = fit.reason
    if limited:
        reason += (f"; the bounds bind on {100 * worst:.0f}% of the points of the worst layer: the best error "
                   "within the material's bounds for this parametrisation")
    return {"done": True, "reached": bool(fit.reached), "reason": reason, "bounds_limit": limited,
            "iterations": len(fit.history) - 1, "tolerance": float(fit.tolerance),
            "history": [step.as_dict() for step in fit.history], "parameters": parameters.description,
            "binding": program.binding, "bound_points": bound_points(program),
            "coefficients": [float(v) for v in fit.coefficients], "time_s": float(seconds),
            "method": "Levenberg-Marquardt on the aligned base-surface residual (the compensate loop); the bounds "
                      "a projection (clipped stretches, their Jacobian columns zero); sensitivities "
                      "K du/dc = -dg/dc of the layered shell's equilibrium"}


def optimise_program(design, program: LayerProgram, settings: FabricationSettings, simulation, *,
                     optimise: bool = True, progress=None) -> ProgramOptimisation:
    """Simulate the projected ``program`` of ``design`` and improve it (module docstring).

    ``simulation``: the case's simulation settings (:func:`growshell.fabrication.verify.program_shell`
    aligns the layers).  ``optimise`` False, ``settings.max_iterations == 0``, a projected
    program within the tolerance or an unconverged simulation: the projected program only.
    """
    from growshell.fabrication.verify import program_growth_at, program_shell, set_program
    from growshell.fem.compensation.fit import fit_correction, formula_compensator, mesh_compensator
    from growshell.fem.measurement.report import postprocess
    from growshell.fem.pipeline.plan import plan
    from growshell.fem.pipeline.simulate import phases_run

    shell, chosen = program_shell(design, program, simulation)
    the_plan = plan(shell, chosen)
    t0 = time.perf_counter()
    with phases_run(shell, chosen, the_plan, progress, "fabrication") as run:
        run.timings["total"] = time.perf_counter() - t0
        projected = postprocess(run)
        projected.summary["wall_time"] = dict(run.timings)
        error, tolerance = float(projected.shape_error.rms), float(projected.shape_error.tolerance)
        if not optimise or settings.max_iterations == 0:
            return _skipped(program, program, projected, "not asked for (optimise = false or max_iterations = 0)")
        if error <= tolerance:
            return _skipped(program, program, projected, f"the projected program is within the tolerance "
                                                         f"({error:.3e} <= {tolerance:g})")
        if not projected.summary.get("converged", True):
            return _skipped(program, program, projected, "the projected program's simulation did not converge")
        t1 = time.perf_counter()
        parameters = program_parameters(shell, program, settings)
        log.info("%s: optimising the program, %d coefficients (%s)", design.case.name, parameters.size,
                 parameters.description["basis"])
        comp = (formula_compensator(run, parameters, kind=ProgramCompensator) if program.kind == "formula" else
                mesh_compensator(run, shell.correction_geometry, parameters, kind=ProgramCompensator))
        comp.attach(lambda p: program_growth_at(run.model, p, design.reference), align=run.model.held is None)
        mismatch = float(np.max(np.abs(comp.growth_of(program) - run.model.G_ip)))
        if mismatch > 1e-9:
            log.warning("fabrication: the program's growth at the points differs from the model's by %.1e", mismatch)
        fit = fit_correction(comp, tolerance=tolerance, max_iterations=settings.max_iterations, progress=progress)
        run.final = fit.final
        optimised = parameters.program_of(fit.coefficients)
        set_program(shell, optimised, design.reference)
        run.timings["optimisation"] = time.perf_counter() - t1
        run.record(1.0, "optimised")
        run.timings["total"] = time.perf_counter() - t0
        after = postprocess(run)
    after.summary["growth"]["kind"] = f"layered program, optimised ({optimised.layers} layers)"
    record = optimisation_record(fit, parameters, optimised, run.timings["optimisation"])
    log.info("%s: optimised program, shape error RMS %.3e -> %.3e in %d iterations (%s)", design.case.name, error,
             after.shape_error.rms, record["iterations"], record["reason"])
    return ProgramOptimisation(program, optimised, projected, after, record)
