"""The kind of a case as one axis of the one simulation pipeline: :class:`FormulaShell` and
:class:`MeshShell`.

:func:`growshell.fem.pipeline.plan.plan`, the phases (:mod:`growshell.fem.pipeline.phases`) and the
report (:mod:`growshell.fem.measurement.report`) are the same for every case; they ask the shell what
differs between a formula case (a parameter box meshed by hexahedra, the exact reference map)
and a mesh case (prisms extruded from a triangle mesh):

- for the plan (no NGSolve): ``periodic``, :meth:`final_elements`, :meth:`path_elements`,
  :meth:`clamped` (what the supports hold, checked against the loads);
- for the model: :meth:`region` (the discretisation the model takes), :meth:`supports`;
- for the measurement: :meth:`base` (the grown and the target base surface at the same
  samples), :meth:`contact`, :meth:`target_start`, :meth:`target_distortion`,
  :meth:`stage_sample`, :meth:`mesh_record`, :meth:`sample` (the kind's data of a
  :class:`~growshell.fem.problem.Simulation`);
- for a growth history (the phase ``"designed"``, :mod:`growshell.fem.pipeline.designed_path`):
  :meth:`history_for` (the checked history of a path, kept as ``history``), :meth:`step_growth`
  (``G_s`` at the model's points), :meth:`predictor` (each step's designed shell as the Newton
  predictor) and :meth:`members` (``x_s``, for the shape error of each step).

``shell_of(problem_or_design)`` picks the kind.  Nothing here imports NGSolve on import.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from growshell.errors import GrowshellError
from growshell.fem.problem import FormulaSample, GrowthProblem, MeshSample
from growshell.fem.measurement.shape_error import bounding_box_diagonal, mesh_self_contact, self_contact

__all__ = ["FormulaShell", "MeshShell", "SHELLS", "shell_of"]


class FormulaShell:
    """A formula case: the :class:`GrowthProblem` on the parameter box."""

    kind = "formula"

    def __init__(self, problem: GrowthProblem):
        from growshell.geometry.surface import is_closed_in_theta1, position_function

        self.problem = problem
        self.name, self.thickness, self.history = problem.name, problem.thickness, problem.history
        self.thickness_order, self.placement, self.z_bottom = problem.thickness_order, problem.placement, problem.z_bottom
        self.reference_fn = position_function(problem.reference)
        self.target_fn = position_function(problem.target)
        self.periodic = is_closed_in_theta1(problem.reference, problem.domain)
        self.source, self.inputs = None, ()

    # ------------------------------------------------------------------ the plan
    def final_elements(self, settings) -> tuple[int, ...]:
        from growshell.fem.discretisations.box import auto_elements

        p = self.problem
        return tuple(settings.elements or auto_elements(p.target, p.domain, settings.order, self.periodic,
                                                        p.thickness))

    def path_elements(self, settings, elements) -> tuple[int, ...]:
        """The growth path's mesh: ``path_elements``, or ``elements`` coarsened by ``path_coarsening``
        (compressible-start path) where a direction keeps at least 4 elements."""
        if settings.path_elements:
            return tuple(settings.path_elements)
        if settings.path == "compressible-start" and settings.path_coarsening < 1.0:
            return tuple(max(4, int(math.ceil(settings.path_coarsening * n))) if k < 2 and n >= 8 else n
                         for k, n in enumerate(elements))
        return tuple(elements)

    def clamped(self, settings, path: str) -> tuple:
        """The held box faces (:func:`growshell.loads.check_formula_supports`)."""
        from growshell.loads import check_formula_supports

        return check_formula_supports(settings.supports, settings.loads, self.problem.domain, self.periodic)

    def describe_elements(self, elements) -> str:
        return "x".join(map(str, elements))

    def describe_clamped(self, clamped) -> str:
        return ", ".join(clamped)

    def describe_closure(self, periodic: bool) -> str:
        return "theta1 closed (periodic)" if periodic else "theta1 open"

    # ------------------------------------------------------------------ the model
    @cached_property
    def lengths(self) -> tuple[float, float]:
        """The bounding-box diagonals of the target and of the reference (41 x 41 samples)."""
        (a1, b1), (a2, b2) = self.problem.domain
        T1, T2 = np.meshgrid(np.linspace(a1, b1, 41), np.linspace(a2, b2, 41), indexing="ij")
        length = bounding_box_diagonal(self.target_fn(T1, T2).reshape(-1, 3))
        if not (length > 0 and math.isfinite(length)):
            raise GrowshellError("the target surface has no finite extent")
        return length, bounding_box_diagonal(self.reference_fn(T1, T2).reshape(-1, 3))

    @cached_property
    def _fields(self):
        from growshell.fem.model.growth_field import GrowthField
        from growshell.fem.model.reference_map import reference_map

        return reference_map(self.problem.reference), GrowthField.from_problem(self.problem)

    @property
    def growth_kind(self) -> str:
        return self._fields[1].kind

    def region(self, elements):
        from dataclasses import replace

        from growshell.fem.discretisations.box import box_mesh
        from growshell.fem.discretisations.regions import BoxRegion
        from growshell.fem.parallel import distribute

        p = self.problem
        refmap, growth = self._fields
        box = box_mesh(p.domain, p.thickness, elements, periodic=self.periodic, bottom=p.z_bottom)
        box = replace(box, mesh=distribute(box.mesh))   # (one process: the same mesh)
        return BoxRegion(box, refmap, growth, p.target)

    def supports(self, region):
        from growshell.fem.discretisations.box import choose_supports

        return choose_supports(region.box, self.reference_fn, self.target_fn)

    # ------------------------------------------------------------------ measurement
    def base(self, model, x, members=None) -> dict:
        """The grown base surface and the target (or the members ``x_s`` of a history) at the
        base samples (:func:`growshell.fem.measurement.sampling.base_sample`)."""
        from growshell.fem.measurement.sampling import base_sample

        return base_sample(model, x, self.reference_fn, self.target_fn if members is None else members)

    def contact(self, base) -> dict:
        return self_contact(base["simulated"], base["target"], base["shape"])

    def target_start(self, model):
        """The target shell ``x + Z n_t`` as a displacement of the model's space (None: not evaluable)."""
        from growshell.fem.measurement.sampling import target_displacement

        return target_displacement(model, self.problem.target)

    def target_distortion(self, model) -> float:
        from growshell.fem.measurement.sampling import target_distortion

        return target_distortion(model, self.problem.target)

    def stage_sample(self, stage):
        from growshell.fem.measurement.sampling import sample_stage

        return sample_stage(stage.model, stage.vec, stage.s, stage.phase, self.reference_fn,
                            thickness_factor=stage.thickness_factor, lam=stage.lam)

    def mesh_record(self, run) -> dict:
        plan = run.plan
        return {"elements": list(plan.final.elements), "periodic_theta1": bool(plan.periodic),
                "path_elements": list(run.continuation_elements or plan.growth.elements),
                "path_order": plan.growth.order, "growth_path_elements": list(plan.growth.elements),
                "path_dofs": run.start_summary()["dofs"]}

    def sample(self, base, run) -> FormulaSample:
        return FormulaSample(theta1=base["theta1"], theta2=base["theta2"], node_mask=base["node_mask"],
                             base_shape=tuple(base["shape"]))

    # ------------------------------------------------------------------ growth history
    def history_for(self, path: str):
        """The problem's growth history (made for ``path`` with the problem:
        :func:`growshell.fem.pipeline.simulate.problem_of`), or None."""
        return self.history

    def step_growth(self, model):
        """``G_s`` at the model's integration points (:class:`growshell.growth.history.StepGrowth`)."""
        from growshell.growth.history import StepGrowth

        return StepGrowth(self.history, self.problem.reference, *model.ip.T)

    def predictor(self, model):
        """The designed shell ``x_s + Z n_s`` of each step as the Newton predictor."""
        from growshell.fem.pipeline.designed_predictor import DesignedPredictor, DesignedShapes

        return DesignedPredictor(model, DesignedShapes(model, self.history))

    def members(self, s: float):
        """``x_s`` as a function of (theta1, theta2) for :meth:`base`, None at s = 1 (the target)."""
        return None if s >= 1.0 else self.history.family.positions(s)

    # ------------------------------------------------------------------ compensation
    def correction(self, degree: int):
        """The correction basis in (theta1, theta2) (:class:`growshell.growth.correction.CorrectionBasis`)."""
        from growshell.growth.correction import CorrectionBasis

        return CorrectionBasis(self.problem.domain, self.periodic, int(degree), self.thickness)

    def compensator(self, run, basis):
        from growshell.fem.compensation.fit import formula_compensator

        return formula_compensator(run, basis)

    def corrected_design(self, design, basis, coefficients, record):
        from growshell.growth.correction import corrected_design

        return corrected_design(design, basis, coefficients, record)

    def correction_record(self, basis) -> dict:
        return {}

    @staticmethod
    def write_design(design, directory) -> None:
        from growshell.growth.design_files import write_design

        write_design(design, directory)


