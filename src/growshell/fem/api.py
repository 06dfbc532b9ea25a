"""Forward simulation of a growth design: :func:`simulate_growth`.

With ``path = "compressible-start"`` (default) the growth is followed at order 3 on a mesh
with ``path_coarsening`` times the elements, with a compressible law
(``initial_poisson_ratio``) on a shell ``path_thickness_factor`` times thicker; at s = 1 the
state is carried over to the final mesh, the thickness brought back to 2h (thickness
continuation), optionally the bulk modulus raised (``material_continuation``), and the fully
grown state re-solved to a tight tolerance with the requested law and order.  This is
legitimate because the designed target is stress-free, so its shape depends neither on the
isotropic law nor on the path.  With ``path = "direct"`` the requested law is used on every
load step at the real thickness, nearly or exactly incompressible materials through the
mixed displacement-pressure formulation solved by an augmented Lagrangian.  With
``path = "from-target"`` there is no growth path: Newton starts at full growth from the
designed target shell ``x + Z n_t`` on the final discretisation (is the target a stress-free
equilibrium of the design, and how far from it does the shell settle?).
``simulation.json`` records which path, meshes and formulations were used.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from pathlib import Path

import numpy as np
import sympy

from growshell.errors import ConvergenceError, GrowshellError
from growshell.fem.problem import DEFAULTS, GrowthProblem, SimulationResult, SimulationSettings
from growshell.fem.reference import rename_symbols
from growshell.fem.shape_error import bounding_box_diagonal, mirror_error, self_contact, shape_error
from growshell.fem.symbols import THETA1, THETA2

__all__ = ["simulate_growth", "resolve", "problem_from_design", "choose_supports", "NEARLY_INCOMPRESSIBLE"]

log = logging.getLogger(__name__)

#: Poisson ratios from which the direct path switches to the mixed formulation.
NEARLY_INCOMPRESSIBLE = 0.45

#: RMS shape error (relative to the target's bounding-box diagonal) above which a run warns
#: that the shell went to another branch: at once when the growth path ends there, and again
#: for the final state.
FAR = 0.05


def problem_from_design(case, design, prefer_symbolic: bool = True) -> GrowthProblem:
    """A :class:`GrowthProblem` from a ``growshell.case.Case`` and a ``GrowthDesign``
    (symbolic ``G0 + Z G1`` when the design has it, else its tables)."""
    from growshell.fem.symbols import Z

    dom = case.domain
    sym = None
    if prefer_symbolic:
        g0 = getattr(design, "G0_symbolic", None)
        g1 = getattr(design, "G1_symbolic", None)
        if g0 is not None and g1 is not None:
            sym = sympy.Matrix(g0) + Z * sympy.Matrix(g1)
    table = None
    if sym is None:
        table = (np.asarray(design.theta1), np.asarray(design.theta2), np.asarray(design.G0), np.asarray(design.G1))
    return GrowthProblem(reference=case.reference, target=case.target,
                         domain=(tuple(dom.theta1), tuple(dom.theta2)), thickness=case.thickness,
                         growth_symbolic=sym, growth_table=table, name=getattr(case, "name", "shell"))


# ---------------------------------------------------------------------------- helpers
def _surface_function(exprs):
    exprs = [rename_symbols(e) for e in exprs]
    f = sympy.lambdify((THETA1, THETA2), exprs, modules="numpy")

    def evaluate(a, b):
        a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
        return np.stack([np.broadcast_to(np.asarray(v, float), a.shape) for v in f(a, b)], axis=-1)

    return evaluate


def choose_supports(box, reference_fn, target_fn, candidates: int = 7):
    """Three base vertices (i, j) spanning a large triangle in the reference and the target.

    The supports (one vertex fixed, one held in two components, one in one component)
    remove the rigid motions only, so they carry no load at an equilibrium.
    """
    n1, n2, _ = box.elements
    imax = n1 - 1 if box.periodic else n1
    I = np.unique(np.round(np.linspace(0, imax, min(candidates, imax + 1))).astype(int))
    J = np.unique(np.round(np.linspace(0, n2, min(candidates, n2 + 1))).astype(int))
    ii, jj = (a.ravel() for a in np.meshgrid(I, J, indexing="ij"))
    t1 = box.t1[ii]
    t2 = box.t2[jj]
    P = reference_fn(t1, t2)
    Q = target_fn(t1, t2)
    dP = bounding_box_diagonal(P) or 1.0
    dQ = bounding_box_diagonal(Q) or 1.0
    combos = np.array(list(itertools.combinations(range(len(ii)), 3)))

    def area(X):
        a, b, c = X[combos[:, 0]], X[combos[:, 1]], X[combos[:, 2]]
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)

    score = np.minimum(area(P) / dP ** 2, area(Q) / dQ ** 2)
    best = combos[int(np.argmax(score))]
    # the fully fixed vertex: the one closest to the middle of the parameter domain
    mid = np.array([0.5 * (box.t1[0] + box.t1[-1]), 0.5 * (box.t2[0] + box.t2[-1])])
    order = sorted(best, key=lambda k: np.hypot(t1[k] - mid[0], t2[k] - mid[1]))
    return [(int(ii[k]), int(jj[k])) for k in order]


def _shape_error_now(model, x, ref_fn, tgt_fn) -> dict:
    """RMS / max shape error of the state ``x`` of ``model`` (relative to the target's
    bounding-box diagonal, after the best rigid motion)."""
    from growshell.fem.postprocess import base_sample

    base = base_sample(model, x, ref_fn, tgt_fn)
    err = shape_error(base["simulated"], base["target"])
    return {"rms": float(err["rms"]), "max": float(err["max"])}


def _ramp_text(load: str) -> str:
    return "G_s = I + s (G - I)" if load == "linear" else "U_s = I + s (U - I), U = sqrt(G^T G)"


class _Stage:
    """A recorded state of the growth: load parameter, model and a copy of its vector."""

    def __init__(self, s, model, vec, phase):
        self.s = float(s)
        self.model = model
        self.vec = vec
        self.phase = phase
        self.thickness_factor = model.thickness_factor
        self.lam = getattr(model, "lam_value", None)


# ---------------------------------------------------------------------------- main
def simulate_growth(problem: GrowthProblem, settings: SimulationSettings | None = None, progress=None,
                    out_dir: str | Path | None = None) -> SimulationResult:
    """Simulate the growth of ``problem`` to full growth and measure the shape error.

    Parameters
    ----------
    problem : GrowthProblem
    settings : SimulationSettings, optional
        Defaults: :data:`growshell.fem.DEFAULTS`.
    progress : callable, optional
        ``progress(s, info)`` after each accepted step: ``info["phase"]`` is ``"growth"``
        (load parameter ``s``), ``"transfer"`` (to the final mesh, at its start),
        ``"thickness"`` / ``"material"`` (continuations at ``s = 1``,
        their parameter in ``info["value"]``), then ``"final"`` before (``info["done"]``
        False) and after the final solve.
    out_dir : path, optional
        If given, all outputs are written there (atomically: a temporary sibling renamed
        into place on success).

    Raises
    ------
    ConvergenceError
        A load step or the final solve does not converge (message: s reached, residual).
    GrowshellError
        The problem is invalid for a simulation (singular reference map, det G <= 0, ...).
    """
    import ngsolve as ngs

    settings = settings or DEFAULTS
    ngs.SetNumThreads(int(settings.threads))
    with ngs.TaskManager():
        result = _simulate(problem, settings, progress)
    if out_dir is not None:
        from growshell.fem.outputs import write_outputs
        from growshell.io import atomic_output_dir

        with atomic_output_dir(out_dir, command="simulate") as tmp:
            write_outputs(result, tmp)
    return result


def resolve(problem: GrowthProblem, start: SimulationResult, settings: SimulationSettings | None = None,
            progress=None) -> SimulationResult:
    """Re-solve the fully grown state of ``start`` on the discretisation of ``settings``.

    The end state of ``start`` is interpolated onto the new mesh and the equilibrium at
    s = 1 is solved to ``settings.tolerance`` (no growth path).  Used for mesh refinement
    studies; the result's summary has ``path_used = "resolved"``.
    """
    import ngsolve as ngs

    settings = settings or DEFAULTS
    if start.state is None:
        raise GrowshellError("the earlier result carries no solver state")
    ngs.SetNumThreads(int(settings.threads))
    with ngs.TaskManager():
        result = _simulate(problem, settings, progress, start=start)
    result.summary["path_used"] = "resolved"
    return result


def _simulate(problem: GrowthProblem, settings: SimulationSettings, progress, start=None) -> SimulationResult:
    import ngsolve as ngs

    from growshell.fem.growthfield import GrowthField
    from growshell.fem.mesh import auto_elements, box_mesh, is_closed_in_theta1
    from growshell.fem.model import ShellModel
    from growshell.fem.reference import reference_map
    from growshell.fem.solver import GrowthLog, grow, solve_state, thickness_continuation

    t_start = time.perf_counter()
    timings = {}
    refmap = reference_map(problem.reference)
    growth = GrowthField.from_problem(problem)
    ref_fn = _surface_function(problem.reference)
    tgt_fn = _surface_function(problem.target)
    periodic = is_closed_in_theta1(problem.reference, problem.domain)
    order = settings.order
    elements = settings.elements or auto_elements(problem.target, problem.domain, order, periodic,
                                                  problem.thickness)
    (a1, b1), (a2, b2) = problem.domain
    T1, T2 = np.meshgrid(np.linspace(a1, b1, 41), np.linspace(a2, b2, 41), indexing="ij")
    length = bounding_box_diagonal(tgt_fn(T1, T2).reshape(-1, 3))
    ref_length = bounding_box_diagonal(ref_fn(T1, T2).reshape(-1, 3))
    if not (length > 0 and math.isfinite(length)):
        raise GrowshellError("the target surface has no finite extent")
    mu, lam = settings.lame()
    _, lam0 = settings.lame(settings.initial_poisson_ratio)
    shift_unit = mu / ref_length ** 2
    rho = settings.penalty_factor * mu
    # the nearly incompressible final state in the mixed form (projected volume change): the
    # pure displacement form locks mildly at nu = 0.4995 with one element through the thickness
    nearly = settings.incompressible or settings.poisson_ratio >= NEARLY_INCOMPRESSIBLE
    final_form = settings.final_formulation or ("mixed" if nearly else "displacement")
    if settings.path in ("direct", "from-target"):
        path_form = "mixed" if (settings.incompressible or settings.poisson_ratio >= NEARLY_INCOMPRESSIBLE) \
            else "displacement"
        path_lam = None if settings.incompressible else lam
        final_form = path_form
    else:
        path_form = "displacement"
        path_lam = lam0
    # the load ramps G itself (the paper's G_s = I + s (G - I)) or its right stretch U
    load = settings.load
    path_order = settings.path_order or max(3, min(order, 3))
    path_order = min(path_order, order)
    if settings.path == "from-target":  # no growth path: the final discretisation from the start
        path_order, path_elements = order, tuple(elements)
    elif settings.path_elements:
        path_elements = tuple(settings.path_elements)
    elif settings.path != "direct" and settings.path_coarsening < 1.0:
        # coarsen a direction only where the coarse mesh keeps at least 4 elements
        path_elements = tuple(max(4, int(math.ceil(settings.path_coarsening * n))) if k < 2 and n >= 8 else n
                              for k, n in enumerate(elements))
    else:
        path_elements = tuple(elements)
    growth_elements = path_elements
    same_discretisation = (path_elements == tuple(elements) and path_order == order and path_form == final_form)
    log.info("simulate %s: elements %s order %d (path %s order %d, %s), periodic=%s", problem.name, elements,
             order, path_elements, path_order, settings.path, periodic)

    def final_model():
        """A model on the final discretisation; its supports only remove rigid motions."""
        box = box_mesh(problem.domain, problem.thickness, elements, periodic=periodic)
        return ShellModel(box, refmap, growth, order, mu, formulation=final_form,
                          pressure_order=settings.pressure_order, supports=choose_supports(box, ref_fn, tgt_fn),
                          compile=settings.compile, length_scale=length, load=load)

    # ---------------------------------------------------------------- path
    stages: list[_Stage] = []
    glog = GrowthLog()
    mlog = GrowthLog()  # material continuation
    tlog = GrowthLog()  # thickness continuation
    xlog = GrowthLog()  # transfer from the coarse growth-path mesh
    thick = 1.0
    path_end = None  # shape error at the end of the growth path (None: no growth path)
    if start is not None:  # re-solve the fully grown state of an earlier run on a new discretisation
        pmodel, x = start.state
        path_elements, path_order, path_form = pmodel.box.elements, pmodel.order, pmodel.formulation
        path_lam = pmodel.lam_value
        same_discretisation = False
        growth_elements, growth_dofs = path_elements, int(pmodel.fes.ndof)
        timings["setup_path"] = timings["path"] = 0.0
    elif settings.path == "from-target":
        # no growth path: the final discretisation, started at full growth from the designed
        # target shell x + Z n_t interpolated into its displacement space
        from growshell.fem.postprocess import target_displacement

        t0 = time.perf_counter()
        pmodel = final_model()
        start_u = target_displacement(pmodel, problem.target)
        if start_u is None:
            raise GrowshellError("simulation.path = \"from-target\": the target shell x + Z n_t cannot be "
                                 "evaluated on the mesh (a pole or a singular point of the target)")
        pmodel.u.vec.data = start_u.vec
        x = pmodel.gfu.vec
        growth_dofs = int(pmodel.fes.ndof)
        if settings.record_states:
            v = x.CreateVector()
            v.data = x
            stages.append(_Stage(1.0, pmodel, v, "target"))
        timings["setup_path"] = time.perf_counter() - t0
        timings["path"] = 0.0
    else:
        t0 = time.perf_counter()
        pbox = box_mesh(problem.domain, problem.thickness, path_elements, periodic=periodic)
        supports = choose_supports(pbox, ref_fn, tgt_fn)
        pmodel = ShellModel(pbox, refmap, growth, path_order, mu, formulation=path_form,
                            pressure_order=settings.pressure_order, supports=supports, compile=settings.compile,
                            length_scale=length, load=load)
        timings["setup_path"] = time.perf_counter() - t0
        x = pmodel.gfu.vec
        pmodel.set_growth(0.0)
        pmodel.set_material(path_lam, rho if path_form == "mixed" else None)

        def record(s, vec):
            if settings.record_states:
                v = vec.CreateVector()
                v.data = vec
                stages.append(_Stage(s, pmodel, v, "path"))

        thick = 1.0
        if settings.path != "direct" and settings.path_thickness_factor > 1.0:
            for thick in (settings.path_thickness_factor, math.sqrt(settings.path_thickness_factor), 1.0):
                try:
                    pmodel.set_thickness_factor(thick)
                    break
                except GrowshellError:
                    log.debug("path thickness factor %g not admissible", thick)
        if settings.record_states:
            stages.append(_Stage(0.0, pmodel, x.CreateVector(), "path"))
            stages[-1].vec.data = x
        t0 = time.perf_counter()
        end_tol = settings.tolerance if same_discretisation else min(settings.step_tolerance, 1e-6)
        grow(pmodel, x, lam=path_lam, rho=rho if path_form == "mixed" else None,
             step_tol=settings.step_tolerance, final_tol=end_tol, max_steps=settings.max_steps,
             max_newton=settings.max_newton, initial_step=settings.initial_step, max_step=settings.max_step,
             min_step=settings.min_step, shift_unit=shift_unit, length=length, progress=progress,
             record=record, glog=glog, phase="growth", predictor_order=settings.predictor_order)
        timings["path"] = time.perf_counter() - t0
        log.info("growth path: s = 1 in %d load steps (%d cut-backs), %d Newton iterations, %.1f s", glog.steps,
                 glog.cutbacks, glog.newton, timings["path"])
        growth_dofs = int(pmodel.fes.ndof)
        path_end = _shape_error_now(pmodel, x, ref_fn, tgt_fn)
        log.info("growth path ends at RMS %.2e, max %.2e from the target", path_end["rms"], path_end["max"])
        if path_end["rms"] > FAR:
            log.warning("%s: the growth path ended far from the target (RMS %.2e on the path mesh at s = 1): "
                        "the shell is on another branch, and the rest of the run refines that state",
                        problem.name, path_end["rms"])
        if settings.path != "direct" and tuple(path_elements) != tuple(elements):
            # the growth path ran on a coarser mesh: carry its end state over to the final
            # mesh (same order, law and thickness factor) before the continuations
            t0 = time.perf_counter()
            if progress is not None:
                progress(1.0, {"phase": "transfer", "step": glog.steps})
            tbox = box_mesh(problem.domain, problem.thickness, elements, periodic=periodic)
            tmodel = ShellModel(tbox, refmap, growth, path_order, mu, formulation="displacement",
                                supports=choose_supports(tbox, ref_fn, tgt_fn), compile=settings.compile,
                                length_scale=length, load=load)
            tmodel.set_growth(1.0)
            tmodel.set_thickness_factor(thick)
            tmodel.set_material(path_lam, None)
            tmodel.u.Set(pmodel.u)
            x = tmodel.gfu.vec
            res = solve_state(tmodel, x, end_tol, 4 * settings.max_newton, shift_unit, length, None, glog=xlog)
            if not res.converged:
                raise ConvergenceError(f"transfer of the grown state (s = 1) from the {'x'.join(map(str, path_elements))} "
                                       f"path mesh did not converge ({res.reason}): residual {res.residual:.3e}")
            pmodel = tmodel
            path_elements = tuple(elements)
            timings["transfer"] = time.perf_counter() - t0
            log.info("transfer to the %s mesh: %d Newton iterations, %.1f s", "x".join(map(str, elements)),
                     res.iterations, timings["transfer"])
        if thick > 1.0:
            t0 = time.perf_counter()
            thickness_continuation(pmodel, x, tol=settings.step_tolerance, final_tol=end_tol,
                                   max_newton=2 * settings.max_newton, shift_unit=shift_unit, length=length,
                                   glog=tlog, progress=progress)
            timings["thickness_continuation"] = time.perf_counter() - t0
            log.info("thickness continuation: factor %g -> 1 in %d steps, %d Newton iterations, %.1f s", thick,
                     tlog.steps, tlog.newton, timings["thickness_continuation"])
        if settings.path != "direct" and settings.material_continuation:
            # material continuation on the path discretisation: nu_0 -> nu (bulk modulus
            # interpolated geometrically), the final solve then only refines
            t0 = time.perf_counter()
            nu_end = min(settings.poisson_ratio, NEARLY_INCOMPRESSIBLE) if nearly else settings.poisson_ratio
            k0 = lam0 + 2 * mu / 3
            k1 = settings.lame(nu_end)[1] + 2 * mu / 3

            def set_bulk(t, _m=pmodel):
                _m.set_material(k0 * (k1 / k0) ** t - 2 * mu / 3)

            grow(pmodel, x, lam=None, step_tol=settings.step_tolerance, final_tol=end_tol,
                 max_steps=settings.max_steps, max_newton=settings.max_newton, initial_step=0.25, max_step=1.0,
                 min_step=settings.min_step, shift_unit=shift_unit, length=length, glog=mlog, phase="material",
                 predictor_order=settings.predictor_order, apply=set_bulk, label="t", progress=progress)
            path_lam = settings.lame(nu_end)[1]
            timings["material_continuation"] = time.perf_counter() - t0
            log.info("material continuation: nu %g -> %g in %d steps, %d Newton iterations, %.1f s",
                     settings.initial_poisson_ratio, nu_end, mlog.steps, mlog.newton,
                     timings["material_continuation"])

    # ---------------------------------------------------------------- final solve
    t0 = time.perf_counter()
    if progress is not None:
        progress(1.0, {"phase": "final", "done": False, "step": glog.steps})
    if same_discretisation:
        fmodel = pmodel
        xf = x
    else:
        fmodel = final_model()  # the held dofs keep their transferred values
        timings["setup_final"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        fmodel.u.Set(pmodel.u)
        xf = fmodel.gfu.vec
    fmodel.set_growth(1.0)
    final_rho = rho if (final_form == "mixed" and (settings.incompressible or settings.final_augmented)) else None
    fmodel.set_material(None if settings.incompressible else lam, final_rho)
    fres = solve_state(fmodel, xf, settings.tolerance, 4 * settings.max_newton, shift_unit, length, final_rho)
    fres_its = fres.iterations
    final_info = {"newton_iterations": fres.iterations}
    if same_discretisation:
        final_info["note"] = "path discretisation is the final one"
    if not fres.converged:
        raise ConvergenceError(f"final solve at s = 1 did not converge ({fres.reason}): Newton correction "
                               f"{fres.correction:.2e}, residual {fres.residual:.3e}")
    timings["final"] = time.perf_counter() - t0
    log.info("final solve (%s, order %d, %d dofs): %d Newton iterations, correction %.1e, %.1f s", final_form,
             order, fmodel.fes.ndof, fres.iterations, fres.correction, timings["final"])
    if progress is not None:
        progress(1.0, {"phase": "final", "done": True, "step": glog.steps, "newton": fres_its})
    if settings.record_states:
        v = xf.CreateVector()
        v.data = xf
        stages.append(_Stage(1.0, fmodel, v, "final"))

    # ---------------------------------------------------------------- post-processing
    t0 = time.perf_counter()
    from growshell.fem.postprocess import base_sample, distortion, final_measures, sample_stage, target_distortion

    x_final = xf.CreateVector()
    x_final.data = xf
    base = base_sample(fmodel, xf, ref_fn, tgt_fn)
    measures = final_measures(fmodel, xf)  # (leaves xf in fmodel.gfu)
    measures["distortion"] = distortion(fmodel)
    measures["target_distortion"] = target_distortion(fmodel, problem.target)
    warnings = []

    def warn(text):
        warnings.append(text)
        log.warning("%s: %s", problem.name, text)

    d_fin, d_tgt = measures["distortion"], measures["target_distortion"]
    if math.isfinite(d_fin) and math.isfinite(d_tgt) and d_fin > 10 * d_tgt + 1e-9:
        warn(f"the grown shell settled on an equilibrium other than the designed target: its mean "
             f"distortion {d_fin:.2e} exceeds that of the target shell ({d_tgt:.2e}) - the growth path "
             f"({_ramp_text(load)}) led to another branch")
    contact = self_contact(base["simulated"], base["target"], base["shape"])
    if contact["pairs"]:
        warn(f"the grown shell passes through itself: parts up to {contact['target_distance']:.3g} apart "
             f"in the target meet ({100 * contact['fraction']:.1f} % of the base samples; no contact is "
             f"modelled, so this state is not physical)")
    err = shape_error(base["simulated"], base["target"])
    mirror = mirror_error(base["simulated"], base["target"])
    is_mirror = err["rms"] > 1e-3 and mirror["rms"] < 0.1 * err["rms"]
    if is_mirror:
        warn(f"the grown shell is the mirror image of the target (RMS error {mirror['rms']:.2e} after a "
             f"reflection, {err['rms']:.2e} without): it has the target's metric but the opposite "
             f"handedness, which only the through-thickness (bending) part of the growth tells apart")
    elif err["rms"] > FAR:
        warn(f"the grown shell is far from the target (RMS error {err['rms']:.2e} of its bounding-box "
             f"diagonal): it settled on another equilibrium; path = \"from-target\" checks whether the "
             f"designed target is one")
    nodes = base["node_mask"]
    err_nodes = shape_error(base["simulated"][nodes], base["target"][nodes])
    sampled = [sample_stage(st.model, st.vec, st.s, st.phase, ref_fn, thickness_factor=st.thickness_factor,
                            lam=st.lam)
               for st in stages]
    fmodel.gfu.vec.data = x_final
    xf = fmodel.gfu.vec
    timings["postprocess"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start

    compressible_start = settings.path == "compressible-start"
    path_nu = settings.initial_poisson_ratio if compressible_start else settings.poisson_ratio
    path_desc = {
        "path": settings.path,
        "start": ("the target shell x + Z n_t at s = 1" if settings.path == "from-target" and start is None
                  else "an earlier grown state at s = 1" if start is not None else "the reference shell at s = 0"),
        "growth_path": {
            "formulation": path_form,
            "material": ("incompressible" if path_lam is None else
                         f"compressible, nu = {path_nu}"),
            "elements": list(growth_elements), "order": path_order, "dofs": growth_dofs,
            "continuations_on": list(path_elements),
        },
        "final_solve": {
            "formulation": final_form,
            "material": "incompressible" if settings.incompressible else f"compressible, nu = {settings.poisson_ratio}",
            "elements": list(elements), "order": order, "dofs": int(fmodel.fes.ndof),
        },
    }
    summary = {
        "name": problem.name,
        "path_used": settings.path,
        "path": path_desc,
        "mesh": {"elements": list(elements), "order": order, "periodic_theta1": bool(periodic),
                 "dofs": int(fmodel.fes.ndof), "free_coupling_dofs": int(fmodel.freedofs.NumSet()),
                 "pressure_order": fmodel.pressure_order, "integration_points": int(fmodel.ip.shape[0]),
                 "path_elements": list(path_elements), "path_order": path_order,
                 "growth_path_elements": list(growth_elements),
                 "path_dofs": int(pmodel.fes.ndof)},
        "material": {"law": "neo-Hookean", "youngs_modulus": settings.youngs_modulus,
                     "poisson_ratio": None if settings.incompressible else settings.poisson_ratio,
                     "incompressible": bool(settings.incompressible), "shear_modulus": mu,
                     "lame_lambda": None if settings.incompressible else lam,
                     "path_poisson_ratio": None if path_lam is None else path_nu,
                     "augmented_lagrangian_penalty": rho if "mixed" in (path_form, final_form) else None},
        "growth": {"kind": growth.kind, "load": load, "ramp": _ramp_text(load)},
        "thickness": problem.thickness,
        "supports": fmodel.support_info,
        "steps": {"accepted": glog.steps, "tried": glog.tried, "cutbacks": glog.cutbacks,
                  "s": [round(v, 6) for v in glog.s_history], "newton_per_step": glog.its_history,
                  "augmented_lagrangian_updates": glog.outer, "snap_throughs": glog.snaps,
                  "end_shape_error": path_end},
        "thickness_continuation": {"path_thickness_factor": thick, "steps": tlog.steps,
                                   "cutbacks": tlog.cutbacks, "newton": tlog.newton},
        "material_continuation": {"steps": mlog.steps, "cutbacks": mlog.cutbacks, "newton": mlog.newton,
                                  "from_poisson_ratio": settings.initial_poisson_ratio if compressible_start
                                  else None},
        "newton_iterations": {"path": glog.newton, "transfer": xlog.newton, "thickness": tlog.newton,
                              "material": mlog.newton, "final": fres_its,
                              "total": glog.newton + xlog.newton + tlog.newton + mlog.newton + fres_its},
        "final": {**final_info, "converged": bool(fres.converged), "newton_correction": fres.correction,
                  "residual": fres.residual, "tolerance": settings.tolerance, "energy": fres.energy},
        "shape_error": {"rms": err["rms"], "max": err["max"], "rms_abs": err["rms_abs"],
                        "max_abs": err["max_abs"], "bbox_diagonal": err["diagonal"],
                        "points": int(len(base["simulated"])), "rms_nodes": err_nodes["rms"],
                        "max_nodes": err_nodes["max"], "nodes": int(nodes.sum()),
                        "mirror_rms": mirror["rms"], "mirror_max": mirror["max"],
                        "alignment": "best rigid motion (Kabsch) of the simulated base surface onto the target"},
        "energy": measures,
        "self_contact": {**contact, "criterion": "grown distance below the local sample spacing, "
                                                 "target distance above 4 target spacings"},
        "warnings": warnings,
        "wall_time": timings,
        "settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in settings.as_dict().items()},
        "ngsolve": ngs.__version__,
        "_base_shape": tuple(base["shape"]),
    }
    aligned = err["aligned"]
    return SimulationResult(summary=summary, theta1=base["theta1"], theta2=base["theta2"], base_positions=aligned,
                            target_positions=base["target"], distance=err["distance"], rms_error=err["rms"],
                            max_error=err["max"], elastic_energy=measures["elastic_energy"],
                            rotation=err["rotation"], translation=err["translation"], node_mask=nodes,
                            stages=sampled, volume_sample={}, state=(fmodel, xf))
