"""What a simulation will cost, known before any finite element exists (no NGSolve here).

:func:`estimate` counts the degrees of freedom of every model a :class:`SimulationPlan` builds,
exactly, from the entities of its mesh (:func:`box_entities`: the hexahedra of the parameter
box; :func:`prism_entities`: the prisms extruded from a triangle mesh), and estimates the peak
memory and a bracket of the wall time from them; :func:`check_memory` refuses a simulation whose
estimate exceeds the memory it may use (:func:`memory_limit`: the smaller of ``max_memory`` and
the machine's available memory).

The dofs of ``VectorH1`` of order p: 3 x (vertices + (p - 1) edges + the interior dofs of the
faces, (p - 1)^2 per quadrilateral and (p - 1)(p - 2)/2 per triangle, + the interior dofs of the
cells, (p - 1)^3 per hexahedron and (p - 1)^2 (p - 2)/2 per prism); the mixed formulation adds
the ``L2`` pressure of order k per cell, (k + 1)^3 per hexahedron and (k + 1)^2 (k + 2)/2 per
prism (``tests/test_cost.py`` holds both against NGSolve's ``fes.ndof``).  A periodic box keeps
NGSolve's ``ndof``: the identified dofs stay in the space, unused.

The memory model (MiB), per model::

    (C_MATRIX S fill(ndof) + C_DOF ndof + C_POINT points) / 2^20,   fill(n) = (n / N_REF)^FILL_EXPONENT

with ``S`` the sum over the cells of (dofs per cell)^2 (the element matrices: the sparse Hessian,
the trust-region shift's matrix, a projection's mass matrix and the Cholesky factor all scale
with it) and ``points`` the integration points (each holds about 60 doubles of fields:
reference gradient, growth, its inverse, weights, ...).  The models are built one after the
other, and a model's matrices, factor and preconditioner are released before the next one is
built (:meth:`growshell.fem.model.shell_model.ShellModel.release`; its state is carried over,
then it is dropped), so the peak (:func:`peak_of`) is :data:`BASE_MIB` plus the largest of a
model and the ``C_DOF`` and ``C_POINT`` terms of the models before it.

The constants are fitted (the largest deviation from 1.04 times the measured peak made
smallest, then rounded) to the peaks measured by ``benchmarks/memory.py`` (``VmHWM`` of a fresh
process; order 2, one layer, the default path: a displacement path model, then the mixed final
one) on the plate -> saddle of 2048, 4050 and 7938 faces: 438, 622 and 1024 MiB with the direct
solver for 40 073, 78 579 and 153 099 final dofs (11.2, 8.1 and 6.8 KiB per dof; 1.41 - 1.43
times a bare sparse Cholesky of linear elasticity on the same prisms, ``benchmarks/memory.py``'s
``bare``: 310, 435 and 728 MiB, 8.4, 6.0 and 5.1 KiB per dof), estimated at 440, 651 and 1090
MiB (+0 to +7 %); 376, 541 and 864 MiB with the iterative solver, estimated +1 to +9 %; and
the iterative final solves alone (``path = "from-target"``) of 32 258 and 64 082 faces, 2327
and 4406 MiB, estimated within 0.4 %.  Before the path model was released the same direct runs
took 786, 1361 and 2713 MiB (20.1, 17.7 and 18.1 KiB per dof), and 496, 747 and 1260 MiB
before the trust-region shift's matrix was held as float32 values in the Hessian's pattern
(:mod:`growshell.fem.model.shift_matrix`) and the thickness continuation's projection went
component by component.  :data:`BASE_MIB` is the fit's intercept, not the bare process (about
115 MiB with NGSolve imported and the case designed, 195 MiB once the prism mesh exists at 2k
faces).  The fill exponent (the sparse factor's superlinear growth) is not refitted: it is the
8k- to 32k-face growth measured with both models alive (617 483 final dofs, 12.2 GiB then).  The
8k-face case at the old default (order 3 path, 433 200 dofs; order 4 mixed final, 1 103 019
dofs), killed at 20.3 GB of 24 with both models alive, is estimated at 18 GB now (16 times its
order-2 estimate).

The iterative solver (``[simulation] solver = "iterative"``: BDDC-preconditioned CG, no factor
of the whole system) keeps the element-matrix term without the factor's fill and at
:data:`C_MATRIX_ITERATIVE` bytes per entry.  :func:`choose_solver` decides ``solver = "auto"``:
the direct solver unless its estimate exceeds the limit and the iterative one's does not.

The time bracket: a Newton iteration costs about ``T_ITERATION`` per element-matrix entry (0.11 -
0.13 us in the benchmarks: plate -> saddle, bumpy plate, the formula sweet melon at order 4), and a
model's setup (compiling the energy) 5 - 20 s.  The low end assumes the fewest Newton iterations
of the benchmarks (15 on the growth path, 1 per later model), the high end 150 on the path (the
mesh examples took 19 - 100, the smooth formula cases 17 - 34) and 25 per later model, at 1.5
times the cost per iteration: a bracket from earlier runs, not a promise (a difficult ramp, such
as the Cereus' 365 or the tendril's 487 Newton iterations, a loaded machine or a compensation,
which re-solves many times, takes longer).
"""

