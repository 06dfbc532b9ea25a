"""Post-processing: the shape error, the warnings and the summary of a finished :class:`Run`.

:func:`postprocess` samples the final state, measures it and assembles the summary
(``simulation.json``) from the records of the phases into a
:class:`~growshell.fem.problem.Simulation`.  :func:`final_state_warnings` decides the
warnings from plain numbers (no NGSolve), so it is tested on synthetic inputs.
"""

from __future__ import annotations

import logging
import math
import time

from growshell.fem.problem import ShapeError, Simulation
from growshell.fem.measurement.shape_error import mirror_error, self_contact, shape_error

__all__ = ["postprocess", "final_state_warnings", "ramp_text", "FAR", "thickness_factor_record"]

log = logging.getLogger(__name__)

#: RMS shape error (of the bounding-box diagonal) above which the final state counts as far
#: from the target (another equilibrium); the growth path warns at the same level.
FAR = 0.05

#: What ``thickness_continuation.thickness_factor_used`` of simulation.json is, beside the
#: requested ``settings.path_thickness_factor`` (the case file's key).
THICKNESS_FACTOR_NOTE = ("the factor the growth path's shell was thickened by: settings.path_thickness_factor, "
                         "or its square root or 1 where that thicker shell would fold over (1: none; only the "
                         "compressible-start path thickens)")


def thickness_factor_record(used: float) -> dict:
    """The thickness factor a run used, for simulation.json (formula and mesh cases alike)."""
    return {"thickness_factor_used": float(used), "note": THICKNESS_FACTOR_NOTE}


def ramp_text(load: str) -> str:
    return "G_s = I + s (G - I)" if load == "linear" else "U_s = I + s (U - I), U = sqrt(G^T G)"


def final_state_warnings(distortion: float, target_distortion: float, contact: dict, rms: float,
                         mirror_rms: float, load: str = "linear", loaded: bool = False) -> list[str]:
    """What is wrong with a final state, in words (empty: nothing).

    Parameters
    ----------
    distortion, target_distortion : float
        Mean distortion of the final state and of the designed target shell
        (:func:`growshell.fem.measurement.sampling.distortion`); NaN where undefined.
    contact : dict
        :func:`growshell.fem.measurement.shape_error.self_contact` of the final base surface.
    rms, mirror_rms : float
        Shape error after the best proper and improper motion (of the bbox diagonal).
    loaded : bool
        Loads act: the shell is stressed at equilibrium, and neither its distortion nor a
        mirror image says anything of the branch (the shell is held where its supports are).
    """
    warnings = []
    if contact["pairs"]:
        warnings.append(f"the grown shell passes through itself: parts up to {contact['target_distance']:.3g} "
                        f"apart in the target meet ({100 * contact['fraction']:.1f} % of the base samples; no "
                        f"contact is modelled, so this state is not physical)")
    if loaded:
        if rms > FAR:
            warnings.append(f"the loaded shell settles far from the target (RMS error {rms:.2e} of its bounding-box "
                            f"diagonal): the stress-free design does not account for the loads; growshell "
                            f"compensate corrects the growth for them")
        return warnings
    if math.isfinite(distortion) and math.isfinite(target_distortion) and distortion > 10 * target_distortion + 1e-9:
        warnings.insert(0, f"the grown shell settled on an equilibrium other than the designed target: its mean "
                           f"distortion {distortion:.2e} exceeds that of the target shell ({target_distortion:.2e}) "
                           f"- the growth path ({ramp_text(load)}) led to another branch")
    if rms > 1e-3 and mirror_rms < 0.1 * rms:
        warnings.append(f"the grown shell is the mirror image of the target (RMS error {mirror_rms:.2e} after a "
                        f"reflection, {rms:.2e} without): it has the target's metric but the opposite "
                        f"handedness, which only the through-thickness (bending) part of the growth tells apart")
    elif rms > FAR:
        warnings.append(f"the grown shell is far from the target (RMS error {rms:.2e} of its bounding-box "
                        f"diagonal): it settled on another equilibrium; path = \"from-target\" checks whether "
                        f"the designed target is one")
    return warnings


