"""The FE model of a mesh case: prisms extruded from the reference mesh along its vertex normals.

The mesh coordinates are the reference shell's physical coordinates, so ``gradX = I``; the
shell ``X = p(xi) + Z n(xi)`` of :mod:`growshell.geometry.triangle_mesh` is exactly the
geometry of the (order-1) prisms.  The growth at each integration point is
``G = G0_f + Z G1_f`` with the design's values of the element's face ``f`` and the point's
true thickness coordinate ``Z`` (the interpolant of the layer heights, exact in the prism).
Everything else (energy, Newton, supports, laws) is :class:`growshell.fem.model.ShellModel`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from growshell.errors import GrowshellError
from growshell.fem.model import ShellModel
from growshell.io.mesh_design_output import prism_cells, prism_points

__all__ = ["PrismMesh", "prism_mesh", "PrismShellModel", "choose_mesh_supports"]


@dataclass
class PrismMesh:
    """An NGSolve mesh of prisms; vertex ``k * nv + v`` lies at ``p_v + Z_k n_v``,
    element ``k * nf + f`` is layer k over face f.  Boundaries ``base``, ``top``, ``side``."""

    mesh: object
    points: np.ndarray
    n_vertices: int
    n_faces: int
    layers: int
    thickness: float
    periodic: bool = False

    def vertex(self, v, layer: int = 0):
        return layer * self.n_vertices + np.asarray(v)


def _boundary_edges(faces: np.ndarray) -> np.ndarray:
    """Directed boundary edges ``(a, b)``, as their face traverses them."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    key = np.sort(directed, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return directed[counts[inverse.ravel()] == 1]


def prism_mesh(reference, thickness: float, layers: int) -> PrismMesh:
    """The prism mesh of a reference :class:`~growshell.geometry.triangle_mesh.TriangleMesh`."""
    import ngsolve as ngs
    from netgen.csg import Pnt
    from netgen.meshing import Element2D, Element3D, FaceDescriptor, Mesh, MeshPoint

    nv, F = reference.n_vertices, reference.faces
    pts = prism_points(reference.vertices, reference.normals, thickness, layers)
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
                     thickness=float(thickness))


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


class PrismShellModel(ShellModel):
    """:class:`ShellModel` on a :class:`PrismMesh` with the growth of a mesh design.

    Parameters
    ----------
    prisms : PrismMesh
    G0_faces, G1_faces : (nf, 3, 3)
        ``G = G0 + Z G1`` per face.
    supports : three reference vertex numbers
    (the others as for :class:`ShellModel`)
    """

    def __init__(self, prisms: PrismMesh, G0_faces, G1_faces, order: int, mu: float, *, supports,
                 formulation: str = "displacement", pressure_order=None, compile: str = "real",
                 length_scale: float = 1.0, load: str = "linear"):
        self.G0_faces = np.asarray(G0_faces, float)
        self.G1_faces = np.asarray(G1_faces, float)
        super().__init__(prisms, None, None, order, mu, formulation=formulation, pressure_order=pressure_order,
                         supports=supports, compile=compile, length_scale=length_scale, load=load)

    def _interpolated(self, space, values) -> np.ndarray:
        """Values of a GridFunction of ``space`` holding ``values`` at the integration points."""
        ngs = self.ngs
        g = ngs.GridFunction(space)
        g.vec.FV().NumPy()[:] = values
        out = ngs.GridFunction(self.irspace)
        out.Interpolate(g)
        return out.vec.FV().NumPy().copy()

    def _reference_fields(self) -> tuple[np.ndarray, np.ndarray]:
        ngs = self.ngs
        prisms = self.box
        element = np.rint(self._interpolated(ngs.L2(self.mesh, order=0), np.arange(self.mesh.ne))).astype(int)
        heights = np.repeat(np.linspace(0.0, prisms.thickness, prisms.layers + 1), prisms.n_vertices)
        Z = self._interpolated(ngs.H1(self.mesh, order=1), heights)
        face = element % prisms.n_faces
        self.Z_ip, self.face_ip = Z, face
        G = self.G0_faces[face] + Z[:, None, None] * self.G1_faces[face]
        return np.broadcast_to(np.eye(3), G.shape).copy(), G

    def _support_nodes(self, supports):
        return [(int(v), np.asarray(self.box.points[v], float)) for v in supports]

    def _support_info(self, supports) -> dict:
        return {"vertices": [int(v) for v in supports]}

    def set_thickness_factor(self, c: float) -> None:
        if float(c) != 1.0:
            raise GrowshellError("a mesh case's prisms run at the real thickness (no thickness factor)")

    def vertex_displacements(self, vec=None) -> np.ndarray:
        """The displacement at every prism vertex ``(layers + 1) * nv, 3`` (vertex dofs of the H1 space)."""
        ngs = self.ngs
        if not hasattr(self, "_vertex_dofs"):
            self._vertex_dofs = np.array([[d for d in self.V.GetDofNrs(ngs.NodeId(ngs.VERTEX, v)) if d >= 0][:3]
                                          for v in range(self.mesh.nv)])
        values = (self.gfu.vec if vec is None else vec)
        u = values[self.urange] if self.urange is not None else values
        return u.FV().NumPy()[self._vertex_dofs]