from __future__ import annotations

import math
import os
import resource
from dataclasses import dataclass

import numpy as np

from growshell.errors import GrowshellError
from growshell.settings import parse_size

__all__ = ["Entities", "ModelCost", "CostEstimate", "box_entities", "prism_entities", "triangle_edges",
           "entities_of", "displacement_dofs", "pressure_dofs", "dofs_of", "cell_dofs", "integration_points",
           "estimate", "peak_of", "available_memory", "memory_limit", "parse_size", "check_memory", "measured_peak_mib",
           "order_by_size", "LARGE_MESH_FACES", "LARGE_MESH_ORDER", "BASE_MIB", "C_MATRIX", "C_DOF", "C_POINT",
           "FILL_EXPONENT", "N_REF", "T_ITERATION", "C_MATRIX_ITERATIVE", "C_SERIAL_CELL", "choose_solver", "solver_of", "per_rank"]

MIB = 2 ** 20

#: The intercept of the fit (MiB): the process with NGSolve, the design and the mesh (see above).
BASE_MIB = 250.0
#: Bytes per element-matrix entry (sum over the cells of (dofs per cell)^2), at ``N_REF`` dofs.
C_MATRIX = 27.0
#: Bytes per element-matrix entry of the iterative solver (no fill).
C_MATRIX_ITERATIVE = 17.5
#: Bytes per cell of the serial mesh and design every MPI rank holds (:func:`per_rank`): rank 0
#: of the 8k- and 32k-face plates peaked at 286 and 525 MiB (estimated 320 and 534).
C_SERIAL_CELL = 9216.0
#: Bytes per dof: the state, the Newton vectors, the recorded stages (about 40 vectors).
C_DOF = 320.0
#: Bytes per integration point: about 60 doubles of fields (gradients, growth, weights).
C_POINT = 480.0
#: The factor's superlinear growth: (ndof / N_REF)^FILL_EXPONENT (8k- and 32k-face saddles).
FILL_EXPONENT = 0.14
N_REF = 153099
#: Seconds per element-matrix entry and Newton iteration (assembly and factorisation, 2 threads).
T_ITERATION = 0.12e-6
#: Seconds to set up (compile) one model: low, high.
T_SETUP = (5.0, 20.0)
#: Newton iterations of the start model (growth path and what follows on it) and of each later model.
NEWTON_LOW = {"start": 15, "later": 1}
NEWTON_HIGH = {"start": 150, "later": 25}
#: The high end's cost per iteration, relative to ``T_ITERATION``.
SLOW_FACTOR = 1.5

#: Mesh cases with more faces than this run at :data:`LARGE_MESH_ORDER` unless ``order`` is set.
#: At the defaults (order 3 path, order 4 mixed final) a mesh needs about 2 MB per face (the
#: estimate, one layer: 3.9 GB for the 1922-face saddle, 18 GB for the 7938-face one, which was
#: killed above 20 GB when both models stayed alive), 9 to 16 times order 2 (0.45 GB, 1.1 GB):
#: up to 2000 faces the default fits a 16 GB machine and a third of the 24 GB one (the refusal
#: covers smaller ones); above it the default quickly does not.
LARGE_MESH_FACES = 2000
LARGE_MESH_ORDER = 2