def _path_description(run) -> dict:
    plan, growth, final = run.plan, run.plan.growth, run.plan.final
    start = {"from-target": "the target shell x + Z n_t at s = 1", "resolve": "an earlier grown state at s = 1"}
    return {
        "path": run.settings.path,
        "phases": list(plan.phases),
        "start": start.get(plan.path, "the reference shell at s = 0"),
        "growth_path": {"formulation": growth.formulation, "material": growth.describe(),
                        "elements": list(growth.elements), "order": growth.order,
                        "dofs": run.start_summary()["dofs"],
                        "continuations_on": list(run.continuation_elements or growth.elements)},
        "final_solve": {"formulation": final.formulation, "material": final.describe(),
                        "elements": list(final.elements), "order": final.order, "dofs": int(run.model.fes.ndofglobal)},
    }


def _material(run) -> dict:
    st, plan = run.settings, run.plan
    mu, lam = st.lame()
    mixed = "mixed" in (plan.growth.formulation, plan.final.formulation)
    return {"law": "neo-Hookean", "youngs_modulus": st.youngs_modulus,
            "poisson_ratio": None if st.incompressible else st.poisson_ratio,
            "incompressible": bool(st.incompressible), "shear_modulus": mu,
            "lame_lambda": None if st.incompressible else lam,
            "path_poisson_ratio": plan.growth.poisson_ratio,
            "augmented_lagrangian_penalty": run.rho if mixed else None}


def _steps(run) -> dict:
    glog, tlog = run.logs["growth"], run.logs["thickness"]
    return {
        "steps": {"accepted": glog.steps, "tried": glog.tried, "cutbacks": glog.cutbacks,
                  "s": [round(v, 6) for v in glog.s_history], "newton_per_step": glog.its_history,
                  "augmented_lagrangian_updates": glog.outer, "snap_throughs": glog.snaps,
                  "end_shape_error": run.path_end},
        "thickness_continuation": {**thickness_factor_record(run.thickness_factor), "steps": tlog.steps,
                                   "cutbacks": tlog.cutbacks, "newton": tlog.newton},
        "newton_iterations": {"path": glog.newton, "transfer": run.logs["transfer"].newton,
                              "thickness": tlog.newton, "load": run.logs["load"].newton,
                              "final": run.final.iterations,
                              "total": glog.newton + run.logs["transfer"].newton + tlog.newton
                              + run.logs["load"].newton + run.final.iterations},
    }


def _history(run) -> dict | None:
    """The growth history of a designed path and its record per converged step."""
    history = run.shell.history
    if history is None or run.plan.path != "designed":
        return None
    steps = run.history_steps
    worst = max(steps, key=lambda st: st["distortion"] if math.isfinite(st["distortion"]) else -1, default=None)
    return {**history.as_dict(), "steps": steps,
            "max_distortion": None if worst is None else worst["distortion"],
            "max_distortion_at_s": None if worst is None else worst["s"],
            "max_shape_error_rms": max((st["shape_error_rms"] for st in steps), default=None),
            "newton_per_step_mean": (sum(st["newton"] for st in steps) / len(steps)) if steps else None,
            "definitions": {"distortion": "mean (I1(A) - 3 - 2 ln J(A)) / 2 over the grown volume, A the elastic "
                                          "deformation of the converged step (0: stress-free)",
                            "shape_error_rms": "RMS distance of the step's base surface to x_s after the best rigid "
                                               "motion, of the target's bounding-box diagonal"}}


_AFTER = {"from-target": " (the target start has no growth path)",
          "compressible-start": " (this path grows a thicker, compressible stand-in of the shell: the loads act on "
                                "the real shell, with the requested law)"}


def _loads(run) -> dict | None:
    """What loaded the shell, in SI units, how the loads were ramped and where a step snapped."""
    from growshell.fem.model.boundary import loads_record

    plan = run.plan
    if not plan.loads.any:
        return None
    return loads_record(plan.loads, not plan.loads_follow_growth, run.logs, _AFTER.get(plan.path, ""))


