"""The phases of a simulation, one unit each, run in the order the plan gives (NGSolve).

Every phase takes the shared :class:`Run` (problem, settings, plan, the current model and
state vector, logs, timings, recorded stages) and moves it on:

- ``"growth"``: the reference shell (s = 0) grown to s = 1 on the growth-path model
  (:func:`grow_from_reference`);
- ``"designed"``: the same along a designed growth history, each step's designed shell the
  predictor (:func:`growshell.fem.pipeline.designed_path.grow_along_history`);
- ``"target"``: the target shell ``x + Z n_t`` at s = 1 as the start (:func:`start_at_target`);
- ``"restart"``: an earlier grown state as the start (:func:`start_from_state`);
- ``"transfer"``: the grown state carried over to the final mesh (:func:`transfer_to_final_mesh`);
- ``"thickness"``: the thicker path shell brought back to 2h (:func:`thin_to_real_thickness`);
- ``"final"``: the fully grown state solved to the final tolerance with the requested law
  and order (:func:`final_solve`);
- ``"mount"``: the freely grown shell moved onto the target by the best rigid motion and
  held by its clamps there (:func:`mount_on_supports`);
- ``"load"``: the loads ramped on the grown shell, where they do not follow the growth
  (:func:`ramp_loads`).

This is legitimate because the designed target is stress-free: its shape depends neither on
the isotropic law nor on the path.  (A loaded shell's does depend on the law: there the
continuations change the state the final solve starts from, and the final solve, with the
requested law and the full loads, decides it.)
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import replace
from typing import Callable

from growshell.errors import ConvergenceError, GrowshellError
from growshell.fem.pipeline.designed_path import grow_along_history
from growshell.fem.pipeline.run import Run, build_model, shape_error_of
from growshell.fem.solver import grow, solve_state, thickness_continuation

__all__ = ["Run", "PHASES", "run_phases", "admissible_thickness_factor"]

log = logging.getLogger(__name__)


def admissible_thickness_factor(model, factor: float) -> float:
    """The largest of ``factor, sqrt(factor), 1`` the model admits (1 - kappa c Z > 0)."""
    for c in (factor, math.sqrt(factor), 1.0):
        try:
            model.set_thickness_factor(c)
            return c
        except GrowshellError:
            log.debug("path thickness factor %g not admissible", c)
    return 1.0


def grow_from_reference(run: Run) -> None:
    """The growth path s = 0 -> 1 from the reference shell on the growth-path model."""
    from growshell.fem.measurement.report import FAR

    t0 = time.perf_counter()
    disc = run.plan.growth
    run.model = run.start_model = model = build_model(run, disc)
    run.timings["setup_path"] = time.perf_counter() - t0
    run.x = x = model.gfu.vec
    model.set_growth(0.0)
    rho = run.rho if disc.formulation == "mixed" else None
    model.set_material(run.lam(disc), rho)
    if run.plan.thickness_factor > 1.0:
        run.thickness_factor = admissible_thickness_factor(model, run.plan.thickness_factor)
    run.record(0.0, "path")
    glog = run.logs["growth"]

    def on_step(s, _x, newton):
        run.record(s, "path")
        run.report(s, {"phase": "growth", "step": glog.steps, "newton": newton, "value": s})

    t0 = time.perf_counter()
    grow(model, x, run.plan.control, run.scales, rho=rho, glog=glog, phase="growth", on_step=on_step)
    run.timings["path"] = time.perf_counter() - t0
    log.info("growth path: s = 1 in %d load steps (%d cut-backs), %d Newton iterations, %.1f s", glog.steps,
             glog.cutbacks, glog.newton, run.timings["path"])
    run.path_end = shape_error_of(run, model, x)
    log.info("growth path ends at RMS %.2e, max %.2e from the target", run.path_end["rms"], run.path_end["max"])
    if run.path_end["rms"] > FAR:
        log.warning("%s: the growth path ended far from the target (RMS %.2e on the path mesh at s = 1): "
                    "the shell is on another branch, and the rest of the run refines that state",
                    run.name, run.path_end["rms"])


def start_at_target(run: Run) -> None:
    """No growth path: the final discretisation started at full growth from the designed
    target shell ``x + Z n_t`` interpolated into its displacement space."""
    t0 = time.perf_counter()
    run.model = run.start_model = model = build_model(run, run.plan.growth)
    start_u = run.shell.target_start(model)
    if start_u is None:
        raise GrowshellError("simulation.path = \"from-target\": the target shell x + Z n_t cannot be "
                             "evaluated on the mesh (a pole or a singular point of the target)")
    model.u.vec.data = start_u.vec
    run.x = model.gfu.vec
    run.record(1.0, "target")
    run.timings["setup_path"] = time.perf_counter() - t0
    run.timings["path"] = 0.0


def start_from_state(run: Run) -> None:
    """An earlier grown state (model, vector) as the start: re-solved on the final mesh."""
    if run.restart is None:
        raise GrowshellError("the earlier result carries no solver state")
    run.model, run.x = run.restart
    run.start_model = run.model
    run.timings["setup_path"] = run.timings["path"] = 0.0


def transfer_to_final_mesh(run: Run) -> None:
    """The growth path ran on a coarser mesh: carry its end state over to the final mesh (same
    order, law and thickness factor) and re-solve it there, before the continuations."""
    t0 = time.perf_counter()
    growth, control = run.plan.growth, run.plan.control
    run.report(1.0, {"phase": "transfer", "step": run.logs["growth"].steps})
    path_model = run.model
    run.release_model(path_model)   # its matrices freed before the transfer model is built: its state stays
    model = build_model(run, replace(growth, elements=run.plan.final.elements), formulation="displacement")
    model.set_growth(1.0)
    model.set_thickness_factor(run.thickness_factor)
    model.set_material(run.lam(growth), None)
    model.u.Set(path_model.u)
    run.retire_model(path_model)
    x = model.gfu.vec
    res = solve_state(model, x, control.final_tolerance, 4 * control.max_newton, run.scales.shift_unit,
                      run.scales.length, None, glog=run.logs["transfer"], on_iteration=run.newton_progress("transfer"))
    if not res.converged:
        raise ConvergenceError(f"transfer of the grown state (s = 1) from the {run.shell.describe_elements(growth.elements)} "
                               f"path mesh did not converge ({res.reason}): residual {res.residual:.3e}")
    run.model, run.x = model, x
    run.continuation_elements = tuple(run.plan.final.elements)
    run.timings["transfer"] = time.perf_counter() - t0
    log.info("transfer to the %s mesh: %d Newton iterations, %.1f s", run.shell.describe_elements(run.plan.final.elements),
             res.iterations, run.timings["transfer"])


def thin_to_real_thickness(run: Run) -> None:
    """Thickness continuation at s = 1: the path's factor c -> 1 (the real shell 2h)."""
    if run.thickness_factor <= 1.0:
        return
    t0 = time.perf_counter()
    control = replace(run.plan.control, max_newton=2 * run.plan.control.max_newton)
    tlog = run.logs["thickness"]
    thickness_continuation(run.model, run.x, control, run.scales, glog=tlog, progress=run.progress)
    run.timings["thickness_continuation"] = time.perf_counter() - t0
    log.info("thickness continuation: factor %g -> 1 in %d steps, %d Newton iterations, %.1f s",
             run.thickness_factor, tlog.steps, tlog.newton, run.timings["thickness_continuation"])