@dataclass(frozen=True)
class Entities:
    """The entities of a 3-D mesh: ``cell`` is ``"hex"`` or ``"prism"``."""

    vertices: int
    edges: int
    triangles: int
    quads: int
    cells: int
    cell: str


def box_entities(elements, periodic: bool = False) -> Entities:
    """The entities of the parameter box's ``n1 x n2 x n3`` hexahedra.  ``periodic``: the
    theta1 ends identified; NGSolve keeps every entity (and dof) of the open box, so the counts
    are the open box's."""
    n1, n2, n3 = (int(n) for n in elements)
    vertices = (n1 + 1) * (n2 + 1) * (n3 + 1)
    edges = n1 * (n2 + 1) * (n3 + 1) + (n1 + 1) * n2 * (n3 + 1) + (n1 + 1) * (n2 + 1) * n3
    quads = n1 * n2 * (n3 + 1) + n1 * (n2 + 1) * n3 + (n1 + 1) * n2 * n3
    return Entities(vertices, edges, 0, quads, n1 * n2 * n3, "hex")


def triangle_edges(faces) -> int:
    """The number of edges of a triangle mesh ``faces (nf, 3)``."""
    f = np.asarray(faces, dtype=np.int64)
    pairs = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    return int(np.unique(pairs, axis=0).shape[0])


def prism_entities(n_vertices: int, n_edges: int, n_faces: int, layers: int) -> Entities:
    """The entities of a triangle mesh (``n_vertices``, ``n_edges``, ``n_faces``) extruded into
    ``layers`` layers of prisms."""
    L = int(layers)
    return Entities(vertices=n_vertices * (L + 1), edges=n_edges * (L + 1) + n_vertices * L,
                    triangles=n_faces * (L + 1), quads=n_edges * L, cells=n_faces * L, cell="prism")


def entities_of(shell, elements) -> Entities:
    """The mesh entities of a discretisation's ``elements`` on ``shell`` (a formula or mesh shell)."""
    if shell.kind == "mesh":
        reference = shell.design.reference
        return prism_entities(int(reference.n_vertices), triangle_edges(reference.faces), int(reference.n_faces),
                              int(elements[1]))
    return box_entities(elements, shell.periodic)


def _cell_interior(cell: str, p: int) -> int:
    return (p - 1) ** 3 if cell == "hex" else (p - 1) ** 2 * (p - 2) // 2


def _pressure_per_cell(cell: str, k: int) -> int:
    return (k + 1) ** 3 if cell == "hex" else (k + 1) ** 2 * (k + 2) // 2


def displacement_dofs(ent: Entities, order: int) -> int:
    """The dofs of ``VectorH1`` of ``order`` on the mesh."""
    p = int(order)
    scalar = (ent.vertices + (p - 1) * ent.edges + (p - 1) * (p - 2) // 2 * ent.triangles
              + (p - 1) ** 2 * ent.quads + _cell_interior(ent.cell, p) * ent.cells)
    return 3 * scalar


def pressure_dofs(ent: Entities, pressure_order: int) -> int:
    """The dofs of the ``L2`` pressure of ``pressure_order`` on the mesh."""
    return _pressure_per_cell(ent.cell, int(pressure_order)) * ent.cells


def _pressure_order(disc, pressure_order: int | None) -> int:
    return max(0, disc.order - 2) if pressure_order is None else int(pressure_order)


def dofs_of(ent: Entities, disc, pressure_order: int | None = None) -> int:
    """The dofs (NGSolve's ``fes.ndof``) of a :class:`Discretisation` on the mesh ``ent``."""
    n = displacement_dofs(ent, disc.order)
    return n + (pressure_dofs(ent, _pressure_order(disc, pressure_order)) if disc.formulation == "mixed" else 0)


