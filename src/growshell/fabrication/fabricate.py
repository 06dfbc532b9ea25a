"""A design taken to a layered program, its print paths and its verification: :func:`fabricate_design`,
:class:`Fabrication`.

1. the settings (``[fabrication]``, :func:`growshell.fabrication.settings.fabrication_settings`);
2. the projected program (:func:`growshell.fabrication.program.project_design`);
3. per layer the print paths along its direction field (:mod:`growshell.fabrication.paths`);
4. optionally the FE simulation of the program (:mod:`growshell.fabrication.verify`) and of the
   ideal design, and their shape errors;
5. with ``optimise`` (the default) the projected program improved by the FE equilibrium of the
   layered shell within the bounds (:mod:`growshell.fabrication.optimise`): the optimised program
   is the one written (``layers.csv``, ``verification/``).

The verdict: the (optimised) program's simulated shape error (RMS, of the target's bounding-box
diagonal) within the case's ``[simulation] shape_tolerance``.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from growshell.fabrication.paths import face_directions, grid_faces, trace_paths
from growshell.fabrication.program import LayerProgram, project_design
from growshell.fabrication.settings import FabricationSettings, settings_of_case

__all__ = ["Fabrication", "fabricate_design", "path_surface"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Fabrication:
    """A layered program of a design, its print paths and (optionally) its verification.

    Attributes
    ----------
    case, design
        The case and its (stress-free) design.
    settings : FabricationSettings
    program : LayerProgram
        The program made: the optimised one where the optimisation ran, else the projected one.
    projected : LayerProgram or None
        The projected program (None: ``program`` itself).
    paths : list of list of (N, 3) arrays
        Per layer the print paths.
    surface : dict
        The reference triangle mesh the paths lie on: ``vertices``, ``faces`` (and the formula
        grid's ``tangents``).
    verification, ideal : Simulation or None
        The simulation of ``program`` and of the ideal design (None when not run).
    projected_verification : Simulation or None
        The simulation of the projected program (``verification`` where nothing was optimised).
    summary : dict
        ``fabrication.json``.
    """

    case: Any
    design: Any
    settings: FabricationSettings
    program: LayerProgram
    paths: list
    surface: dict
    verification: Any = None
    ideal: Any = None
    summary: dict = field(default_factory=dict)
    projected: LayerProgram | None = None
    projected_verification: Any = None

    @property
    def tolerance(self) -> float:
        return float(self.summary["tolerance"])

    @property
    def shape_error(self) -> float | None:
        """The program's simulated RMS shape error (None when not verified)."""
        return None if self.verification is None else float(self.verification.shape_error.rms)

    @property
    def passed(self) -> bool:
        """Verified, converged, and the program's shape error within the case's tolerance."""
        sim = self.verification
        return bool(sim is not None and sim.summary.get("converged", True) and sim.shape_error.rms <= self.tolerance)

    @property
    def verdict(self) -> str:
        errors = self.summary["shape_error"]
        if self.verification is None:
            return "NOT VERIFIED: the program was not simulated"
        rms = self.shape_error
        ideal, optimised = errors.get("ideal"), errors.get("optimised")
        text = (f"{'PASSED' if self.passed else 'FAILED'}: program shape error RMS {rms:.2e} "
                f"{'<=' if rms <= self.tolerance else '>'} tolerance {self.tolerance:.0e}")
        notes = ([f"optimised in {self.summary['iterations']} iterations from {errors['program']['rms']:.2e}"]
                 if optimised is not None else [])
        if ideal is not None:
            notes.append(f"ideal design {ideal['rms']:.2e}")
        if notes:
            text += f" ({'; '.join(notes)})"
        bound = max((b["any"] for b in self.program.binding), default=0.0)
        return text + f"; bounds bind on {100 * bound:.0f}% of the points of the worst layer"

    def save(self, directory: str | os.PathLike, *, force: bool = False, protect=()) -> Path:
        """Write every file (:func:`growshell.fabrication.files.write_fabrication`) into
        ``directory``, all or none (:func:`growshell.io.atomic_output_dir`, command
        ``"fabricate"``; never a directory holding the case's files or ``protect``)."""
        from growshell.fabrication.files import write_fabrication
        from growshell.io import atomic_output_dir

        inputs = [p for p in (self.case.source, *getattr(self.case, "input_files", lambda: [])())
                  if p is not None and Path(p).exists()]
        directory = Path(directory)
        with atomic_output_dir(directory, command="fabricate", force=force, protect=[*inputs, *protect]) as tmp:
            write_fabrication(self, tmp)
        return directory


def path_surface(design) -> dict:
    """The reference triangle mesh the paths lie on: a mesh case's reference mesh, or the
    formula grid mapped to 3D (two triangles per cell)."""
    if design.kind == "mesh":
        ref = design.reference
        return {"vertices": np.asarray(ref.vertices, float), "faces": np.asarray(ref.faces)}
    T1, T2 = np.meshgrid(np.asarray(design.theta1, float), np.asarray(design.theta2, float), indexing="ij")
    sample = design.reference.evaluate(T1.ravel(), T2.ravel())
    return {"vertices": np.asarray(sample.r, float), "faces": grid_faces(*T1.shape),
            "tangents": (np.asarray(sample.g1, float), np.asarray(sample.g2, float))}


def layer_paths(program: LayerProgram, surface: dict, spacing: float) -> list:
    """Per layer the print paths (:func:`growshell.fabrication.paths.trace_paths`)."""
    V, F = surface["vertices"], surface["faces"]
    out = []
    for k in range(program.layers):
        d = program.direction[k]
        per_face = d if program.kind == "mesh" else face_directions(V, F, d)
        out.append(trace_paths(V, F, per_face, spacing))
    return out


def _error_record(sim) -> dict | None:
    if sim is None:
        return None
    e = sim.shape_error
    return {"rms": float(e.rms), "max": float(e.max), "rms_abs": float(e.rms_abs),
            "converged": bool(sim.summary.get("converged", True)),
            "time_s": float(sim.summary.get("wall_time", {}).get("total", float("nan")))}


def _ranges(program: LayerProgram, k: int) -> dict:
    return {"stretch_along": [float(program.stretch_along[k].min()), float(program.stretch_along[k].max())],
            "stretch_across": [float(program.stretch_across[k].min()), float(program.stretch_across[k].max())]}


def layer_records(program: LayerProgram, paths: list, projected: LayerProgram | None = None) -> list[dict]:
    """``fabrication.json``'s ``"layers"``: per layer of the program made its bounds in Z, stretch
    ranges, ``binding`` and paths; where it was optimised, ``"projected"``: the projected program's
    ranges and binding."""
    out = []
    for k in range(program.layers):
        record = {"layer": k + 1, "z_bottom": float(program.z_bottom[k]), "z_top": float(program.z_top[k]),
                  **_ranges(program, k), "binding": program.binding[k], "paths": len(paths[k]),
                  "path_length": float(sum(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)) for p in paths[k]))}
        if projected is not None and projected is not program:
            record["projected"] = {**_ranges(projected, k), "binding": projected.binding[k]}
        out.append(record)
    return out


