"""Data classes of a growth simulation: the problem and the result (the settings:
:mod:`growshell.settings`).

Nothing here imports NGSolve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import sympy

from growshell.errors import GrowshellError
from growshell.fem.model.reference_map import rename_symbols
from growshell.geometry.placement import DEFAULT_PLACEMENT, PLACEMENTS, z_bottom
from growshell.fem.measurement.shape_error import simulation_verdict
from growshell.settings import DEFAULT_THICKNESS_ORDER

__all__ = ["GrowthProblem", "Simulation", "SimulationResult", "MeshSimulation", "FormulaSample", "MeshSample",
           "ShapeError", "JudgedSimulation"]

@dataclass(frozen=True)
class GrowthProblem:
    """A reference shell, its growth tensor and the target it is meant to grow into.

    Attributes
    ----------
    reference : tuple of 3 sympy.Expr
        The base surface ``s(theta1, theta2)`` of the reference shell (``Eq:ParaEqu``).
    target : tuple of 3 sympy.Expr
        The target base surface ``x(theta1, theta2)``; used for the shape error only.
    domain : ((a1, b1), (a2, b2))
        Omega_r.
    thickness : float
        ``2h``; the shell is ``X = s + Z n``, ``0 <= Z <= 2h`` (``Eq:2``), or ``-h <= Z <= h``
        with ``placement = "middle"``.
    growth_symbolic : sympy.Matrix or None
        3x3 Cartesian growth tensor in THETA1, THETA2 and :data:`growshell.fem.Z`
        (``G = sum G_ij e_i e_j``).  Used when given.
    growth_table : tuple or None
        ``(theta1 (n1,), theta2 (n2,), G0 (n1, n2, 3, 3), G1 (n1, n2, 3, 3))`` with
        ``G = G0 + Z G1``; interpolated by bicubic splines.
    name : str
        Used in messages and figure titles.
    history : growshell.growth.history.GrowthHistory or None
        The growth history of the paths ``"designed"`` and ``"blend"``.
    growth_exact : callable or None
        ``(theta1, theta2, Z) -> (..., 3, 3)``, the growth at every Z (``[design]
        thickness_order = "exact"``); used instead of the others when given.
    thickness_order : str
        ``"first"`` or ``"exact"`` (recorded in ``simulation.json``).
    placement : str
        ``"base"`` (the surfaces are the shell's base) or ``"middle"`` (its mid-surface;
        :mod:`growshell.geometry.placement`).
    growth_thickened : callable or None
        ``(theta1, theta2, Z) -> (..., 3, 3)``, the growth of the shell thickened for the growth
        path (``path_thickness_factor``); default the growth itself.  An exact-in-thickness
        design passes its first-order expansion in Z: the exact growth of a ``c`` times thicker
        shell would be the metric of ``x + c Z n_t``, folded where ``c 2h |kappa_t| >= 1``.
    """

    reference: tuple
    target: tuple
    domain: tuple
    thickness: float
    growth_symbolic: Any = None
    growth_table: tuple | None = None
    name: str = "shell"
    history: Any = None
    growth_exact: Any = None
    thickness_order: str = DEFAULT_THICKNESS_ORDER
    growth_thickened: Any = None
    placement: str = DEFAULT_PLACEMENT

    @property
    def z_bottom(self) -> float:
        """The Z of the bottom face (0 on the base, ``-h`` on the mid-surface)."""
        return z_bottom(self.thickness, self.placement)

    def __post_init__(self):
        if len(self.reference) != 3 or len(self.target) != 3:
            raise GrowshellError("reference and target need three components each")
        # symbols named theta1, theta2, Z (any assumptions) become the growshell ones
        object.__setattr__(self, "reference", tuple(rename_symbols(c) for c in self.reference))
        object.__setattr__(self, "target", tuple(rename_symbols(c) for c in self.target))
        try:
            (a1, b1), (a2, b2) = self.domain
            dom = ((float(a1), float(b1)), (float(a2), float(b2)))
        except (TypeError, ValueError) as exc:
            raise GrowshellError(f"domain must be ((a1, b1), (a2, b2)), got {self.domain!r}") from exc
        if not (dom[0][0] < dom[0][1] and dom[1][0] < dom[1][1]):
            raise GrowshellError(f"domain bounds must satisfy lo < hi, got {dom}")
        object.__setattr__(self, "domain", dom)
        h = float(self.thickness)
        if not (h > 0 and math.isfinite(h)):
            raise GrowshellError(f"thickness must be positive, got {self.thickness!r}")
        object.__setattr__(self, "thickness", h)
        if self.placement not in PLACEMENTS:
            raise GrowshellError(f"placement must be one of {', '.join(map(repr, PLACEMENTS))}, got {self.placement!r}")
        if self.growth_symbolic is None and self.growth_table is None and self.growth_exact is None:
            raise GrowshellError("a growth problem needs growth_symbolic, growth_table or growth_exact")
        if self.growth_symbolic is not None:
            G = sympy.Matrix(self.growth_symbolic)
            if G.shape != (3, 3):
                raise GrowshellError(f"growth_symbolic must be 3x3, got {G.shape}")
            names = {s.name for s in G.free_symbols}
            if not names <= {"theta1", "theta2", "Z"}:
                raise GrowshellError(f"growth_symbolic has unknown symbols {sorted(names - {'theta1', 'theta2', 'Z'})}")
            object.__setattr__(self, "growth_symbolic", sympy.ImmutableMatrix(G.applyfunc(rename_symbols)))
        if self.growth_table is not None:
            t1, t2, G0, G1 = self.growth_table
            t1 = np.asarray(t1, float)
            t2 = np.asarray(t2, float)
            G0 = np.asarray(G0, float)
            G1 = np.asarray(G1, float)
            shape = (t1.size, t2.size, 3, 3)
            if G0.shape != shape or G1.shape != shape:
                raise GrowshellError(f"growth_table tensors must have shape {shape}, got {G0.shape}, {G1.shape}")
            if t1.size < 4 or t2.size < 4 or np.any(np.diff(t1) <= 0) or np.any(np.diff(t2) <= 0):
                raise GrowshellError("growth_table grids need >= 4 strictly increasing values each")
            if not (np.all(np.isfinite(G0)) and np.all(np.isfinite(G1))):
                raise GrowshellError("growth_table has non-finite values")
            object.__setattr__(self, "growth_table", (t1, t2, G0, G1))

    @property
    def is_symbolic(self) -> bool:
        return self.growth_symbolic is not None


@dataclass(frozen=True)
class ShapeError:
    """The distance of the grown base surface from the target after the best rigid motion.

    ``rms``, ``max``: over all base-surface samples, relative to the target's bounding-box
    diagonal ``bbox_diagonal``; ``rms_abs``, ``max_abs`` in length units; ``rms_nodes``,
    ``max_nodes`` over the mesh vertices only; ``mirror_rms``, ``mirror_max`` after the best
    improper motion (a reflection included); ``tolerance``: the largest admissible ``rms``.
    """

    rms: float
    max: float
    rms_abs: float
    max_abs: float
    bbox_diagonal: float
    rms_nodes: float
    max_nodes: float
    mirror_rms: float
    mirror_max: float
    tolerance: float

    @property
    def passed(self) -> bool:
        return bool(self.rms <= self.tolerance)


class JudgedSimulation:
    """The verdict of a simulation from its ``summary`` (``simulation.json``): one definition for
    the formula and the mesh simulations (:class:`Simulation`,
    :class:`Simulation` of either kind)."""

    @property
    def passed(self) -> bool:
        """The verdict: the final solve converged and the RMS shape error is within its tolerance."""
        return bool(self.summary["passed"])

    @property
    def verdict(self) -> str:
        """``"PASSED: ..."`` or ``"FAILED: ..."``: the shape error against its tolerance, in one line."""
        return simulation_verdict(self.summary)


@dataclass(frozen=True)
class FormulaSample:
    """The base samples of a formula case's :class:`Simulation`: ``theta1, theta2 (N,)`` on an
    ``base_shape = (n1, n2)`` grid in C order (all base mesh nodes included), ``node_mask``
    True for the mesh vertices (the CSV rows)."""

    theta1: np.ndarray
    theta2: np.ndarray
    node_mask: np.ndarray
    base_shape: tuple
    kind = "formula"

    def write(self, result, directory) -> None:
        from growshell.fem.outputs.formula import write_outputs

        write_outputs(result, directory)


@dataclass(frozen=True)
class MeshSample:
    """The base samples of a mesh case's :class:`Simulation`: its reference mesh's vertices.

    ``design`` the :class:`~growshell.growth.mesh_design.MeshDesign`; ``grown_points``
    ``((layers + 1) nv, 3)`` every prism vertex grown (the best rigid motion applied);
    ``faces`` the reference mesh's triangles."""

    design: Any
    grown_points: np.ndarray
    faces: np.ndarray
    kind = "mesh"

    def write(self, result, directory) -> None:
        from growshell.fem.outputs.mesh import write_mesh_outputs

        write_mesh_outputs(result, directory)