class MeshShell:
    """A mesh case: a :class:`~growshell.growth.mesh_design.MeshDesign` on extruded prisms."""

    kind = "mesh"
    periodic = False

    def __init__(self, design):
        case = design.case
        self.design, self.problem = design, design
        self.name, self.thickness, self.history = case.name, float(case.thickness), None
        self.thickness_order, self.placement, self.z_bottom = case.thickness_order, case.placement, case.z_bottom
        self.source = case.source
        self.inputs = tuple(p for p in (case.source, *case.input_files()) if p is not None)
        self.held_words: list = []

    # ------------------------------------------------------------------ the plan
    def final_elements(self, settings) -> tuple[int, ...]:
        """``(faces, layers)``: the reference mesh's faces, ``layers`` prisms through 2h."""
        return (int(self.design.reference.n_faces), int(settings.layers))

    def path_elements(self, settings, elements) -> tuple[int, ...]:
        return tuple(elements)       # a triangle mesh is not coarsened

    def describe_elements(self, elements) -> str:
        return f"{elements[0]} faces x {elements[1]} layer(s)"

    def describe_clamped(self, clamped) -> str:
        return f"{len(clamped)} held vertices ({', '.join(self.held_words)})"

    def describe_closure(self, periodic: bool) -> str:
        return "a triangle mesh"

    def clamped(self, settings, path: str) -> tuple:
        """The held reference vertices; a loaded shell must be held, and a pressure face's
        boundary held throughout."""
        from growshell.geometry.triangle_mesh import numbered
        from growshell.loads import free_boundary_vertices, mesh_clamped_vertices

        reference = self.design.reference
        held, self.held_words = mesh_clamped_vertices(settings.supports, reference.faces, reference.n_vertices)
        loads = settings.loads
        if loads.any and held.size == 0:
            raise GrowshellError("simulation.loads: a loaded shell needs [simulation.supports] clamped = [\"boundary\"] "
                                 "(or \"loop K\", or vertex numbers): nothing else would carry the load")
        if loads.pressure:
            free = free_boundary_vertices(held, reference.faces)
            if free.size:
                raise GrowshellError(numbered(
                    f"simulation.loads.pressure: {free.size} boundary vertices of the {loads.pressure_face} face are "
                    f"free (vertex {int(free[0])}, ...): a follower pressure is a potential load only where the "
                    f"face's boundary is clamped or closed"))
        return tuple(int(v) for v in held)

    # ------------------------------------------------------------------ the model
    @cached_property
    def lengths(self) -> tuple[float, float]:
        return float(self.design.target.diagonal), float(self.design.reference.diagonal)

    growth_kind = "mesh"

    def region(self, elements):
        from dataclasses import replace

        from growshell.fem.discretisations.prisms import prism_mesh
        from growshell.fem.discretisations.regions import PrismRegion
        from growshell.fem.parallel import distribute
        from growshell.growth.mesh_correction import correction_of

        d = self.design
        prisms = prism_mesh(d.reference, self.thickness, int(elements[1]), bottom=self.z_bottom)
        prisms = replace(prisms, mesh=distribute(prisms.mesh))   # (one process: the same mesh)
        return PrismRegion(prisms, d.target.vertices, d.target.normals, exact=self.thickness_order == "exact",
                           correction=correction_of(d))

    def supports(self, region):
        from growshell.fem.discretisations.prisms import choose_mesh_supports

        return choose_mesh_supports(self.design.reference.vertices, self.design.target.vertices)

    # ------------------------------------------------------------------ measurement
    def base(self, model, x, members=None) -> dict:
        """The grown surface's vertices (``Z = 0``: the base or the mid-surface) and the target's
        (or the members ``x_s`` at the vertices)."""
        nv = self.design.reference.n_vertices
        simulated = model.region.surface_points(model, x)
        target = self.design.target.vertices if members is None else np.asarray(members, float)
        return {"simulated": simulated, "target": target, "node_mask": np.ones(nv, dtype=bool)}

    def contact(self, base) -> dict:
        return mesh_self_contact(base["simulated"], base["target"], self.design.reference.faces)

    def target_start(self, model):
        return model.region.target_displacement(model)

    def target_distortion(self, model) -> float:
        from growshell.fem.measurement.sampling import distortion

        return distortion(model, model.region.target_displacement(model))

    def stage_sample(self, stage):
        """``(s, grown prism points)`` of a recorded stage, at its thickness factor."""
        region = stage.model.region
        return (stage.s, region.current_points(stage.model, stage.vec, stage.thickness_factor))

    def mesh_record(self, run) -> dict:
        prisms = run.model.region.prisms
        return {"vertices": int(self.design.reference.n_vertices), "faces": int(self.design.reference.n_faces),
                "layers": int(prisms.layers), "prisms": int(prisms.n_faces * prisms.layers)}

    def sample(self, base, run) -> MeshSample:
        R, t = run.final_motion
        grown = run.model.region.current_points(run.model, run.x)
        return MeshSample(design=self.design, grown_points=grown @ R.T + t, faces=self.design.reference.faces)

    # ------------------------------------------------------------------ growth history
    def history_for(self, path: str):
        """The checked growth history of the case for ``path``
        (:func:`growshell.growth.mesh_history.mesh_history_of`: the straight blend or the
        ``[growth_path]`` stages), kept as ``history``; None for the other paths."""
        from growshell.growth.mesh_history import mesh_history_of

        if self.history is None or self.history.kind != path:
            d = self.design
            self.history = mesh_history_of(d.case, path, d.reference, d.target)
        return self.history

    def step_growth(self, model):
        """``G_s`` at the model's integration points: the design of ``x_s`` from the Jacobians of
        both meshes (:meth:`growshell.fem.discretisations.regions.PrismRegion.growth_of_member`)."""
        from functools import partial

        from growshell.growth.mesh_history import MeshStepGrowth

        return MeshStepGrowth(self.history, partial(model.region.growth_of_member, model))

    def predictor(self, model):
        """The designed prisms ``x_s,v + Z n_s,v`` of each step as the Newton predictor."""
        from growshell.fem.pipeline.designed_predictor import DesignedPredictor, MeshDesignedShapes

        return DesignedPredictor(model, MeshDesignedShapes(model, self.history))

    def members(self, s: float):
        """``x_s`` at the vertices for :meth:`base`, None at s = 1 (the target)."""
        return None if s >= 1.0 else self.history.positions(s)

    # ------------------------------------------------------------------ compensation
    @cached_property
    def correction_geometry(self):
        """The correction's coordinates on the reference mesh
        (:class:`growshell.growth.mesh_correction.MeshCorrectionGeometry`)."""
        from growshell.growth.mesh_correction import MeshCorrectionGeometry

        return MeshCorrectionGeometry.of(self.design.reference)

    def correction(self, degree: int):
        return self.correction_geometry.basis(int(degree), self.thickness)

    def compensator(self, run, basis):
        from growshell.fem.compensation.fit import mesh_compensator

        return mesh_compensator(run, self.correction_geometry, basis)

    def corrected_design(self, design, basis, coefficients, record):
        from growshell.growth.mesh_correction import corrected_mesh_design

        return corrected_mesh_design(design, self.correction_geometry, basis, coefficients, record)

    def correction_record(self, basis) -> dict:
        return {"coordinates": self.correction_geometry.source}

    @staticmethod
    def write_design(design, directory) -> None:
        from growshell.growth.mesh_design_files import write_mesh_design

        write_mesh_design(design, directory)


#: The shell of each kind (``Simulation.kind``).
SHELLS = {"formula": FormulaShell, "mesh": MeshShell}


def shell_of(problem_or_design):
    """The shell of a :class:`GrowthProblem` (formula) or of a mesh design (its ``kind == "mesh"``)."""
    if isinstance(problem_or_design, (FormulaShell, MeshShell)):
        return problem_or_design
    if isinstance(problem_or_design, GrowthProblem):
        return FormulaShell(problem_or_design)
    if getattr(problem_or_design, "kind", None) == "mesh":
        return MeshShell(problem_or_design)
    raise TypeError(f"cannot simulate a {type(problem_or_design).__name__}: a GrowthProblem or a mesh design")