def cell_dofs(cell: str, order: int, formulation: str, pressure_order: int) -> int:
    """The dofs of one cell (displacement and, mixed, pressure)."""
    p = int(order)
    if cell == "hex":
        scalar = 8 + 12 * (p - 1) + 6 * (p - 1) ** 2 + (p - 1) ** 3
    else:
        scalar = 6 + 9 * (p - 1) + 2 * ((p - 1) * (p - 2) // 2) + 3 * (p - 1) ** 2 + _cell_interior("prism", p)
    return 3 * scalar + (_pressure_per_cell(cell, pressure_order) if formulation == "mixed" else 0)


#: Points of NGSolve's triangle rules used by ``IntegrationRuleSpace(order=p)`` (then (p + 1)^2).
_TRIANGLE_POINTS = {1: 3, 2: 6, 3: 12}


def integration_points(ent: Entities, order: int) -> int:
    """The integration points of ``IntegrationRuleSpace(mesh, order)`` (measured on NGSolve)."""
    p = int(order)
    if ent.cell == "hex":
        return (p + 1) ** 3 * ent.cells
    return _TRIANGLE_POINTS.get(p, (p + 1) ** 2) * (p + 1) * ent.cells


@dataclass(frozen=True)
class ModelCost:
    """One model the plan builds: its role (``"path"``, ``"transfer"``, ``"final"``), discretisation and cost."""

    role: str
    discretisation: object
    dofs: int
    matrix_entries: int
    memory_mib: float
    time_low_s: float
    time_high_s: float
    kept_mib: float = 0.0   # what stays of it once the next model is built (fields, vectors)

    def describe(self) -> str:
        d = self.discretisation
        return f"{self.role}: order {d.order} {d.formulation}, {_grouped(self.dofs)} dofs"


@dataclass(frozen=True)
class CostEstimate:
    """The estimate of a plan: the models alive at the peak, the peak memory (MiB, the process),
    the time bracket (s) and the order choice (``{"order", "reason"}``)."""

    models: tuple
    peak_mib: float
    time_low_s: float
    time_high_s: float
    order_choice: dict

    @property
    def largest(self) -> ModelCost:
        return max(self.models, key=lambda m: m.memory_mib)

    def describe(self) -> str:
        models = "; ".join(m.describe() for m in self.models)
        return (f"estimated peak memory {_size(self.peak_mib)}, time {self.time_low_s:.0f} - {self.time_high_s:.0f} s "
                f"(a bracket from the benchmarks) [{models}]")

    def as_dict(self) -> dict:
        return {"peak_MiB": round(float(self.peak_mib), 1),
                "time_s": {"low": round(float(self.time_low_s), 1), "high": round(float(self.time_high_s), 1)},
                "models": [{"role": m.role, "order": int(m.discretisation.order),
                            "formulation": m.discretisation.formulation, "dofs": int(m.dofs),
                            "memory_MiB": round(float(m.memory_mib), 1)} for m in self.models]}


def _grouped(n: int) -> str:
    return f"{int(n):,}".replace(",", " ")


def _size(mib: float) -> str:
    return f"{mib * MIB / 1e9:.1f} GB" if mib * MIB >= 1e9 else f"{mib * MIB / 1e6:.0f} MB"


def _model_cost(role: str, ent: Entities, disc, pressure_order, start: bool, solver: str = "direct") -> ModelCost:
    k = _pressure_order(disc, pressure_order)
    n = dofs_of(ent, disc, pressure_order)
    entries = ent.cells * cell_dofs(ent.cell, disc.order, disc.formulation, k) ** 2
    fill = (n / N_REF) ** FILL_EXPONENT
    matrix = C_MATRIX_ITERATIVE * entries if solver == "iterative" else C_MATRIX * entries * fill
    kept = (C_DOF * n + C_POINT * integration_points(ent, disc.order)) / MIB
    memory = matrix / MIB + kept
    key = "start" if start else "later"
    per_iteration = T_ITERATION * entries * fill
    return ModelCost(role, disc, n, int(entries), float(memory),
                     T_SETUP[0] + NEWTON_LOW[key] * per_iteration,
                     T_SETUP[1] + NEWTON_HIGH[key] * SLOW_FACTOR * per_iteration, float(kept))


def peak_of(models) -> float:
    """The peak (MiB) of models built one after the other: each model's matrices, factor and
    preconditioner are released before the next is built (its state is carried over), its
    fields at the integration points and its vectors stay; so the peak is :data:`BASE_MIB` plus
    the largest of (a model + what stays of the models before it)."""
    peak, kept = 0.0, 0.0
    for m in models:
        peak = max(peak, kept + m.memory_mib)
        kept += m.kept_mib
    return BASE_MIB + peak


def estimate(shell, the_plan, settings, solver: str = "direct") -> CostEstimate:
    """The cost of ``the_plan`` (:func:`growshell.fem.pipeline.plan.plan`) on ``shell``: the models
    it builds, one after the other (:func:`peak_of`: a model's matrices are freed before the next
    one is built), their dofs, the peak memory and the time bracket.
    ``solver``: ``"direct"`` or ``"iterative"``, the linear solver of the models (the time
    bracket is the direct solver's for both)."""
    from dataclasses import replace

    p = the_plan
    models = [_model_cost("path", entities_of(shell, p.growth.elements), p.growth, settings.pressure_order, True,
                          solver)]
    if "transfer" in p.phases:
        transfer = replace(p.growth, elements=p.final.elements, formulation="displacement")
        models.append(_model_cost("transfer", entities_of(shell, p.final.elements), transfer, None, False, solver))
    if not p.same_discretisation:
        models.append(_model_cost("final", entities_of(shell, p.final.elements), p.final, settings.pressure_order,
                                  False, solver))
    return CostEstimate(models=tuple(models), peak_mib=peak_of(models),
                        time_low_s=sum(m.time_low_s for m in models), time_high_s=sum(m.time_high_s for m in models),
                        order_choice=dict(p.order_choice))


def choose_solver(shell, the_plan, settings) -> dict:
    """The linear solver of the run and why: ``{"kind", "reason", "requested"}``.

    ``settings.solver`` ``"direct"`` or ``"iterative"`` is taken as it is; ``"auto"`` takes the
    direct solver unless its estimated peak exceeds the memory limit (:func:`memory_limit`) and
    the iterative solver's does not (where neither fits, the direct one, and the refusal names it).
    Distributed over MPI ranks (:mod:`growshell.fem.parallel`) the iterative solver, always: the
    pip wheels of NGSolve have no distributed sparse direct solver."""
    from growshell.fem.parallel import ranks

    requested = getattr(settings, "solver", "auto")
    if ranks() > 1:
        note = "; the direct solver requested is not available distributed" if requested == "direct" else ""
        return {"kind": "iterative", "requested": requested,
                "reason": f"MPI, {ranks()} ranks: BDDC-preconditioned CG on the distributed mesh (no distributed "
                          f"sparse direct solver){note}"}
    if requested in ("direct", "iterative"):
        return {"kind": requested, "reason": "set by the user", "requested": requested}
    direct = estimate(shell, the_plan, settings, "direct").peak_mib
    limit, source = memory_limit(settings)
    if direct <= limit:
        return {"kind": "direct", "requested": "auto",
                "reason": f"auto: the direct solver's estimated peak {_size(direct)} fits the {_size(limit)} "
                          f"available ({source})"}
    iterative = estimate(shell, the_plan, settings, "iterative").peak_mib
    if iterative <= limit:
        return {"kind": "iterative", "requested": "auto",
                "reason": f"auto: the direct solver's estimated peak {_size(direct)} exceeds the {_size(limit)} "
                          f"available ({source}), the iterative solver's {_size(iterative)} fits"}
    return {"kind": "direct", "requested": "auto",
            "reason": f"auto: neither solver fits the {_size(limit)} available ({source}): direct "
                      f"{_size(direct)}, iterative {_size(iterative)}"}


def solver_of(cost: dict | None, settings) -> str:
    """The linear solver kind of a run: the choice recorded with its cost (:func:`choose_solver`),
    else the requested one (``"auto"`` without an estimate: direct)."""
    chosen = (cost or {}).get("solver", {}).get("kind")
    if chosen:
        return chosen
    requested = getattr(settings, "solver", "auto")
    return requested if requested in ("direct", "iterative") else "direct"


def order_by_size(shell, settings) -> dict:
    """The displacement order and why: the user's ``order``, else :data:`LARGE_MESH_ORDER` for a
    mesh case of more than :data:`LARGE_MESH_FACES` faces, else the default."""
    if "order" in settings.given:
        return {"order": int(settings.order), "reason": "set by the user"}
    if shell.kind == "mesh":
        faces = int(shell.design.reference.n_faces)
        if faces > LARGE_MESH_FACES:
            return {"order": LARGE_MESH_ORDER,
                    "reason": f"mesh of {faces} faces > {LARGE_MESH_FACES}: order {LARGE_MESH_ORDER} "
                              f"(the default order {settings.order} needs about ten times the memory)"}
    return {"order": int(settings.order), "reason": "the default"}


def available_memory() -> tuple[float, str]:
    """The memory this process may still take (MiB) and where that came from: ``MemAvailable``
    of ``/proc/meminfo``, else the machine's total (``os.sysconf``)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) / 1024, "MemAvailable"
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")) / MIB, "total memory"
    except (ValueError, OSError, AttributeError):
        return math.inf, "unknown"


def memory_limit(settings) -> tuple[float, str]:
    """The limit of the estimate (MiB) and its source: the smaller of ``settings.max_memory`` and
    the available memory (:func:`available_memory`)."""
    available, source = available_memory()
    wanted = getattr(settings, "max_memory", None)
    if wanted is not None and wanted <= available:
        return float(wanted), "max_memory"
    return available, source


def per_rank(cost: CostEstimate, ranks: int, node_ranks: int, cells: int = 0) -> dict:
    """The estimate of one MPI rank and of this node's ranks together (MiB), ``ranks`` in all
    and ``node_ranks`` on this node, for a final mesh of ``cells`` elements: every rank holds the
    process, the design and the serial mesh (:data:`BASE_MIB` + :data:`C_SERIAL_CELL` per cell;
    rank 0, the master, no more: netgen gives it no elements), and each of the ``ranks - 1``
    solving ranks an equal share of the rest (the matrices, the BDDC preconditioner, the fields
    at its points), which ignores the interfaces' duplicated dofs."""
    common = BASE_MIB + C_SERIAL_CELL * cells / MIB
    solving = common + max(0.0, cost.peak_mib - common) / max(1, ranks - 1)
    return {"ranks": int(ranks), "ranks_on_this_node": int(node_ranks), "master_MiB": round(float(common), 1),
            "solving_rank_MiB": round(float(solving), 1), "this_node_MiB": round(float(node_ranks * solving), 1)}


def check_memory(cost: CostEstimate, settings, what: str = "simulation", ranks: int = 1,
                 node_ranks: int = 1, cells: int = 0) -> tuple[float, str]:
    """The limit used (:func:`memory_limit`); raises :class:`GrowshellError` (one line) when the
    estimated peak exceeds it (distributed over ``ranks`` MPI ranks, ``node_ranks`` of them on
    this node: their estimates together, :func:`per_rank`, against this node's limit)."""
    limit, source = memory_limit(settings)
    if ranks > 1:
        shares = per_rank(cost, ranks, node_ranks, cells)
        if shares["this_node_MiB"] > limit:
            where = "--max-memory" if source == "max_memory" else source
            raise GrowshellError(
                f"{what}: the estimated peak memory of this node's {node_ranks} MPI ranks, "
                f"{_size(shares['this_node_MiB'])} ({_size(shares['solving_rank_MiB'])} per solving rank of "
                f"{ranks - 1}; {_size(cost.peak_mib)} on one process), exceeds the {_size(limit)} available "
                f"({where}): use fewer ranks per node and more nodes, a coarser mesh, or raise --max-memory")
        return limit, source
    if cost.peak_mib > limit:
        big = cost.largest
        d = big.discretisation
        where = "--max-memory" if source == "max_memory" else source
        lower = "set [simulation] order = 2, " if max(m.discretisation.order for m in cost.models) > 2 else ""
        raise GrowshellError(
            f"{what}: the estimated peak memory {_size(cost.peak_mib)} ({big.role} solve: order {d.order} "
            f"{d.formulation}, {_grouped(big.dofs)} dofs) exceeds the {_size(limit)} available ({where}): "
            f"{lower}use fewer layers or elements (a coarser mesh), or raise --max-memory")
    return limit, source


def measured_peak_mib() -> float:
    """The peak resident memory of this process so far (MiB; ``ru_maxrss``, KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
