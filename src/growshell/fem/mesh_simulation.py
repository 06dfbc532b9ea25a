"""Forward simulation of a mesh design on prisms: :func:`simulate_mesh`.

The same solver and load paths as a formula case (:mod:`growshell.fem.solver`):

- ``"compressible-start"`` (default): the growth ramp ``G_s = I + s (G - I)`` with the
  compressible law (``initial_poisson_ratio``, displacement formulation) at ``path_order``
  (default ``min(3, order)``) on a shell ``path_thickness_factor`` times thicker (the prisms'
  geometry and growth re-evaluated at ``c Z``), brought back to 2h at s = 1, then the fully
  grown state re-solved with the requested law and ``order`` (mixed displacement-pressure for
  nu >= 0.45);
- ``"direct"``: the requested law on every load step;
- ``"from-target"``: no path, Newton from the designed target prisms at s = 1.

The shape error compares the grown base vertices with the target's vertices after the best
rigid motion (none for a held shell), relative to the target's bounding-box diagonal.  The
coarser path meshes and designed histories of formula cases are not used here.

Held and loaded prisms (``[simulation.supports]``, ``[simulation.loads]``) follow the rules of
formula cases (:mod:`growshell.fem.loading`, :func:`growshell.fem.simulation_plan.mounted_later`):
the clamped vertices (a boundary loop, every loop, or vertex numbers) hold their prism columns
at the target prisms, from the start or mounted at s = 1, and the loads ramp with the growth
or after it.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from growshell.errors import ConvergenceError
from growshell.fem.problem import JudgedSimulation, ShapeError
from growshell.fem.simulation_plan import NEARLY_INCOMPRESSIBLE, StepControl
from growshell.fem.solver import GrowthLog, Scales, grow, solve_state, thickness_continuation
from growshell.geometry.rigid_motion import kabsch

__all__ = ["MeshRun", "MeshSimulation", "grow_mesh", "measure_mesh", "simulate_mesh"]

log = logging.getLogger(__name__)


@dataclass
class MeshSimulation(JudgedSimulation):
    """What the simulation of a mesh design produced.

    Attributes
    ----------
    summary : dict
        ``simulation.json``.
    base_positions : (nv, 3)
        The grown base vertices moved by the best rigid motion onto the target.
    target_positions : (nv, 3)
    distance : (nv,)
    shape_error : ShapeError
    grown_points : ((layers + 1) nv, 3)
        Every prism vertex grown (same rigid motion).
    rotation, translation : the best rigid motion ``R x + t`` applied to the grown points
    stages : list of (s, grown prism points) without the rigid motion
    design : MeshDesign
    model : PrismShellModel or None
        The final model (its state in ``model.gfu``), e.g. to evaluate the grown shell between
        the vertices (:meth:`grown_at`).
    """

    summary: dict
    base_positions: np.ndarray
    target_positions: np.ndarray
    distance: np.ndarray
    shape_error: ShapeError
    grown_points: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    stages: list = field(default_factory=list, repr=False)
    design: object = field(default=None, repr=False)
    model: object = field(default=None, repr=False, compare=False)

    @property
    def rms_error(self) -> float:
        return self.shape_error.rms

    def grown_at(self, faces, barycentric) -> np.ndarray:
        """The grown base surface (best rigid motion applied) at barycentric points of faces."""
        ref = self.design.reference
        w = np.asarray(barycentric, float)
        F = ref.faces[np.asarray(faces)]
        p = np.einsum("ik,ikj->ij", w, ref.vertices[F])
        n = np.einsum("ik,ikj->ij", w, ref.normals[F])
        points = p + 1e-9 * self.design.case.thickness * n   # a hair inside the prism
        u = np.asarray(self.model.u(self.model.mesh(points[:, 0], points[:, 1], points[:, 2])), float).reshape(-1, 3)
        return (p + u) @ self.rotation.T + self.translation

    def save(self, directory, *, force: bool = False, protect=()) -> Path:
        """Write every output (:func:`growshell.fem.mesh_outputs.write_mesh_outputs`), atomically."""
        from growshell.fem.mesh_outputs import write_mesh_outputs
        from growshell.io import atomic_output_dir

        directory = Path(directory)
        case = self.design.case
        inputs = [p for p in (case.source, *case.input_files()) if Path(p).exists()]
        with atomic_output_dir(directory, command="simulate", force=force, protect=[*inputs, *protect]) as tmp:
            write_mesh_outputs(self, tmp)
        return directory


def _model(design, prisms, supports, order, formulation, settings, length, load, held=(), after=False,
           mount=False, correction=None):
    """The prisms' model of ``design``; ``correction``: a compensated design's
    (:func:`growshell.growth.mesh_correction.correction_of`), applied at every point."""
    from growshell.fem.prism_model import PrismShellModel

    return PrismShellModel(prisms, design.target.vertices, design.target.normals, order, settings.shear_modulus,
                           supports=supports, formulation=formulation, pressure_order=settings.pressure_order,
                           compile=settings.compile, length_scale=length, load=load,
                           exact=design.case.thickness_order == "exact", held=held, loads=settings.loads,
                           loads_follow_growth=not after, mount_later=mount, correction=correction)


def _held_and_loaded(design, settings, path: str) -> tuple[np.ndarray, list, bool]:
    """The held reference vertices, their description, and whether the loads ramp after the
    growth; a loaded shell must be held, and a pressure face's boundary held throughout."""
    from growshell.errors import GrowshellError
    from growshell.geometry.triangle_mesh import numbered
    from growshell.loads import free_boundary_vertices, mesh_clamped_vertices

    held, words = mesh_clamped_vertices(settings.supports, design.reference.faces, design.reference.n_vertices)
    loads = settings.loads
    if loads.any and held.size == 0:
        raise GrowshellError("simulation.loads: a loaded shell needs [simulation.supports] clamped = [\"boundary\"] "
                             "(or \"loop K\", or vertex numbers): nothing else would carry the load")
    if loads.pressure:
        free = free_boundary_vertices(held, design.reference.faces)
        if free.size:
            raise GrowshellError(numbered(
                f"simulation.loads.pressure: {free.size} boundary vertices of the {loads.pressure_face} face are "
                f"free (vertex {int(free[0])}, ...): a follower pressure is a potential load only where the face's "
                f"boundary is clamped or closed"))
    after = loads.any and (loads.load_after_growth or path in ("from-target", "compressible-start"))
    return held, words, after


