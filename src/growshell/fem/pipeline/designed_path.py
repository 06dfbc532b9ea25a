"""Growth along a designed history (``path = "designed"`` or ``"blend"``; NGSolve).

Every load step s grows the shell by the design of the member ``x_s`` (the shell's
``step_growth``: :class:`growshell.growth.history.StepGrowth` for a formula case,
:class:`growshell.growth.mesh_history.MeshStepGrowth` for a mesh case), so the equilibrium of
the step is close to the known stress-free shell ``x_s + Z n_s``.  :class:`DesignedPredictor`
moves the state of step s to step s' by the change of that designed shell, turned with the
state (the supports only remove rigid motions, so the grown shell sits turned against the
design), plus the small rigid motion that keeps the support components where they were:
Newton starts next to the solution and needs few iterations (the designed shells of each kind
and the predictor: :mod:`growshell.fem.pipeline.designed_predictor`).  :func:`grow_along_history` is the
phase unit, the same for both kinds; it records, for each converged step, the distortion (zero
for a stress-free state) and the shape error to ``x_s``.
"""

from __future__ import annotations

import logging
import math
import time

from growshell.errors import GrowshellError
from growshell.fem.pipeline.designed_predictor import END_OFFSET, DesignedPredictor, DesignedShapes, MeshDesignedShapes

__all__ = ["DesignedShapes", "MeshDesignedShapes", "DesignedPredictor", "END_OFFSET", "grow_along_history"]

log = logging.getLogger(__name__)


def grow_along_history(run) -> None:
    """The phase ``"designed"``: grow the reference shell along the shell's growth history
    (``run.shell.history_for(path)``; its ``step_growth``, ``predictor`` and ``members``)."""
    from growshell.fem.pipeline.run import build_model, shape_error_of
    from growshell.fem.measurement.sampling import distortion
    from growshell.fem.measurement.report import FAR
    from growshell.fem.solver import grow

    shell = run.shell
    if shell.history_for(run.settings.path) is None:
        raise GrowshellError(f"simulation.path = \"{run.settings.path}\": the problem has no growth history")
    t0 = time.perf_counter()
    disc = run.plan.growth
    run.model = run.start_model = model = build_model(run, disc)
    model.set_history(shell.step_growth(model))
    run.x = x = model.gfu.vec
    model.set_growth(0.0)
    model.set_material(run.lam(disc), None)
    predictor = shell.predictor(model)
    run.timings["setup_path"] = time.perf_counter() - t0
    run.record(0.0, "path")
    glog = run.logs["growth"]

    def on_step(s, _x, newton):
        run.record(s, "path")
        err = shape_error_of(run, model, x, shell.members(s))
        run.history_steps.append({"s": round(float(s), 6), "newton": int(newton), "distortion": distortion(model),
                                  "shape_error_rms": err["rms"], "shape_error_max": err["max"]})
        run.report(s, {"phase": "growth", "step": glog.steps, "newton": newton, "value": s})

    t0 = time.perf_counter()
    grow(model, x, run.plan.control, run.scales, rho=None, glog=glog, phase="growth", on_step=on_step,
         predictor=predictor)
    run.timings["path"] = time.perf_counter() - t0
    steps = run.history_steps
    log.info("designed growth path: s = 1 in %d load steps, %d Newton iterations (%.2f per step), max distortion "
             "%.2e, %.1f s", glog.steps, glog.newton, glog.newton / max(1, glog.steps),
             max((st["distortion"] for st in steps), default=math.nan), run.timings["path"])
    run.path_end = shape_error_of(run, model, x)
    if run.path_end["rms"] > FAR:
        log.warning("%s: the designed growth path ended far from the target (RMS %.2e at s = 1)",
                    run.name, run.path_end["rms"])
