"""``compensate``: the loaded simulation of a design, its growth corrected until the held,
loaded shell takes the target shape (:mod:`growshell.fem.compensation.fit`), and the outputs.

:func:`compensate_growth` runs the simulation's phases (the uncorrected equilibrium), fits the
correction on the final model, and re-measures; :class:`Compensation` holds both simulations,
the corrected design and the history, and writes them (:meth:`Compensation.save`): the
corrected design's files as ``design`` writes them, the simulation's as ``simulate`` does,
and ``compensation.json`` / ``compensation.png``.  Formula and mesh cases take the same route:
the shell (:mod:`growshell.fem.discretisations.shells`) gives the correction basis, the compensator and the
corrected design of its kind.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from growshell.growth.correction import CorrectionBasis

__all__ = ["Compensation", "compensate_growth", "compensation_record", "compensation_summary"]

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class Compensation:
    """The result of :func:`compensate_growth`.

    Attributes
    ----------
    uncorrected, corrected : growshell.fem.problem.Simulation
        The held, loaded shell grown by the stress-free design and by the corrected one.
    design : growshell.growth.result.Design or MeshDesign
        The corrected design (``checks["compensation"]``: not stress-free, how far from it).
    basis : CorrectionBasis
    coefficients : ndarray
    summary : dict
        ``compensation.json``: the history (iteration, shape error, gradient norm, time), the
        errors before and after, the stopping reason, whether the tolerance was reached.
    """

    uncorrected: Any
    corrected: Any
    design: Any
    basis: CorrectionBasis
    coefficients: np.ndarray
    summary: dict = field(repr=False)

    @property
    def reached(self) -> bool:
        return bool(self.summary["reached"])

    def save(self, directory, *, force: bool = False, protect=()) -> Path:
        """Write every output into ``directory`` atomically (command ``"compensate"``): a mesh
        case's as ``design`` and ``simulate`` write them for mesh cases."""
        from growshell.io import atomic_output_dir, write_json
        from growshell.plot.compensation import plot_compensation

        from growshell.fem.discretisations.shells import SHELLS

        directory = Path(directory)
        protect = [*protect, *self.corrected.inputs()]
        with atomic_output_dir(directory, command="compensate", force=force, protect=protect) as tmp:
            SHELLS[self.corrected.kind].write_design(self.design, tmp)
            self.corrected.sample.write(self.corrected, tmp)
            write_json(tmp / "compensation.json", self.summary)
            plot_compensation(tmp / "compensation.png", self.summary, title=self.summary["name"])
        return directory


#: The stress measures of ``compensation.json`` (:func:`growshell.fem.measurement.sampling.final_measures`).
STRESS_KEYS = ("von_mises_over_mu_max", "von_mises_over_mu_rms", "strain_max", "elastic_energy")


def compensation_summary(name: str, fit, basis, before, after, stress: dict, timings) -> dict:
    """``compensation.json`` of a fit: ``before`` and ``after`` the uncorrected and corrected
    simulations, ``stress`` the final state's measures."""
    return {
        "name": name,
        "reached": bool(fit.reached),
        "reason": fit.reason,
        "tolerance": fit.tolerance,
        "shape_error": {"uncorrected": {"rms": before.shape_error.rms, "max": before.shape_error.max},
                        "corrected": {"rms": after.shape_error.rms, "max": after.shape_error.max},
                        "improvement": before.shape_error.rms / after.shape_error.rms
                        if after.shape_error.rms > 0 else None,
                        "definition": "RMS / max distance of the grown base surface from the target, no rigid "
                                      "motion where the shell is held, of the target's bounding-box diagonal"},
        "history": [step.as_dict() for step in fit.history],
        "correction": {"form": "G' = G (I + A(theta) + Z B(theta)), A and B tangential and symmetric in the "
                               "reference frame (a1, a2, n)",
                       "basis": "Fourier x Chebyshev" if basis.periodic else "Chebyshev x Chebyshev",
                       "degree": basis.degree, "coefficients": int(basis.size),
                       "values": [float(c) for c in fit.coefficients]},
        "method": "Levenberg-Marquardt on the base-surface residual; sensitivities of the equilibrium "
                  "K du/dc = -dg/dc with the factorised tangent, dg/dc by forward differences of the assembled "
                  "gradient; each step warm-started at the previous equilibrium plus the linearised response",
        "stress_free": False,
        "stress": {k: stress.get(k) for k in STRESS_KEYS},
        "supports": after.summary["supports"],
        "loads": after.summary["loads"],
        "wall_time": timings,
    }


def compensation_record(summary: dict, after) -> dict:
    """The corrected design's ``checks.compensation`` record from ``compensation.json``; the
    corrected simulation's ``simulation.json`` gets its ``compensation`` entry."""
    after.summary["compensation"] = {k: summary[k] for k in ("reached", "reason", "shape_error", "stress_free")}
    return {k: summary[k] for k in ("reached", "reason", "tolerance", "correction", "shape_error")}


def compensate_growth(problem, settings, design, *, degree: int = 3, tolerance: float | None = None,
                      max_iterations: int = 8, progress=None) -> Compensation:
    """Correct the growth of ``design`` so that the shell, held and loaded as ``settings``
    say, takes the target shape at equilibrium (see :mod:`growshell.fem.compensation.fit`);
    ``tolerance`` (RMS shape error, of the bbox diagonal) defaults to the verdict's
    ``settings.shape_tolerance``.  ``problem``: the formula case's :class:`GrowthProblem` or
    the mesh design itself (the same plan, phases and report as :func:`simulate_growth`).

    Raises
    ------
    ConvergenceError
        The uncorrected simulation or a corrected equilibrium does not converge.
    """
    from growshell.fem.pipeline.simulate import phases_run
    from growshell.fem.compensation.fit import fit_correction
    from growshell.fem.measurement.report import postprocess
    from growshell.fem.discretisations.shells import shell_of
    from growshell.fem.pipeline.plan import plan

    shell = shell_of(problem)
    the_plan = plan(shell, settings)
    timings = {}
    t0 = time.perf_counter()
    with phases_run(shell, settings, the_plan, progress, "compensation") as run:
        before = postprocess(run)
        timings["uncorrected"] = time.perf_counter() - t0
        log.info("%s: uncorrected shape error RMS %.3e (max %.3e)", shell.name, before.shape_error.rms,
                 before.shape_error.max)
        t1 = time.perf_counter()
        basis = shell.correction(degree)
        tolerance = settings.shape_tolerance if tolerance is None else float(tolerance)
        fit = fit_correction(shell.compensator(run, basis), tolerance=tolerance, max_iterations=max_iterations,
                             progress=progress)
        run.final = fit.final
        timings["correction"] = time.perf_counter() - t1
        run.record(1.0, "compensated")
        after = postprocess(run)
    timings["total"] = time.perf_counter() - t0
    summary = compensation_summary(shell.name, fit, basis, before, after, after.summary["energy"], timings)
    summary["correction"].update(shell.correction_record(basis))
    after.summary["growth"]["kind"] = f"compensated ({after.summary['growth']['kind']} design corrected)"
    record = compensation_record(summary, after)
    return Compensation(uncorrected=before, corrected=after,
                        design=shell.corrected_design(design, basis, fit.coefficients, record),
                        basis=basis, coefficients=fit.coefficients, summary=summary)