@dataclass(frozen=True)
class Simulation(JudgedSimulation):
    """What a forward simulation produced, for a formula and a mesh case alike.

    Attributes
    ----------
    summary : dict
        Everything written to ``simulation.json`` (the same top-level keys for both kinds,
        ``docs/schema/simulation.schema.json``): the verdict (``passed``, ``tolerance``,
        ``converged``), warnings, mesh, dofs, material, steps, Newton iterations, timings,
        final solve, shape error, energy, path.
    base_positions : (N, 3) array
        The grown base surface (Z = 0) at the base samples, moved by the best rigid motion
        onto the target (none for a held shell).
    target_positions : (N, 3) array
        The target at the same samples.
    distance : (N,) array
        ``|base_positions - target_positions|``.
    shape_error : ShapeError
    elastic_energy : float
        Elastic energy of the final state.
    rotation, translation : arrays
        The best rigid motion applied to the simulated points, ``R x + t``.
    sample : FormulaSample or MeshSample
        What the base samples are: the kind's own data (``theta1``, ``theta2``, ``node_mask``,
        ``base_shape`` of a formula case; ``design``, ``grown_points``, ``faces`` of a mesh
        case), also readable as attributes of the simulation.
    plan : SimulationPlan or None
        What the run did (:func:`growshell.fem.pipeline.plan.plan`).
    stages : list
        Recorded growth stages, for outputs (formula: dicts of sampled fields; mesh:
        ``(s, grown prism points)``).
    state : (model, vector) or None
        The final solver state, to re-solve it on another mesh
        (:func:`growshell.fem.pipeline.simulate.resolve_on_mesh`).
    """

    summary: dict
    base_positions: np.ndarray
    target_positions: np.ndarray
    distance: np.ndarray
    shape_error: ShapeError
    elastic_energy: float
    rotation: np.ndarray
    translation: np.ndarray
    sample: Any
    plan: Any = field(default=None, repr=False, compare=False)
    stages: list = field(default_factory=list, repr=False)
    state: Any = field(default=None, repr=False, compare=False)

    def __getattr__(self, name):     # the kind's data: sim.theta1, sim.design, ...
        if name != "sample" and "sample" in self.__dict__ and name in type(self.sample).__dataclass_fields__:
            return getattr(self.sample, name)
        raise AttributeError(f"{type(self).__name__} ({self.kind if 'sample' in self.__dict__ else '?'}) has no "
                             f"attribute {name!r}")

    @property
    def kind(self) -> str:
        """``"formula"`` or ``"mesh"``."""
        return self.sample.kind

    @property
    def model(self):
        """The final model (its state in ``model.gfu``)."""
        return None if self.state is None else self.state[0]

    @property
    def rms_error(self) -> float:
        return self.shape_error.rms

    @property
    def max_error(self) -> float:
        return self.shape_error.max

    def grown_at(self, faces, barycentric) -> np.ndarray:
        """A mesh case's grown base surface (best rigid motion applied) at barycentric points of faces."""
        if self.kind != "mesh":
            raise AttributeError("grown_at: a formula simulation is sampled by theta (base_positions)")
        ref, model = self.sample.design.reference, self.model
        w = np.asarray(barycentric, float)
        F = ref.faces[np.asarray(faces)]
        p = np.einsum("ik,ikj->ij", w, ref.vertices[F])
        n = np.einsum("ik,ikj->ij", w, ref.normals[F])
        points = p + 1e-9 * self.sample.design.case.thickness * n   # a hair inside the prism
        u = np.asarray(model.u(model.mesh(points[:, 0], points[:, 1], points[:, 2])), float).reshape(-1, 3)
        return (p + u) @ self.rotation.T + self.translation

    def save(self, directory, *, force: bool = False, protect=()) -> Path:
        """Write every output into ``directory`` (:func:`growshell.fem.outputs.formula.write_outputs`,
        :func:`growshell.fem.outputs.mesh.write_mesh_outputs`), atomically
        (:func:`growshell.io.atomic_output_dir`, command ``"simulate"``): an existing
        non-empty directory is replaced only when it is an earlier ``simulate`` output, or with
        ``force`` (never the cwd, a parent of it, or a directory holding one of the ``protect``
        paths or the case's own input files); under MPI only rank 0 writes.  Returns ``directory``."""
        from growshell.fem.parallel import is_root
        from growshell.io import atomic_output_dir

        directory = Path(directory)
        if not is_root():   # distributed over MPI ranks: rank 0 writes the files
            return directory
        with atomic_output_dir(directory, command="simulate", force=force,
                               protect=[*self.inputs(), *protect]) as tmp:
            self.sample.write(self, tmp)
        return directory

    def inputs(self) -> list:
        """The files the case was read from (never replaced by an output)."""
        if self.kind != "mesh":
            return []
        case = self.sample.design.case
        return [p for p in (case.source, *case.input_files()) if Path(p).exists()]


#: The earlier names of :class:`Simulation`.
SimulationResult = Simulation
MeshSimulation = Simulation
