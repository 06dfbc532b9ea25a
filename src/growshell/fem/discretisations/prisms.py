"""The prism mesh of a mesh case: prisms extruded from the reference mesh along its vertex normals.

The mesh coordinates are the reference shell's physical coordinates, so ``gradX = I``; the
shell ``X = p(xi) + Z n(xi)`` of :mod:`growshell.geometry.triangle_mesh` is exactly the
geometry of the (order-1) prisms.  Its region (:class:`growshell.fem.discretisations.regions.PrismRegion`)
gives the model the growth at each integration point.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from growshell.geometry.prisms import prism_cells, prism_points

__all__ = ["PrismMesh", "prism_mesh", "choose_mesh_supports"]


@dataclass
class PrismMesh:
    """An NGSolve mesh of prisms; vertex ``k * nv + v`` lies at ``p_v + Z_k n_v`` (``Z_k`` the
    :attr:`heights`, from ``bottom``: 0 on the base, ``-h`` on the mid-surface), element ``k * nf + f``
    is layer k over face f.  Boundaries ``base`` (the bottom face), ``top``, ``side``."""

    mesh: object
    points: np.ndarray
    n_vertices: int
    n_faces: int
    layers: int
    thickness: float
    vertices: np.ndarray = None     # the reference mesh's vertices, normals and faces
    normals: np.ndarray = None
    faces: np.ndarray = None
    periodic: bool = False
    bottom: float = 0.0

    @property
    def heights(self) -> np.ndarray:
        """``Z_k`` of the ``layers + 1`` vertex layers, from the bottom face to the top."""
        return np.linspace(self.bottom, self.bottom + self.thickness, self.layers + 1)

    def vertex(self, v, layer: int = 0):
        return layer * self.n_vertices + np.asarray(v)


def _boundary_edges(faces: np.ndarray) -> np.ndarray:
    """Directed boundary edges ``(a, b)``, as their face traverses them."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return directed[counts[inverse.ravel()] == 1]


def prism_mesh(reference, thickness: float, layers: int, bottom: float = 0.0) -> PrismMesh:
    """The prism mesh of a reference :class:`~growshell.geometry.triangle_mesh.TriangleMesh`, its
    bottom face at ``Z = bottom``."""
    import ngsolve as ngs
    from netgen.csg import Pnt
    from netgen.meshing import Element2D, Element3D, FaceDescriptor, Mesh, MeshPoint

    nv, F = reference.n_vertices, reference.faces
    pts = prism_points(reference.vertices, reference.normals, thickness, layers, bottom)
    m = Mesh(dim=3)
    ids = [m.Add(MeshPoint(Pnt(*map(float, p)))) for p in pts]
    m.SetMaterial(1, "shell")
    for cell in prism_cells(F, nv, layers):
        m.Add(Element3D(1, [ids[k] for k in cell]))
    for q, name in enumerate(("base", "top", "side")):
        m.Add(FaceDescriptor(surfnr=q + 1, domin=1, bc=q + 1))
        m.SetBCName(q, name)
    top = layers * nv
    for a, b, c in F:  # outward normals: the base faces -n, the top +n
        m.Add(Element2D(1, [ids[a], ids[c], ids[b]]))
        m.Add(Element2D(2, [ids[top + a], ids[top + b], ids[top + c]]))
    for a, b in _boundary_edges(F):
        for k in range(layers):
            lo, hi = k * nv, (k + 1) * nv
            m.Add(Element2D(3, [ids[lo + a], ids[lo + b], ids[hi + b], ids[hi + a]]))
    return PrismMesh(mesh=ngs.Mesh(m), points=pts, n_vertices=nv, n_faces=len(F), layers=int(layers),
                     thickness=float(thickness), vertices=reference.vertices, normals=reference.normals, faces=F,
                     bottom=float(bottom))


def choose_mesh_supports(reference_vertices: np.ndarray, target_vertices: np.ndarray, candidates: int = 40):
    """Three vertices spanning a large triangle in both the reference and the target (the fully
    held one nearest the reference centroid): they remove the rigid motions only."""
    P, Q = np.asarray(reference_vertices), np.asarray(target_vertices)
    pick = np.unique(np.concatenate([np.round(np.linspace(0, len(P) - 1, candidates)).astype(int),
                                     np.argmin(P, axis=0), np.argmax(P, axis=0)]))
    combos = np.array(list(itertools.combinations(range(len(pick)), 3)))

    def area(X):
        a, b, c = (X[pick[combos[:, k]]] for k in range(3))
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)

    dP = np.linalg.norm(np.ptp(P, axis=0)) or 1.0
    dQ = np.linalg.norm(np.ptp(Q, axis=0)) or 1.0
    best = pick[combos[int(np.argmax(np.minimum(area(P) / dP ** 2, area(Q) / dQ ** 2)))]]
    centre = P.mean(axis=0)
    return [int(v) for v in sorted(best, key=lambda v: np.linalg.norm(P[v] - centre))]