def _mount(model, design, settings, scales, rho):
    """The freely grown prisms moved by the best rigid motion of their base vertices onto the
    target, held there by their clamps, and re-solved."""
    base = model.current_points()[:design.reference.n_vertices]
    model.mount(*kabsch(base, design.target.vertices))
    return _solve_held(model, settings, scales, rho, "the grown shell, mounted on its supports,")


def _solve_held(model, settings, scales, rho, what: str):
    """The state at s = 1 to ``settings.tolerance``; ``what`` names it in the error."""
    res = solve_state(model, model.gfu.vec, settings.tolerance, 4 * settings.max_newton, scales.shift_unit,
                      scales.length, rho)
    if not res.converged:
        raise ConvergenceError(f"{what} did not converge ({res.reason}): Newton correction {res.correction:.2e}, "
                               f"residual {res.residual:.3e}")
    return res


def _ramp_loads(model, settings, scales, glog, rho, progress):
    """The loads from 0 to 1 on the grown shell (its final law and order), then the final solve."""
    from growshell.fem.loading import ramp_load_factor

    def on_step(f, _x, newton):
        if progress is not None:
            progress(1.0, {"phase": "load", "step": glog.steps, "newton": newton, "value": f})

    ramp_load_factor(model, model.gfu.vec, StepControl.from_settings(settings, settings.tolerance), scales,
                     settings, rho, glog, on_step)
    return _solve_held(model, settings, scales, rho, f"the loaded shell ({model.where()})")