def fabricate_design(design, settings: FabricationSettings | None = None, *, simulation=None, verify: bool = True,
                     ideal: bool = True, progress=None) -> Fabrication:
    """The :class:`Fabrication` of ``design`` (module docstring).

    Parameters
    ----------
    design : Design or MeshDesign
    settings : FabricationSettings, optional
        Default: the case's ``[fabrication]`` table (``optimise``, ``max_iterations``, ``degree``:
        the improvement of the projected program, when verified).
    simulation : SimulationSettings, optional
        The verification's settings (default: the case's ``[simulation]``).
    verify, ideal : bool
        Simulate the program; also simulate the ideal design (for the comparison).
    progress : callable, optional
        ``progress(s, info)`` of the simulations.
    """
    from growshell.settings import settings_from_case

    case = design.case
    settings = settings or settings_of_case(case)
    timings: dict = {}
    t0 = time.perf_counter()
    projected = program = project_design(design, settings)
    timings["projection"] = time.perf_counter() - t0
    surface = path_surface(design)
    V = surface["vertices"]
    spacing = settings.spacing_for(float(np.linalg.norm(V.max(axis=0) - V.min(axis=0))))
    t0 = time.perf_counter()
    paths = layer_paths(program, surface, spacing)
    timings["paths"] = time.perf_counter() - t0
    log.info("%s: %d-layer %s program, %s print paths", case.name, program.layers, program.growth,
             "+".join(str(len(p)) for p in paths))
    verification = ideal_sim = projected_sim = None
    optimisation = {"done": False, "reason": "not verified: the program was not simulated", "iterations": 0}
    chosen = settings_from_case(case.simulation if simulation is None else simulation)
    tolerance = float(chosen.shape_tolerance)
    if verify:
        from growshell.fabrication.optimise import optimise_program
        from growshell.fem.pipeline.simulate import problem_of, simulate_growth

        if ideal:
            t0 = time.perf_counter()
            log.info("%s: simulating the ideal design", case.name)
            ideal_sim = simulate_growth(problem_of(design, chosen), chosen, progress=progress)
            timings["ideal_simulation"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        log.info("%s: simulating the %d-layer program", case.name, program.layers)
        result = optimise_program(design, program, settings, chosen, optimise=settings.optimise, progress=progress)
        timings["program_simulation"] = float(result.projected_simulation.summary["wall_time"]["total"])
        timings["optimisation"] = time.perf_counter() - t0 - timings["program_simulation"]
        program, verification, projected_sim = result.program, result.simulation, result.projected_simulation
        optimisation = result.record
        tolerance = float(verification.shape_error.tolerance)
    optimised = _error_record(verification) if optimisation["done"] else None
    summary = {
        "case": case.name, "kind": design.kind,
        "settings": settings.as_dict(), "spacing": spacing,
        "bounds": {"stretch_along": list(settings.stretch_along), "stretch_across": list(settings.stretch_across)},
        "layers": layer_records(program, paths, projected),
        "tolerance": tolerance,
        "shape_error": {"ideal": _error_record(ideal_sim), "program": _error_record(projected_sim),
                        "optimised": optimised},
        "optimisation": optimisation,
        "iterations": int(optimisation.get("iterations", 0)),
        "normal_stretch": 1.0,
        "timings": timings,
    }
    result = Fabrication(case=case, design=design, settings=settings, program=program, paths=paths, surface=surface,
                         verification=verification, ideal=ideal_sim, summary=summary, projected=projected,
                         projected_verification=projected_sim)
    summary["passed"] = result.passed
    return result
