"""One process or several: the MPI communicator of a run under ``mpirun -np N`` (``growshell[mpi]``).

``mpirun -np N growshell simulate ...`` starts N processes (ranks) of the same command. Every
rank reads the case, designs and builds the same serial mesh; :func:`distribute` then hands
NGSolve's distributed mesh to the model (netgen's METIS partition: rank 0, the master, holds no
elements), and the assembly, the BDDC preconditioner, the inner products and norms of NGSolve's
parallel vectors are the distributed ones. What NumPy computes from a rank's own part is made
global here: :func:`total` (sums), :func:`maximum`, :func:`all_true` (one decision on every rank),
:func:`evaluate_at` (a field at points that lie on other ranks' parts) and :func:`local_vertex`
(a vertex of the serial mesh in this rank's numbering); :class:`SerialNumbers` maps a rank's
vertices and elements to the serial mesh's (a mesh case's prisms are numbered by layer and face)
and gathers vertex values into the serial order. Rank 0 alone writes files, progress and log
lines (:func:`is_root`).

Without ``mpirun`` (no launcher in the environment) nothing here imports mpi4py: one process,
and every function is the identity of the serial code.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from growshell.errors import GrowshellError

__all__ = ["launched_ranks", "world", "ranks", "node_ranks", "rank", "is_root", "active", "total", "maximum", "gathered", "all_true", "integrate",
           "distribute", "evaluate_at", "local_vertex", "SerialNumbers", "serial_numbers", "LAUNCHER_SIZE_VARIABLES"]

#: What the MPI launchers put in each rank's environment: the number of ranks (Open MPI, MPICH /
#: Intel MPI / Slurm's PMI).
LAUNCHER_SIZE_VARIABLES = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS")


def launched_ranks(environ=None) -> int:
    """The number of ranks the launcher started (1: no launcher), read from the environment."""
    environ = os.environ if environ is None else environ
    for name in LAUNCHER_SIZE_VARIABLES:
        value = environ.get(name, "")
        if value.isdigit() and int(value) > 0:
            return int(value)
    return 1


@lru_cache(maxsize=1)
def world():
    """mpi4py's ``COMM_WORLD`` under a launcher with more than one rank, else None.

    Raises
    ------
    GrowshellError
        Started by ``mpirun`` with several ranks, but mpi4py is not installed (``growshell[mpi]``).
    """
    if launched_ranks() <= 1:
        return None
    try:
        from mpi4py import MPI
    except ImportError as exc:
        raise GrowshellError(f"started with {launched_ranks()} MPI ranks, but mpi4py is not installed "
                             f"({exc}); install growshell[mpi]") from None
    comm = MPI.COMM_WORLD
    return comm if comm.Get_size() > 1 else None


def ranks() -> int:
    comm = world()
    return 1 if comm is None else int(comm.Get_size())


@lru_cache(maxsize=1)
def node_ranks() -> int:
    """The number of ranks on this node (sharing its memory; one process: 1)."""
    comm = world()
    if comm is None:
        return 1
    from mpi4py import MPI

    return int(comm.Split_type(MPI.COMM_TYPE_SHARED).Get_size())


def rank() -> int:
    comm = world()
    return 0 if comm is None else int(comm.Get_rank())


def is_root() -> bool:
    """Whether this process writes the files, the progress and the log lines (rank 0)."""
    return rank() == 0


def active() -> bool:
    """Whether this run is distributed over several ranks."""
    return world() is not None


def total(value):
    """``value`` (a number or an array) summed over the ranks."""
    comm = world()
    if comm is None:
        return value
    from mpi4py import MPI

    if np.ndim(value) == 0:
        return type(value)(comm.allreduce(value, op=MPI.SUM)) if isinstance(value, (int, float)) else \
            comm.allreduce(float(value), op=MPI.SUM)
    local = np.ascontiguousarray(value, dtype=float)
    out = np.empty_like(local)
    comm.Allreduce(local, out, op=MPI.SUM)
    return out


def maximum(value) -> float:
    """The largest of ``value`` over the ranks (a rank without a part gives ``-inf``)."""
    comm = world()
    if comm is None:
        return float(value)
    from mpi4py import MPI

    return float(comm.allreduce(float(value), op=MPI.MAX))


def gathered(value) -> list:
    """``value`` of every rank, in rank order (one process: ``[value]``)."""
    comm = world()
    return [value] if comm is None else list(comm.allgather(value))


def all_true(flag) -> bool:
    """``flag`` on every rank (one decision for all: a branch no rank takes alone)."""
    comm = world()
    if comm is None:
        return bool(flag)
    from mpi4py import MPI

    return bool(comm.allreduce(bool(flag), op=MPI.LAND))


def integrate(form, mesh) -> float:
    """``ngsolve.Integrate(form, mesh)`` of a form ``cf * dx(...)`` over the whole mesh: NGSolve
    integrates such a form over the rank's own part only (a bare CoefficientFunction it sums
    itself), so the parts are summed here."""
    import ngsolve as ngs

    return float(total(float(ngs.Integrate(form, mesh))))


def distribute(mesh):
    """The NGSolve mesh of this run: ``mesh`` itself (one process), or its distributed form,
    partitioned by netgen from rank 0 (every rank built the same serial ``mesh``; only rank 0's
    is sent, the others receive their part)."""
    comm = world()
    if comm is None:
        return mesh
    import netgen.meshing
    import ngsolve as ngs

    if comm.Get_rank() == 0:
        return ngs.Mesh(mesh.ngmesh.Distribute(comm))
    return ngs.Mesh(netgen.meshing.Mesh.Receive(comm))


def evaluate_at(cf, mesh, x, y, z) -> np.ndarray:
    """``cf`` at the points ``(x, y, z)`` of ``mesh``, ``(N, cf.dim)``.

    Distributed: each rank evaluates the points in its part, and the values are summed over
    the ranks and divided by how many ranks found each point (a point on an interface between
    parts is found by each of them; the field is continuous, or the values agree to rounding).

    Raises
    ------
    GrowshellError
        A point lies in no rank's part (outside the mesh).
    """
    x, y, z = (np.asarray(c, float).ravel() for c in (x, y, z))
    if world() is None:
        return np.asarray(cf(mesh(x, y, z)), float).reshape(x.size, -1)
    dim = int(cf.dim)
    values, found = np.zeros((x.size, dim)), np.zeros(x.size)
    if mesh.ne:
        where = np.asarray(mesh(x, y, z))["nr"] >= 0
        if np.any(where):
            values[where] = np.asarray(cf(mesh(x[where], y[where], z[where])), float).reshape(-1, dim)
            found[where] = 1.0
    summed = total(np.column_stack([values, found]))
    count = summed[:, -1]
    if np.any(count == 0):
        k = int(np.flatnonzero(count == 0)[0])
        raise GrowshellError(f"point ({x[k]:.6g}, {y[k]:.6g}, {z[k]:.6g}) lies in no part of the distributed mesh")
    return summed[:, :-1] / count[:, None]


def local_vertex(mesh, point, serial: int, tolerance: float = 1e-9):
    """The number of the vertex at ``point`` in this rank's part of ``mesh`` (None: not in its
    part); ``serial``, its number in the serial mesh, where the run is not distributed."""
    if world() is None:
        return int(serial)
    if not mesh.nv:
        return None
    coords = np.array([v.point for v in mesh.vertices], float)
    distance = np.linalg.norm(coords - np.asarray(point, float), axis=1)
    k = int(np.argmin(distance))
    scale = max(1.0, float(np.max(np.abs(coords))))
    return k if distance[k] <= tolerance * scale else None



@dataclass(frozen=True)
class SerialNumbers:
    """This rank's part of a mesh in the numbering of the serial mesh it was distributed from:
    ``vertices[k]`` the serial number of local vertex k, ``elements[e]`` of local element e
    (one process: ``arange``)."""

    vertices: np.ndarray
    elements: np.ndarray
    n_vertices: int

    def local(self, serial: int):
        """The local number of serial vertex ``serial`` (None: not in this rank's part)."""
        where = np.flatnonzero(self.vertices == int(serial))
        return int(where[0]) if where.size else None

    def gathered(self, values: np.ndarray) -> np.ndarray:
        """Per-vertex ``values`` of this rank's vertices ``(nv_local, ...)`` as the serial mesh's
        ``(n_vertices, ...)``, on every rank (a vertex shared by parts: the mean of its ranks'
        values, equal for a continuous field).

        Raises
        ------
        GrowshellError
            A serial vertex lies in no rank's part.
        """
        values = np.asarray(values, float)
        if world() is None:
            return values
        shape = values.shape[1:]
        flat = values.reshape(len(self.vertices), int(np.prod(shape)))
        out = np.zeros((self.n_vertices, flat.shape[1] + 1))
        out[self.vertices, :-1] = flat
        out[self.vertices, -1] = 1.0
        out = total(out)
        count = out[:, -1]
        if np.any(count == 0):
            raise GrowshellError(f"vertex {int(np.flatnonzero(count == 0)[0])} of the serial mesh lies in no part "
                                 f"of the distributed mesh")
        return (out[:, :-1] / count[:, None]).reshape((self.n_vertices, *shape))


def serial_numbers(mesh, points: np.ndarray, cells: np.ndarray, tolerance: float = 1e-9) -> SerialNumbers:
    """The :class:`SerialNumbers` of ``mesh`` (this rank's part; one process: the serial mesh
    itself) distributed from the serial mesh of ``points`` ``(nv, 3)`` and volume ``cells``
    ``(ne, k)``: vertices matched by position, elements by the centroid of their vertices.

    Raises
    ------
    GrowshellError
        A vertex or element of the part matches none of the serial mesh (farther than
        ``tolerance`` times its extent).
    """
    points, cells = np.asarray(points, float), np.asarray(cells)
    if world() is None:
        return SerialNumbers(np.arange(len(points)), np.arange(len(cells)), len(points))
    from scipy.spatial import cKDTree

    scale = tolerance * max(1.0, float(np.max(np.abs(points))))
    coords = np.asarray(mesh.ngmesh.Coordinates(), float).reshape(-1, 3)
    vertices = _matched(cKDTree(points), coords, scale, "vertex")
    elements = np.zeros(0, dtype=int)
    if mesh.ne:
        nodes = mesh.ngmesh.Elements3D().NumPy()["nodes"][:, :cells.shape[1]] - 1
        centroids = points[cells].mean(axis=1)
        elements = _matched(cKDTree(centroids), points[vertices[nodes]].mean(axis=1), scale, "element")
    return SerialNumbers(vertices, elements, len(points))


def _matched(tree, where: np.ndarray, scale: float, what: str) -> np.ndarray:
    if not len(where):
        return np.zeros(0, dtype=int)
    distance, index = tree.query(where)
    if np.any(distance > scale):
        k = int(np.argmax(distance))
        raise GrowshellError(f"{what} {k} of rank {rank()}'s part matches no {what} of the serial mesh "
                             f"(nearest at {distance[k]:.3g})")
    return np.asarray(index, dtype=int)