def _final(run) -> dict:
    res = run.final
    out = {"newton_iterations": res.iterations, "chord_steps": res.chord_steps, "converged": bool(res.converged),
           "newton_correction": res.correction, "correction_tolerance": run.plan.final_tolerance,
           "gradient_norm": res.residual, "energy": res.energy,
           "definitions": {
               "newton_iterations": "Hessian assemblies (each with its factorisation)",
               "chord_steps": "converged steps with the factor held from the outer iteration before (augmented "
                              "Lagrangian: the multiplier update leaves the Hessian as it was)",
               "newton_correction": "RMS of the last pure Newton correction over the shell, relative to the "
                                    "target's bounding-box diagonal; converged when below correction_tolerance",
               "gradient_norm": "Euclidean norm of the energy gradient on the free dofs at the final state "
                                "(reported, not tested)"}}
    if run.plan.same_discretisation:
        out["note"] = "path discretisation is the final one"
    return out


def _shape(err, err_nodes, mirror, tolerance) -> ShapeError:
    return ShapeError(rms=err["rms"], max=err["max"], rms_abs=err["rms_abs"], max_abs=err["max_abs"],
                      bbox_diagonal=err["diagonal"], rms_nodes=err_nodes["rms"], max_nodes=err_nodes["max"],
                      mirror_rms=mirror["rms"], mirror_max=mirror["max"], tolerance=tolerance)


def _measure(run) -> dict:
    """The final state's base samples, shape errors (proper and mirrored), energy measures,
    distortions, self-contact and warnings (no summary yet)."""
    from growshell.fem.measurement.sampling import distortion, final_measures

    shell, model, xf = run.shell, run.model, run.x
    base = shell.base(model, xf)
    measures = final_measures(model, xf)  # (leaves xf in model.gfu)
    measures["distortion"] = distortion(model)
    measures["target_distortion"] = shell.target_distortion(model)
    model.gfu.vec.data = xf
    contact = shell.contact(base)
    align = not run.plan.clamped
    err = shape_error(base["simulated"], base["target"], align=align)
    mirror = mirror_error(base["simulated"], base["target"])
    warnings = final_state_warnings(measures["distortion"], measures["target_distortion"], contact, err["rms"],
                                    mirror["rms"], run.plan.load, loaded=run.plan.loads.any)
    for text in warnings:
        log.warning("%s: %s", run.name, text)
    nodes = base["node_mask"]
    shape = _shape(err, shape_error(base["simulated"][nodes], base["target"][nodes], align=align), mirror,
                   run.settings.shape_tolerance)
    return {"base": base, "measures": measures, "contact": contact, "align": align, "err": err, "shape": shape,
            "warnings": warnings}


def _mesh_record(run) -> dict:
    """``simulation.json``'s ``mesh``: the final model's order and dofs, and the kind's mesh."""
    model = run.model
    from growshell.fem import parallel

    return {"kind": run.shell.kind, "order": run.plan.final.order, "dofs": int(model.fes.ndofglobal),
            "free_coupling_dofs": model.free_coupling_dofs(), "pressure_order": model.pressure_order,
            "integration_points": int(parallel.total(model.ip.shape[0])), **run.shell.mesh_record(run)}


def _supports(run) -> dict:
    info = dict(run.model.support_info)
    words = getattr(run.shell, "held_words", None)
    if run.plan.clamped and words:
        info["described"] = list(words)
    return info


def _cost(run) -> dict:
    """``simulation.json``'s ``cost``: the estimate made before the run
    (:func:`growshell.fem.pipeline.simulate.checked_cost`; made here when not given, without a
    limit), and the measured peak resident memory of the process."""
    from growshell.fem.pipeline.cost import estimate, measured_peak_mib

    cost = run.cost
    if cost is None:
        made = estimate(run.shell, run.plan, run.settings)
        cost = {"estimate": made.as_dict(), "limit_MiB": None, "limit_source": "none", "order": dict(made.order_choice)}
    return {**cost, "measured_peak_MiB": round(measured_peak_mib(), 1),
            "measured": "the peak resident memory of the process so far (ru_maxrss): earlier work in the same "
                        "process included"}


def _solver(run) -> dict:
    """``simulation.json``'s ``solver``: the linear solver's kind, why, and per model its Krylov
    iterations (total and per Newton step) and linear-solve time."""
    from growshell.fem.pipeline.cost import solver_of

    choice = dict((run.cost or {}).get("solver") or {})
    models = {}
    if hasattr(run.model, "linear_solver"):
        models["final"] = run.model.linear_solver.record()
    if run.start_model is not run.model:   # a start model kept to the end: final
        start = run.start_summary().get("solver")
        if start is not None:
            models["start"] = start
    return {"kind": solver_of(run.cost, run.settings), "reason": choice.get("reason", "not estimated: the requested one"),
            "models": models}