def _shape_error(model, design, tolerance: float):
    """``(ShapeError, moved base vertices, distances, raw grown prism points, (R, t))``; a held
    shell is not moved (it is where its supports hold it)."""
    nv = design.reference.n_vertices
    grown = model.current_points()
    base, target = grown[:nv], design.target.vertices
    R, t = kabsch(base, target) if model.held is None else (np.eye(3), np.zeros(3))
    moved = base @ R.T + t
    dist = np.linalg.norm(moved - target, axis=1)
    Rm, tm = kabsch(base * [1, 1, -1], target)
    mirror = np.linalg.norm((base * [1, 1, -1]) @ Rm.T + tm - target, axis=1)
    L = design.target.diagonal
    rms, mx = float(np.sqrt(np.mean(dist ** 2))), float(np.max(dist))
    err = ShapeError(rms=rms / L, max=mx / L, rms_abs=rms, max_abs=mx, bbox_diagonal=L, rms_nodes=rms / L,
                     max_nodes=mx / L, mirror_rms=float(np.sqrt(np.mean(mirror ** 2))) / L,
                     mirror_max=float(np.max(mirror)) / L, tolerance=tolerance)
    return err, moved, dist, grown, (R, t)


def _start_at_target(model, design, prisms) -> None:
    """The displacement of the designed target prisms ``x_v + Z n_t,v``: their vertex values
    (the P1 part), the higher-order dofs zero."""
    from growshell.io.mesh_design_output import prism_points

    tgt = prism_points(design.target.vertices, design.target.normals, prisms.thickness, prisms.layers)
    model.u.vec[:] = 0.0
    model.u.vec.FV().NumPy()[model.vertex_dofs()] = tgt - prisms.points


@dataclass
class MeshRun:
    """The state of a mesh simulation between its phases: what :func:`grow_mesh` made and
    :func:`measure_mesh` reports (``res`` the Newton result of the last solve)."""

    design: object
    settings: object
    prisms: object
    supports: object
    model: object
    scales: Scales
    path: str
    factor: float
    path_end: ShapeError
    res: object
    held_words: list
    after: bool
    logs: dict
    timings: dict
    stages: list
    t_start: float


def simulate_mesh(design, settings, progress=None) -> MeshSimulation:
    """Simulate the growth of a :class:`~growshell.growth.mesh_design.MeshDesign` (module docstring)."""
    import ngsolve as ngs

    ngs.SetNumThreads(int(settings.threads))
    with ngs.TaskManager():
        return measure_mesh(grow_mesh(design, settings, progress))


def grow_mesh(design, settings, progress=None) -> MeshRun:
    """The path, the final solve, and the mount and loads of a held, loaded shell (inside a
    TaskManager)."""
    from growshell.fem.prism_model import choose_mesh_supports, prism_mesh
    from growshell.fem.simulation_plan import mounted_later
    from growshell.growth.mesh_correction import correction_of

    t_start = time.perf_counter()
    timings = {}
    logs = {"growth": GrowthLog(), "thickness": GrowthLog(), "final": GrowthLog(), "load": GrowthLog()}
    nu = None if settings.incompressible else settings.poisson_ratio
    nearly = settings.incompressible or settings.poisson_ratio >= NEARLY_INCOMPRESSIBLE
    final_form = "mixed" if nearly else "displacement"
    L = design.target.diagonal
    scales = Scales(shift_unit=settings.shear_modulus / design.reference.diagonal ** 2, length=L)
    stages = []
    t0 = time.perf_counter()
    prisms = prism_mesh(design.reference, design.case.thickness, settings.layers)
    supports = choose_mesh_supports(design.reference.vertices, design.target.vertices)
    path = settings.path
    if path in ("direct", "from-target"):   # the requested law and order from the start
        first = (settings.order, final_form, nu)
    else:
        path = "compressible-start"
        first = (min(settings.path_order or 3, settings.order), "displacement", settings.initial_poisson_ratio)
    held, held_words, after = _held_and_loaded(design, settings, path)
    mount = bool(held.size) and mounted_later(path, settings.loads.load_after_growth)
    model = _model(design, prisms, supports, first[0], first[1], settings, L, settings.load, held, after, mount,
                   correction_of(design))
    timings["setup_path"] = time.perf_counter() - t0
    log.info("simulate %s: %d prisms (%d layer(s)), order %d, %d dofs, path %s", design.case.name,
             prisms.mesh.ne, prisms.layers, first[0], model.fes.ndof, path)
    t0 = time.perf_counter()
    factor = _grow_path(model, design, prisms, settings, first, scales, logs, stages, timings, path, progress)
    timings["path"] = time.perf_counter() - t0
    path_end = _shape_error(model, design, settings.shape_tolerance)[0]
    log.info("growth path: %d load steps, %d Newton iterations, %.1f s; RMS %.2e", logs["growth"].steps,
             logs["growth"].newton, timings["path"], path_end.rms)
    model, res = _final_solve(model, design, prisms, supports, settings, (settings.order, final_form, nu),
                              scales, logs["final"], progress, timings, held, after, mount)
    if mount:
        res = _mount(model, design, settings, scales, final_rho(settings, model.formulation))
    if after:
        t1 = time.perf_counter()
        res = _ramp_loads(model, settings, scales, logs["load"], final_rho(settings, model.formulation), progress)
        timings["load"] = time.perf_counter() - t1
    return MeshRun(design, settings, prisms, supports, model, scales, path, factor, path_end, res, held_words,
                   after, logs, timings, stages, t_start)


