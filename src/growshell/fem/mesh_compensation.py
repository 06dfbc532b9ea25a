"""``compensate`` for mesh cases: the loop of :mod:`growshell.fem.compensation` on the prisms.

The correction fields live on the reference mesh's coordinates
(:class:`growshell.growth.mesh_correction.MeshCorrectionGeometry`), interpolated at the prisms'
integration points like every per-vertex field of :class:`growshell.fem.prism_model.PrismShellModel`;
the residual is the grown base vertices against the target's vertices (no rigid motion: the
shell is held), the shape error of :func:`growshell.fem.mesh_simulation.measure_mesh`.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from growshell.fem.compensation import Compensator, Equilibrium
from growshell.growth.mesh_correction import MeshCorrectionGeometry

__all__ = ["compensate_mesh", "mesh_compensator", "point_fields"]

log = logging.getLogger(__name__)


def point_fields(model, geometry: MeshCorrectionGeometry) -> tuple[np.ndarray, np.ndarray]:
    """``(xi (N, 2), frame (N, 3, 3))`` of the correction at a prism model's integration points
    (the vertex values interpolated, the frame made tangent to the interpolated normal)."""
    import ngsolve as ngs

    layers = model.box.layers + 1
    P1 = ngs.H1(model.mesh, order=1)
    xi = np.stack([model._interpolated(P1, np.tile(geometry.xi[:, k], layers)) for k in range(2)], axis=1)
    return xi, geometry.frames(model._vertex_field(geometry.a1), model.n_ip)


def mesh_compensator(run, geometry: MeshCorrectionGeometry, basis) -> Compensator:
    """The :class:`Compensator` of a finished :class:`growshell.fem.mesh_simulation.MeshRun`."""
    from growshell.fem.mesh_simulation import final_rho

    model, design, settings = run.model, run.design, run.settings
    xi, frame = point_fields(model, geometry)
    nv = design.reference.n_vertices

    def base_displacement(vec):
        return model.vertex_displacements(vec)[:nv]

    eq = Equilibrium(settings.tolerance, 4 * settings.max_newton, run.scales, final_rho(settings, model.formulation))
    return Compensator(model, model.gfu.vec, basis, coordinates=(xi[:, 0], xi[:, 1]), frame=frame, Z=model.Z_ip,
                       base_displacement=base_displacement, reference=design.reference.vertices,
                       target=design.target.vertices, length=design.target.diagonal, equilibrium=eq)


def compensate_mesh(design, settings, *, degree: int = 3, tolerance: float | None = None, max_iterations: int = 8,
                    progress=None):
    """:func:`growshell.fem.compensated.compensate_growth` for a
    :class:`~growshell.growth.mesh_design.MeshDesign`: the held, loaded prisms simulated
    (:func:`growshell.fem.mesh_simulation.grow_mesh`), the growth corrected on the final model,
    and both states measured."""
    import ngsolve as ngs

    from growshell.fem.compensated import Compensation, compensation_record, compensation_summary
    from growshell.fem.compensation import fit_correction
    from growshell.fem.mesh_simulation import grow_mesh, measure_mesh
    from growshell.fem.postprocess import final_measures
    from growshell.growth.mesh_correction import corrected_mesh_design

    geometry = MeshCorrectionGeometry.of(design.reference)
    basis = geometry.basis(degree, design.case.thickness)
    tolerance = settings.shape_tolerance if tolerance is None else float(tolerance)
    timings = {}
    t0 = time.perf_counter()
    ngs.SetNumThreads(int(settings.threads))
    with ngs.TaskManager():
        run = grow_mesh(design, settings, progress)
        before = measure_mesh(run)
        timings["uncorrected"] = time.perf_counter() - t0
        log.info("%s: uncorrected shape error RMS %.3e (max %.3e)", design.case.name, before.shape_error.rms,
                 before.shape_error.max)
        t1 = time.perf_counter()
        fit = fit_correction(mesh_compensator(run, geometry, basis), tolerance=tolerance,
                             max_iterations=max_iterations, progress=progress)
        run.res = fit.final
        timings["correction"] = time.perf_counter() - t1
        after = measure_mesh(run)
        stress = final_measures(run.model, run.model.gfu.vec)
    timings["total"] = time.perf_counter() - t0
    summary = compensation_summary(design.case.name, fit, basis, before, after, stress, timings)
    summary["correction"]["coordinates"] = geometry.source
    record = compensation_record(summary, after)
    return Compensation(uncorrected=before, corrected=after,
                        design=corrected_mesh_design(design, geometry, basis, fit.coefficients, record),
                        basis=basis, coefficients=fit.coefficients, summary=summary)