def _parallel(run) -> dict:
    """``simulation.json``'s ``parallel``: the MPI ranks of the run (1: one process), how the mesh
    was held and the NGSolve threads of each rank."""
    from growshell.fem import parallel
    from growshell.fem.pipeline.cost import measured_peak_mib

    ranks = parallel.ranks()
    return {"ranks": ranks, "mesh": "distributed by netgen (METIS partition; rank 0, the master, holds no elements)"
            if ranks > 1 else "one process", "threads_per_rank": 1 if ranks > 1 else int(run.settings.threads),
            "measured_peak_MiB_per_rank": [round(float(v), 1) for v in parallel.gathered(measured_peak_mib())]}


def postprocess(run) -> Simulation:
    """Sample and measure the final state of ``run`` and assemble the :class:`Simulation`
    (formula and mesh cases alike; the shell says what its samples are).  ``run.cost``: the
    estimate recorded before the run (:func:`growshell.fem.pipeline.simulate.checked_cost`)."""
    import ngsolve as ngs

    from growshell import __version__

    t0 = time.perf_counter()
    model = run.model
    x_final = run.x.CreateVector(copy=True)
    m = _measure(run)
    base, err, shape, nodes = m["base"], m["err"], m["shape"], m["base"]["node_mask"]
    run.final_motion = (err["rotation"], err["translation"])
    sampled = [st.settle(run.shell) for st in run.stages]
    model.gfu.vec.data = x_final
    run.timings["postprocess"] = time.perf_counter() - t0
    converged = bool(run.final.converged)
    shape_dict = {k: v for k, v in vars(shape).items() if k != "tolerance"}
    history = _history(run)
    summary = {
        "name": run.name,
        "kind": run.shell.kind,
        "growshell_version": __version__,
        "source": None if run.shell.source is None else str(run.shell.source),
        "passed": bool(converged and shape.passed),
        "tolerance": shape.tolerance,
        "converged": converged,
        "verdict": "passed when the final solve converged and shape_error.rms <= tolerance",
        "path_used": run.plan.path if run.plan.path == "resolve" else run.settings.path,
        "path": _path_description(run),
        "mesh": _mesh_record(run),
        "material": _material(run),
        "growth": {"kind": run.shell.growth_kind, "load": run.plan.load, "thickness_order": run.shell.thickness_order,
                   "ramp": "the design of each x_s of the growth history" if history else ramp_text(run.plan.load)},
        "thickness": run.shell.thickness,
        "placement": run.shell.placement,
        "z_interval": [run.shell.z_bottom, run.shell.z_bottom + run.shell.thickness],
        "supports": _supports(run),
        "loads": _loads(run),
        **_steps(run),
        "growth_history": history,
        "final": _final(run),
        "shape_error": {**shape_dict, "points": int(len(base["simulated"])), "nodes": int(nodes.sum()),
                        "alignment": "best rigid motion (Kabsch) of the simulated base surface onto the target"
                        if m["align"] else "none: the shell is held by its supports in the target's placement"},
        "energy": m["measures"],
        "self_contact": {**m["contact"], "criterion": "grown distance below the local sample spacing, "
                                                      "target distance above 4 target spacings"},
        "warnings": m["warnings"],
        "wall_time": run.timings,
        "cost": _cost(run),
        "solver": _solver(run),
        "settings": {**run.settings.as_dict(), "order": run.plan.final.order},   # the order that ran (cost.order: why)
        "settings_given": sorted(run.settings.given),
        "ngsolve": ngs.__version__,
        "parallel": _parallel(run),
    }
    return Simulation(summary=summary, base_positions=err["aligned"], target_positions=base["target"],
                      distance=err["distance"], shape_error=shape, elastic_energy=m["measures"]["elastic_energy"],
                      rotation=err["rotation"], translation=err["translation"], sample=run.shell.sample(base, run),
                      plan=run.plan, stages=sampled, state=(model, model.gfu.vec))