def _grow_path(model, design, prisms, settings, first, scales, logs, stages, timings, path, progress) -> float:
    """The growth path on the first model (or its start at the target); the thickness factor used."""
    lam = None if first[2] is None else settings.lame(first[2])[1]
    rho = settings.penalty_factor * settings.shear_modulus if first[1] == "mixed" else None
    model.set_material(lam, rho)
    factor = 1.0
    if path == "from-target":
        model.set_growth(1.0)
        _start_at_target(model, design, prisms)
        return factor
    x = model.gfu.vec
    model.set_growth(0.0)
    control = StepControl.from_settings(settings, min(settings.step_tolerance, 1e-6))

    def on_step(s, _x, newton):
        stages.append((float(s), model.current_points()))
        if progress is not None:
            progress(s, {"phase": "growth", "step": logs["growth"].steps, "newton": newton, "value": s})

    if path == "compressible-start" and settings.path_thickness_factor > 1.0:
        from growshell.fem.phases import admissible_thickness_factor

        factor = admissible_thickness_factor(model, settings.path_thickness_factor)
    grow(model, x, control, scales, rho=rho, glog=logs["growth"], phase="growth", on_step=on_step)
    if factor > 1.0:
        t1 = time.perf_counter()
        thickness_continuation(model, x, replace(control, max_newton=2 * control.max_newton), scales,
                               glog=logs["thickness"], progress=progress)
        timings["thickness_continuation"] = time.perf_counter() - t1
        log.info("thickness continuation: factor %g -> 1 in %d steps, %d Newton iterations", factor,
                 logs["thickness"].steps, logs["thickness"].newton)
    return factor


def measure_mesh(run: MeshRun) -> MeshSimulation:
    """The shape error and ``simulation.json`` of the run's final state."""
    from growshell.fem.postprocess import distortion

    design, settings, model = run.design, run.settings, run.model
    err, moved, dist, grown, (R, t) = _shape_error(model, design, settings.shape_tolerance)
    summary = _summary(design, settings, run.prisms, model, run.res, err, run.path, run.path_end, run.logs,
                       run.timings, distortion(model), run.supports)
    from growshell.fem.report import thickness_factor_record

    summary["thickness_continuation"] = thickness_factor_record(run.factor)
    summary.update(_held_summary(model, settings, run.held_words, run.after, run.logs))
    run.timings["total"] = time.perf_counter() - run.t_start
    summary["timings_s"] = {k: round(v, 3) for k, v in run.timings.items()}
    log.info("%s: shape error RMS %.2e, max %.2e of the bounding-box diagonal", design.case.name, err.rms, err.max)
    return MeshSimulation(summary=summary, base_positions=moved, target_positions=design.target.vertices,
                          distance=dist, shape_error=err, grown_points=grown @ R.T + t, rotation=R, translation=t,
                          stages=[*run.stages, (1.0, grown)], design=design, model=model)