def final_solve(run: Run) -> None:
    """The fully grown state with the requested law and order, to the final tolerance."""
    t0 = time.perf_counter()
    plan = run.plan
    steps = run.logs["growth"].steps
    run.report(1.0, {"phase": "final", "done": False, "step": steps})
    if plan.same_discretisation:
        model, x = run.model, run.x
    else:
        earlier = run.model
        run.release_model(earlier)   # its matrices freed before the final model is built: its state stays
        model = build_model(run, plan.final)  # the held dofs keep their transferred values
        run.timings["setup_final"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        model.u.Set(earlier.u)
        x = model.gfu.vec
        run.model = model
        run.retire_model(earlier)
    model.set_growth(1.0)
    rho = run.rho if plan.final_augmented else None
    model.set_material(run.lam(plan.final), rho)
    res = solve_state(model, x, plan.final_tolerance, 4 * run.settings.max_newton, run.scales.shift_unit,
                      run.scales.length, rho, on_iteration=run.newton_progress("final"))
    if not res.converged:
        raise ConvergenceError(f"final solve at s = 1 did not converge ({res.reason}): Newton correction "
                               f"{res.correction:.2e}, residual {res.residual:.3e}")
    run.timings["final"] = time.perf_counter() - t0
    log.info("final solve (%s, order %d, %d dofs): %d Newton iterations, correction %.1e, %.1f s",
             plan.final.formulation, plan.final.order, model.fes.ndofglobal, res.iterations, res.correction,
             run.timings["final"])
    run.model, run.x, run.final = model, x, res
    run.report(1.0, {"phase": "final", "done": True, "step": steps, "newton": res.iterations})
    run.record(1.0, "final")


def _solve_held(run: Run, model, x, what: str):
    """The state at s = 1 solved to the final tolerance with the final law; ``what`` names it
    in the error."""
    rho = run.rho if run.plan.final_augmented else None
    res = solve_state(model, x, run.plan.final_tolerance, 4 * run.settings.max_newton, run.scales.shift_unit,
                      run.scales.length, rho)
    if not res.converged:
        raise ConvergenceError(f"{what} did not converge ({res.reason}): Newton correction {res.correction:.2e}, "
                               f"residual {res.residual:.3e}")
    return res


def mount_on_supports(run: Run) -> None:
    """The freely grown shell (s = 1, final law) moved by the best rigid motion of its base onto
    the target, held by its clamps there, and re-solved (the mismatch is the design's error)."""
    from growshell.fem.measurement.shape_error import shape_error

    t0 = time.perf_counter()
    plan, model, x = run.plan, run.model, run.x
    base = run.shell.base(model, x)
    err = shape_error(base["simulated"], base["target"])
    model.mount(err["rotation"], err["translation"])
    run.final = res = _solve_held(run, model, x, "the grown shell, mounted on its supports,")
    run.timings["mount"] = time.perf_counter() - t0
    log.info("mounted on %s (free-grown shape error RMS %.2e): %d Newton iterations, %.1f s",
             run.shell.describe_clamped(plan.clamped), err["rms"], res.iterations, run.timings["mount"])
    run.record(1.0, "mounted")


def ramp_loads(run: Run) -> None:
    """The loads ramped from 0 to 1 on the fully grown shell (the final model and law, steps to
    the step tolerance), then solved to the final tolerance; a limit point on the way is jumped
    and recorded."""
    from growshell.fem.model.boundary import ramp_load_factor

    t0 = time.perf_counter()
    plan, model, x = run.plan, run.model, run.x
    rho = run.rho if plan.final_augmented else None
    glog = run.logs["load"]

    def on_step(f, _x, newton):
        run.record(1.0, "load")
        run.report(1.0, {"phase": "load", "step": glog.steps, "newton": newton, "value": f})

    ramp_load_factor(model, x, plan.control, run.scales, run.settings, rho, glog, on_step)
    run.final = _solve_held(run, model, x, f"the loaded shell ({model.where()})")
    run.timings["load"] = time.perf_counter() - t0
    log.info("loads ramped in %d steps (%d cut-backs, %d snaps), %d Newton iterations, %.1f s", glog.steps,
             glog.cutbacks, glog.snaps, glog.newton, run.timings["load"])


#: Phase name -> unit (see :data:`growshell.fem.pipeline.plan.PHASE_SEQUENCES`).
PHASES: dict[str, Callable[[Run], None]] = {
    "growth": grow_from_reference,
    "designed": grow_along_history,
    "target": start_at_target,
    "restart": start_from_state,
    "transfer": transfer_to_final_mesh,
    "thickness": thin_to_real_thickness,
    "final": final_solve,
    "mount": mount_on_supports,
    "load": ramp_loads,
}


def run_phases(run: Run) -> Run:
    """Run the plan's phases in order on ``run`` (in place)."""
    for name in run.plan.phases:
        PHASES[name](run)
    return run