def final_rho(settings, form: str):
    """The augmented-Lagrangian penalty of the final law (None: a plain minimisation)."""
    if form == "mixed" and (settings.incompressible or settings.final_augmented):
        return settings.penalty_factor * settings.shear_modulus
    return None


def _held_summary(model, settings, words, after: bool, logs) -> dict:
    """``supports`` (held vertices, where nothing is held the three points) and ``loads``."""
    if model.held is None:
        return {}
    loads = settings.loads
    out = {"supports": {**model.support_info, "clamped": list(settings.supports.clamped), "described": words}}
    if loads.any:
        from growshell.fem.loading import loads_record

        out["loads"] = loads_record(loads, after, logs)
    out["shape_error_alignment"] = "none: the shell is held by its supports in the target's placement"
    return out


def _final_solve(model, design, prisms, supports, settings, final, scales, glog, progress, timings, held=(),
                 after=False, mount=False):
    """The fully grown state with the requested law and order, to ``settings.tolerance``."""
    t0 = time.perf_counter()
    order, form, nu = final
    if (model.order, model.formulation) != (order, form):
        new = _model(design, prisms, supports, order, form, settings, scales.length, settings.load, held, after,
                     mount, model.correction)
        new.u.Set(model.u)
        model = new
    model.set_growth(1.0)
    rho = final_rho(settings, form)
    model.set_material(None if nu is None else settings.lame(nu)[1], rho)
    if progress is not None:
        progress(1.0, {"phase": "final", "done": False, "step": 0})
    on_iteration = None if progress is None else (
        lambda k, c, dE: progress(1.0, {"phase": "final", "newton_iteration": k, "correction": c, "energy_change": dE}))
    res = solve_state(model, model.gfu.vec, settings.tolerance, 4 * settings.max_newton, scales.shift_unit,
                      scales.length, rho, glog=glog, on_iteration=on_iteration)
    if not res.converged:
        raise ConvergenceError(f"final solve at s = 1 did not converge ({res.reason}): Newton correction "
                               f"{res.correction:.2e}, residual {res.residual:.3e}")
    timings["final"] = time.perf_counter() - t0
    if progress is not None:
        progress(1.0, {"phase": "final", "done": True, "step": 0, "newton": res.iterations})
    log.info("final solve (%s, order %d, %d dofs): %d Newton iterations, %.1f s", form, order, model.fes.ndof,
             res.iterations, timings["final"])
    return model, res


def _summary(design, settings, prisms, model, res, err, path, path_end, logs, timings, distortion, supports) -> dict:
    from dataclasses import asdict

    from growshell import __version__

    case = design.case
    passed = bool(res.converged and err.rms <= settings.shape_tolerance)
    return {
        "growshell_version": __version__, "case": case.name, "source": str(case.source), "kind": "mesh",
        "passed": passed, "converged": bool(res.converged), "tolerance": settings.shape_tolerance,
        "shape_error": asdict(err),
        "mesh": {"vertices": int(design.reference.n_vertices), "faces": int(design.reference.n_faces),
                 "layers": prisms.layers, "prisms": int(prisms.mesh.ne), "order": model.order,
                 "formulation": model.formulation, "dofs": int(model.fes.ndof),
                 "coupling_dofs": int(model.freedofs.NumSet())},
        "thickness_order": case.thickness_order,
        "path_used": path, "path_end_shape_error": {"rms": path_end.rms, "max": path_end.max},
        "load_steps": logs["growth"].steps, "cutbacks": logs["growth"].cutbacks,
        "newton_iterations": {"growth": logs["growth"].newton, "thickness": logs["thickness"].newton,
                              "final": res.iterations},
        "final": {"correction": float(res.correction), "residual": float(res.residual),
                  "correction_tolerance": settings.tolerance},
        "distortion": float(distortion) if math.isfinite(distortion) else None,
        "supports": {"vertices": [int(v) for v in supports], "note": "three base vertices removing the rigid motions"},
        "settings": settings.as_dict(),
    }
